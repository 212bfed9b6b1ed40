// The CUDA force backends against the CPU's double reference (label gpu). Without a CUDA device
// each test is skipped with the reason. Bounds as the issue sets them: forces within 1e-5 · Σ‖f_i‖
// of cpu_scalar in double, minimum distances to float rounding.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "parity.hpp"
#include "support.hpp"
#include "gpu_support.hpp"

namespace gmapp::exec {
namespace {

const Policy kGpuPolicies[] = {cuda_alg1, cuda_brute, cuda_grid, cuda};

TEST(Gpu, DeviceIsFound) {
  GMAPP_NEED_GPU();
  EXPECT_TRUE(cuda_unavailable_reason().empty());
  for (const Policy& p : kGpuPolicies) EXPECT_NO_THROW(ForceEngine e(p)) << to_string(p.backend);
}

class GpuParity : public ::testing::TestWithParam<HeuristicId> {};

// Every GPU path, every heuristic, worlds from empty to 1M spheres (sizes not multiples of the
// block sizes).
TEST_P(GpuParity, EveryPathAgreesWithTheDoubleReference) {
  GMAPP_NEED_GPU();
  const HeuristicId h = GetParam();
  // GMAPP_TEST_MAX_SPHERES caps the sizes (compute-sanitizer runs, which are 10-100x slower).
  const char* cap_env = std::getenv("GMAPP_TEST_MAX_SPHERES");
  const std::size_t cap = cap_env ? std::strtoull(cap_env, nullptr, 10) : 1000000u;
  for (std::size_t n : {0u, 1u, 33u, 1000u, 4097u, 100003u, 1000000u}) {
    if (n > cap) continue;
    const auto snap =
        world::make_snapshot(test::random_world(n, static_cast<std::uint32_t>(n) * 13 + 5, n >= 1000000 ? 6.0f : 2.0f));
    const std::size_t nq = n >= 1000000 ? 3 : 12;
    const std::vector<AgentQuery> qs = test::random_queries(h, nq, static_cast<std::uint32_t>(n) + 900);
    ForceEngine ref(cpu_scalar_double);
    ref.set_world(snap);
    std::vector<ForceResult> want(nq);
    ref.reduce(qs, want);
    std::size_t nonzero = 0;
    for (const auto& w : want) nonzero += w.contributing > 0;
    if (n >= 1000) {
      EXPECT_GT(nonzero, 0u) << "the test should exercise contributing spheres";
    }
    for (const Policy& p : kGpuPolicies) {
      ForceEngine e(p);
      e.set_world(snap);
      std::vector<ForceResult> got(nq);
      e.reduce(qs, got);
      test::expect_parity(qs, got, want, *snap,
                          std::string(to_string(p.backend)) + " " + heuristic_info(h).name + " n=" + std::to_string(n));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllHeuristics, GpuParity, ::testing::ValuesIn(test::all_heuristics()),
                         [](const auto& info) { return std::string(heuristic_info(info.param).name); });

TEST(Gpu, MixedBatchEqualsSingleQueriesAndWorldsSwitch) {
  GMAPP_NEED_GPU();
  const auto a = world::make_snapshot(test::random_world(5000, 1));
  const auto b = world::make_snapshot(test::random_world(7000, 2));
  std::mt19937 rng(3);
  std::vector<AgentQuery> qs;
  for (int i = 0; i < 18; ++i) qs.push_back(test::random_query(static_cast<HeuristicId>(i % kHeuristicCount), rng));
  for (const Policy& p : kGpuPolicies) {
    ForceEngine e(p);
    for (const auto& snap : {a, b, a}) {  // uploads into alternating device slots
      e.set_world(snap);
      ForceEngine ref(cpu_scalar_double);
      ref.set_world(snap);
      std::vector<ForceResult> got(qs.size()), want(qs.size());
      e.reduce(qs, got);
      ref.reduce(qs, want);
      for (std::size_t i = 0; i < qs.size(); ++i) {
        const ForceResult one = e.reduce_one(qs[i]);
        EXPECT_EQ(one.contributing, got[i].contributing);
        EXPECT_EQ(got[i].contributing, want[i].contributing) << to_string(p.backend) << " query " << i;
        const double scale = test::magnitude_sum(qs[i], *snap);
        EXPECT_LE(norm(Vec3<double>::cast(got[i].wrench.force - want[i].wrench.force)), 1e-5 * scale + 1e-30);
      }
    }
  }
}

// The CPU test of the same name: an agent at or inside an obstacle whose currents cancel. Every GPU
// path evaluates spheres nearer than kDoubleBelow in double, as the CPU float paths do.
TEST(Gpu, NearContactCancellingCurrentsMatchTheDoubleReference) {
  GMAPP_NEED_GPU();
  EXPECT_GT(test::expect_near_contact_parity({std::begin(kGpuPolicies), std::end(kGpuPolicies)}), 20);
}

TEST(Gpu, BadInputIsRejected) {
  GMAPP_NEED_GPU();
  ForceEngine e(cuda);
  AgentQuery q;
  EXPECT_THROW(e.reduce_one(q), Error);  // no world
  e.set_world(world::make_snapshot(test::random_world(100, 4)));
  q.pose.translation.x = std::nanf("");
  EXPECT_THROW(e.reduce_one(q), Error);
  q.pose.translation.x = 0.0f;
  EXPECT_NO_THROW(e.reduce_one(q));
}

}  // namespace
}  // namespace gmapp::exec
