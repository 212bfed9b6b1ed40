// Every float backend against the double reference, on random worlds, for every heuristic.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "parity.hpp"
#include "support.hpp"

namespace gmapp::exec {
namespace {

std::vector<Policy> float_backends() {
  std::vector<Policy> v{cpu_scalar};
  for (SimdTarget t : simd_targets_available()) {
    v.push_back(cpu_simd.with_simd(t));
    v.push_back(cpu_grid.with_simd(t));
  }
  return v;
}

std::string describe(const Policy& p) {
  std::string s = to_string(p.backend);
  if (p.backend == Backend::cpu_simd || p.backend == Backend::cpu_grid) s += std::string("/") + to_string(p.simd);
  return s;
}

class Parity : public ::testing::TestWithParam<HeuristicId> {};

// ‖f − f_ref‖ <= 1e-5 · Σ‖f_i‖ against cpu_scalar in double, for worlds of 1 to 100k spheres.
TEST_P(Parity, FloatBackendsAgreeWithTheDoubleReference) {
  const HeuristicId h = GetParam();
  for (std::size_t n : {1u, 5u, 33u, 1000u, 10007u, 100000u}) {
    const auto snap = world::make_snapshot(test::random_world(n, static_cast<std::uint32_t>(n) * 31 + 7));
    const std::size_t nq = n >= 100000 ? 8 : 24;
    const std::vector<AgentQuery> qs = test::random_queries(h, nq, static_cast<std::uint32_t>(n) + 100);
    ForceEngine ref(cpu_scalar_double);
    ref.set_world(snap);
    std::vector<ForceResult> want(nq);
    ref.reduce(qs, want);
    std::size_t nonzero = 0;
    for (std::size_t i = 0; i < nq; ++i) nonzero += want[i].contributing > 0;
    if (n >= 1000) {
      EXPECT_GT(nonzero, nq / 2) << "the test should exercise contributing spheres";
    }
    for (const Policy& p : float_backends()) {
      ForceEngine e(p);
      e.set_world(snap);
      std::vector<ForceResult> got(nq);
      e.reduce(qs, got);
      test::expect_parity(qs, got, want, *snap, describe(p) + " " + heuristic_info(h).name + " n=" + std::to_string(n));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllHeuristics, Parity, ::testing::ValuesIn(test::all_heuristics()),
                         [](const auto& info) { return std::string(heuristic_info(info.param).name); });

// The grid visits every sphere brute force admits, and both count the same contributors.
TEST(Grid, ContributorsAreExactlyTheBruteForceOnes) {
  const auto snap = world::make_snapshot(test::random_world(30000, 5));
  const world::GridIndex& g = snap->grid();
  std::mt19937 rng(9);
  for (int k = 0; k < 200; ++k) {
    AgentQuery q = test::random_query(HeuristicId::apf, rng);
    // Put some queries exactly at the cutoff of a sphere, where rounding could matter.
    if (k % 4 == 0) {
      const std::size_t j = rng() % g.size();
      const float c = q.params.r_d + q.params.r_a + g.r()[j];
      q.pose.translation = {g.x()[j] + c, g.y()[j], g.z()[j]};
    }
    const AgentView<float> a = make_agent_view<float>(q.pose.translation, Vec3<float>(), Vec3<float>(), q.params.k_f,
                                                      q.params.r_d, q.params.r_a, q.params.eps, 0u);
    std::set<std::uint32_t> visited;
    g.for_each_run(a.p, q.params.r_d + q.params.r_a + g.max_radius(), [&](std::uint32_t b, std::uint32_t e) {
      for (std::uint32_t i = b; i < e; ++i) visited.insert(i);
    });
    std::uint32_t admitted = 0;
    for (std::uint32_t i = 0; i < g.size(); ++i) {
      SphereView<float> s;
      s.c = {g.x()[i], g.y()[i], g.z()[i]};
      s.r = g.r()[i];
      if (pair_geometry(a, s).active) {
        ++admitted;
        EXPECT_TRUE(visited.count(i)) << "query " << k << " misses sphere " << i;
      }
    }
    for (SimdTarget t : simd_targets_available()) {
      ForceEngine brute(cpu_simd.with_simd(t)), grid(cpu_grid.with_simd(t));
      brute.set_world(snap);
      grid.set_world(snap);
      const ForceResult rb = brute.reduce_one(q), rg = grid.reduce_one(q);
      EXPECT_EQ(rb.contributing, rg.contributing) << to_string(t) << " query " << k;
      EXPECT_EQ(rb.min_distance, rg.min_distance) << to_string(t) << " query " << k;
    }
    (void)admitted;
  }
}

// The clearance is one function for every float backend (float, and double within 1 mm of
// contact): the scalar loop and the SSE2 loop give the same minimum distance, to the bit, for
// agents far from, near and inside the spheres. The AVX2 and AVX-512 loops are compiled with FMA,
// which GCC contracts into ‖d‖'s sum of squares (C++ has no ISO default of -ffp-contract=off):
// they agree within a few ulp of ‖d‖.
TEST(MinDistance, ScalarAndSimdLoopsAgree) {
  const world::SphereWorld w = test::random_world(3000, 17);
  const auto snap = world::make_snapshot(w);
  std::vector<AgentQuery> qs = test::random_queries(HeuristicId::apf, 40, 9);
  std::mt19937 rng(12);
  std::uniform_int_distribution<std::uint32_t> pick(0, static_cast<std::uint32_t>(w.size() - 1));
  int k = 0;
  for (float gap : {-4e-4f, -2e-5f, 3e-6f, 5e-4f, 9e-4f, 1.1e-3f, 4e-3f, 0.05f}) {
    for (int j = 0; j < 5; ++j, ++k) {
      const std::uint32_t i = pick(rng);
      const Vec3<float> c(w.x()[i], w.y()[i], w.z()[i]);
      const Vec3<float> dir = normalize_or_zero(Vec3<float>(std::sin(1.3f * k), std::cos(0.7f * k), 0.4f), 1e-6f);
      AgentQuery q = qs[static_cast<std::size_t>(k) % qs.size()];
      q.pose = Motorf::from_translation(c + dir * (w.r()[i] + q.params.r_a + gap));
      qs.push_back(q);
    }
  }
  ForceEngine scalar(cpu_scalar);
  scalar.set_world(snap);
  int near = 0;
  for (const AgentQuery& q : qs) near += std::fabs(scalar.reduce_one(q).min_distance) < 1e-3f;
  EXPECT_GT(near, 10);
  for (SimdTarget t : simd_targets_available()) {
    ForceEngine simd(cpu_simd.with_simd(t));
    simd.set_world(snap);
    for (std::size_t n = 0; n < qs.size(); ++n) {
      const float a = simd.reduce_one(qs[n]).min_distance, b = scalar.reduce_one(qs[n]).min_distance;
      if (t == SimdTarget::sse2)
        EXPECT_EQ(a, b) << to_string(t) << " query " << n;
      else
        EXPECT_NEAR(a, b, 1e-6f) << to_string(t) << " query " << n;
    }
  }
}

TEST(Determinism, ThreadCountDoesNotChangeTheBits) {
  const auto snap = world::make_snapshot(test::random_world(70000, 21));
  const std::vector<AgentQuery> qs = test::random_queries(HeuristicId::mfi, 11, 3);
  for (Backend b : {Backend::cpu_simd, Backend::cpu_grid, Backend::cpu_scalar}) {
    std::vector<ForceResult> one(qs.size()), two(qs.size()), again(qs.size());
    Policy p{b};
    ForceEngine e1(p.with_threads(1)), e2(p.with_threads(2));
    e1.set_world(snap);
    e2.set_world(snap);
    e1.reduce(qs, one);
    e2.reduce(qs, two);
    e2.reduce(qs, again);
    for (std::size_t i = 0; i < qs.size(); ++i) {
      EXPECT_EQ(one[i].wrench.force.x, two[i].wrench.force.x) << to_string(b);
      EXPECT_EQ(one[i].wrench.force.z, two[i].wrench.force.z) << to_string(b);
      EXPECT_EQ(two[i].wrench.force.y, again[i].wrench.force.y) << to_string(b);
    }
  }
}

TEST(Batch, MixedHeuristicsInOneCallEqualSingleCalls) {
  const auto snap = world::make_snapshot(test::random_world(20000, 8));
  std::mt19937 rng(4);
  std::vector<AgentQuery> qs;
  for (const auto& h : heuristic_infos())
    for (int k = 0; k < 3; ++k) qs.push_back(test::random_query(h.id, rng));
  ForceEngine e(cpu_grid);
  e.set_world(snap);
  std::vector<ForceResult> all(qs.size());
  e.reduce(qs, all);
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const ForceResult r = e.reduce_one(qs[i]);
    EXPECT_EQ(r.wrench.force.x, all[i].wrench.force.x);
    EXPECT_EQ(r.contributing, all[i].contributing);
  }
}

TEST(Engine, BadInputIsRejectedWithoutTouchingResults) {
  const auto snap = world::make_snapshot(test::random_world(100, 1));
  ForceEngine e(cpu_simd);
  std::vector<AgentQuery> qs(2);
  std::vector<ForceResult> out(2);
  out[0].contributing = 12345;
  EXPECT_THROW(e.reduce(qs, out), Error) << "no world set";
  EXPECT_THROW(e.set_world(nullptr), Error);
  e.set_world(snap);
  auto expect_error = [&](const std::vector<AgentQuery>& q, const std::string& needle) {
    try {
      e.reduce(q, out);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& err) {
      EXPECT_NE(std::string(err.what()).find(needle), std::string::npos) << err.what();
    }
    EXPECT_EQ(out[0].contributing, 12345u) << "results were written despite the error";
  };
  auto bad = qs;
  bad[1].pose.translation.x = std::nanf("");
  expect_error(bad, "query 1: pose is not finite");
  bad = qs;
  bad[0].params.r_d = -1;
  expect_error(bad, "r_d");
  bad = qs;
  bad[0].twist.linear.y = INFINITY;
  expect_error(bad, "twist is not finite");
  bad = qs;
  bad[1].pose.rotor = Rotor<float>(2, 0, 0, 0);
  expect_error(bad, "unit quaternion");
  bad = qs;
  bad[0].heuristic = static_cast<HeuristicId>(200);
  expect_error(bad, "unknown heuristic");
  std::vector<ForceResult> short_out(1);
  EXPECT_THROW(e.reduce(qs, short_out), Error);

  // A neighbour heuristic against a snapshot built without neighbours.
  ForceEngine f(cpu_grid);
  f.set_world(world::make_snapshot(test::random_world(10, 2), {0.1f, false}));
  AgentQuery q;
  q.heuristic = HeuristicId::obstacle;
  EXPECT_THROW(f.reduce_one(q), Error);
  q.heuristic = HeuristicId::apf;
  EXPECT_NO_THROW(f.reduce_one(q));
}

TEST(Engine, PolicyErrorsAreClear) {
  EXPECT_THROW(ForceEngine(cpu_simd.with_threads(-1)), Error);
  if (!cuda_available()) {
    for (const Policy& p : {cuda, cuda_alg1, cuda_brute, cuda_grid}) {
      try {
        ForceEngine e(p);
        FAIL() << "cuda engine constructed on a build or machine without the CUDA backend";
      } catch (const Error& err) {
        EXPECT_NE(std::string(err.what()).find(std::string("exec::") + to_string(p.backend)), std::string::npos) << err.what();
        EXPECT_NE(std::string(err.what()).find(cuda_unavailable_reason()), std::string::npos) << err.what();
      }
    }
  }
  EXPECT_EQ(backend_from_name("cuda_alg1"), Backend::cuda_alg1);
  EXPECT_EQ(backend_from_name("grid"), Backend::cpu_grid);
  EXPECT_THROW(backend_from_name("gpu"), Error);
  const auto avail = simd_targets_available();
  ASSERT_FALSE(avail.empty());
  EXPECT_EQ(avail.front(), SimdTarget::sse2);
  EXPECT_EQ(simd_target_resolved(SimdTarget::best), avail.back());
}

TEST(Engine, DistanceCutoffWidensOnlyTheMinimumDistance) {
  world::SphereWorld w;
  w.add(0.3f, 0, 0, 0.02f);
  const auto snap = world::make_snapshot(w);
  AgentQuery q;
  q.params.r_d = 0.1f;
  for (const Policy& p : float_backends()) {
    ForceEngine e(p);
    e.set_world(snap);
    const ForceResult near_only = e.reduce_one(q);
    EXPECT_TRUE(std::isinf(near_only.min_distance)) << describe(p);
    q.distance_cutoff = 0.5f;
    const ForceResult wide = e.reduce_one(q);
    EXPECT_NEAR(wide.min_distance, 0.3f - 0.04f, 1e-6) << describe(p);
    EXPECT_EQ(wide.contributing, 0u) << "the force still ignores spheres beyond r_d";
    EXPECT_EQ(norm(wide.wrench.force), 0.0f);
    q.distance_cutoff = 0.0f;
  }
  q.distance_cutoff = -1.0f;
  ForceEngine e(cpu_grid);
  e.set_world(snap);
  EXPECT_THROW(e.reduce_one(q), Error);
}

// A goal almost straight behind the obstacle leaves a tiny tangential goal current: its direction in
// float carries rounding amplified ~1e4 times. Float backends must re-evaluate such spheres in double.
TEST(Engine, IllConditionedCurrentsMatchTheDoubleReference) {
  world::SphereWorld w;
  w.add(0, 0, 0, 0.02f);
  w.add(0.04f, 0.0f, 0.0f, 0.02f);
  const auto snap = world::make_snapshot(w);
  for (HeuristicId h : {HeuristicId::goal, HeuristicId::goal_obstacle}) {
    AgentQuery q;
    q.heuristic = h;
    q.params = heuristic_info(h).defaults;
    q.pose = Motorf::from_translation({0.0f, -0.15f, 0.0f});
    q.twist = Twist<float>({}, {0.3f, 1.0f, 0.1f});
    q.goal = Motorf::from_translation({1e-4f, 2.0f, 3e-5f});
    ForceEngine ref(cpu_scalar_double);
    ref.set_world(snap);
    const ForceResult want = ref.reduce_one(q);
    ASSERT_GT(norm(want.wrench.force), 0.0f);
    for (const Policy& p : float_backends()) {
      ForceEngine e(p);
      e.set_world(snap);
      const ForceResult got = e.reduce_one(q);
      EXPECT_LE(norm(got.wrench.force - want.wrench.force), 1e-5f * test::magnitude_sum(q, *snap))
          << describe(p) << " " << heuristic_info(h).name;
    }
  }
}

// An agent at or just inside an obstacle whose goal and obstacle currents cancel (support.hpp):
// float rounds the residual current to noise and the 1/d_O² field (1e10 at the ε clamp) makes it
// tens of newtons where the exact contribution is ~1e-7 N. Float backends evaluate spheres nearer
// than kDoubleBelow in double, so they meet the parity bound there too.
TEST(Engine, NearContactCancellingCurrentsMatchTheDoubleReference) {
  EXPECT_GT(test::expect_near_contact_parity(float_backends()), 20) << "most cases should be inside the obstacle";
}

TEST(Engine, OverflowIsReportedNotPassedOn) {
  // 1e33 N per sphere at ε = 1e-9 m with k_f = 1e6: 400k of them overflow float.
  world::SphereWorld w;
  w.reserve(400000);
  for (int i = 0; i < 400000; ++i) w.add(0, 0, 0, 0.05f);
  ForceEngine e(cpu_simd);
  e.set_world(world::make_snapshot(w, {0.1f, false}));
  AgentQuery q;
  q.pose.translation = {0.01f, 0, 0};
  q.params.k_f = 1e6f;
  q.params.eps = 1e-9f;
  EXPECT_THROW(e.reduce_one(q), Error);
}

}  // namespace
}  // namespace gmapp::exec
