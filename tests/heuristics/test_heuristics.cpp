// Properties of each heuristic formula, evaluated through the double reference engine.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "kernels.hpp"
#include "support.hpp"

namespace gmapp {
namespace {

using exec::AgentQuery;
using exec::ForceResult;

world::SnapshotPtr one_sphere(float x, float y, float z, float r) {
  world::SphereWorld w;
  w.add(x, y, z, r);
  return world::make_snapshot(w);
}

ForceResult force(const world::SnapshotPtr& s, const AgentQuery& q, exec::Policy p = exec::cpu_scalar_double) {
  exec::ForceEngine e(p);
  e.set_world(s);
  return e.reduce_one(q);
}

AgentQuery at(HeuristicId h, Vec3<float> p, Vec3<float> v = {}, Vec3<float> goal = {0, 2, 0}) {
  AgentQuery q;
  q.heuristic = h;
  q.params = heuristic_info(h).defaults;
  q.pose = Motorf::from_translation(p);
  q.twist = Twist<float>({}, v);
  q.goal = Motorf::from_translation(goal);
  return q;
}

TEST(Registry, NamesDefaultsAndParams) {
  EXPECT_EQ(heuristic_infos().size(), static_cast<std::size_t>(kHeuristicCount));
  for (const auto& h : heuristic_infos()) {
    EXPECT_EQ(heuristic_from_name(h.name), h.id);
    EXPECT_NO_THROW(validate(h.defaults)) << h.name;
  }
  EXPECT_EQ(std::string(heuristic_info(HeuristicId::apf).name), "apf");
  try {
    heuristic_from_name("apff");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("valid: apf, mfi"), std::string::npos) << e.what();
  }
  HeuristicParams p;
  set_param(p, "r_d", 0.5);
  EXPECT_FLOAT_EQ(p.r_d, 0.5f);
  set_param(p, "seed", 17);
  EXPECT_EQ(p.seed, 17u);
  EXPECT_THROW(set_param(p, "r_d", -1), Error);
  EXPECT_THROW(set_param(p, "r_d", std::nan("")), Error);
  EXPECT_THROW(set_param(p, "seed", 1.5), Error);
  EXPECT_THROW(set_param(p, "eps", 0), Error);
  EXPECT_THROW(set_param(p, "nope", 1), Error);
  EXPECT_FLOAT_EQ(p.r_d, 0.5f) << "a rejected value must leave the parameters unchanged";
}

TEST(Apf, RepulsiveAndMatchingEquationOne) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  AgentQuery q = at(HeuristicId::apf, {0.1f, 0, 0});
  const ForceResult r = force(s, q);
  const double d_o = 0.1 - 0.04, k = q.params.k_f, rd = q.params.r_d;
  EXPECT_NEAR(r.wrench.force.x, k * (1 / d_o - 1 / rd) / (d_o * d_o), 1e-6 * k / (d_o * d_o * d_o));
  EXPECT_NEAR(r.wrench.force.y, 0, 1e-9);
  EXPECT_NEAR(r.min_distance, d_o, 1e-6);
  EXPECT_EQ(r.contributing, 1u);
  EXPECT_EQ(r.wrench.torque.x, 0.0f);
}

TEST(Apf, RepulsiveEverywhereInsideAndContinuousAtTheCutoff) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  const float cut = 0.3f + 0.04f;  // centre distance where d_O = r_d
  double prev = std::numeric_limits<double>::infinity();
  for (float x = 0.041f; x < cut - 1e-4f; x += 0.003f) {
    const double f = force(s, at(HeuristicId::apf, {x, 0, 0})).wrench.force.x;
    EXPECT_GT(f, 0) << "attractive at x=" << x;
    EXPECT_LT(f, prev) << "not decreasing at x=" << x;
    prev = f;
  }
  const double just_in = force(s, at(HeuristicId::apf, {cut - 1e-4f, 0, 0})).wrench.force.x;
  const ForceResult out = force(s, at(HeuristicId::apf, {cut + 1e-4f, 0, 0}));
  EXPECT_GE(just_in, 0);
  EXPECT_LT(just_in, 1e-4);  // → 0 at the cutoff
  EXPECT_EQ(out.wrench.force.x, 0.0f);
  EXPECT_EQ(out.contributing, 0u);
  EXPECT_TRUE(std::isinf(out.min_distance));
}

TEST(Mfi, ZeroWithoutVelocityAndPerpendicularToIt) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  const ForceResult still = force(s, at(HeuristicId::mfi, {0, -0.15f, 0}));
  EXPECT_EQ(still.wrench.force.x, 0.0f);
  EXPECT_EQ(still.wrench.force.y, 0.0f);
  EXPECT_EQ(still.contributing, 1u);
  // Moving towards the sphere with a sideways component: the force is ⊥ to the velocity and
  // points along the tangential part of it (the swirl), with a component away from the sphere.
  const Vec3<float> v(0.3f, 1.0f, 0);
  const ForceResult r = force(s, at(HeuristicId::mfi, {0, -0.15f, 0}, v));
  const Vec3<float>& f = r.wrench.force;
  EXPECT_NEAR(dot(f, v), 0, 1e-6 * norm(f) * norm(v));
  EXPECT_GT(f.x, 0);
  EXPECT_LT(f.y, 0);
  // Eq. 2 magnitude: k/d_O · |v̂ × (c × v)| = k/d_O · |c|·|v|·|sin(angle(c, v))|... checked in full:
  const double d_o = 0.15 - 0.04, k = heuristic_info(HeuristicId::mfi).defaults.k_f;
  const Vec3<double> vd(0.3, 1.0, 0), c(0.3, 0, 0);
  const Vec3<double> expect = cross(vd * (1 / norm(vd)), cross(c, vd)) * (k / d_o);
  EXPECT_NEAR(f.x, expect.x, 1e-6);
  EXPECT_NEAR(f.y, expect.y, 1e-6);
}

TEST(CircularFields, SwirlTowardsTheirCurrent) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  // Agent below the sphere heading up; goal up and to the right: the goal current is +x.
  AgentQuery q = at(HeuristicId::goal, {0, -0.15f, 0}, {0, 1, 0}, {1, 2, 0});
  q.params.k_r = 0.0f;  // the pure circular field
  const Vec3<float> f = force(s, q).wrench.force;
  EXPECT_GT(f.x, 0);
  EXPECT_NEAR(f.y, 0, 1e-7);
  // Circular fields: magnitude k/d_O² for a current ⊥ to the velocity.
  const double d_o = 0.11, k = q.params.k_f;
  EXPECT_NEAR(norm(f), k / (d_o * d_o), 1e-4 * k / (d_o * d_o));
  // An obstacle behind the agent (relative to the goal) while moving away is skipped.
  AgentQuery away = at(HeuristicId::goal, {0, 0.15f, 0}, {0, 1, 0}, {0, 2, 0});
  away.params.k_r = 0.0f;
  EXPECT_EQ(norm(force(s, away).wrench.force), 0.0f);
}

// With the goal straight behind the obstacle the tangential goal current vanishes; the soft unit
// makes the force go through zero continuously instead of flipping direction.
TEST(CircularFields, ContinuousWhereTheCurrentVanishes) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  float prev_x = 0.0f;
  bool first = true;
  for (float gx = -4e-3f; gx <= 4e-3f; gx += 2.5e-4f) {
    AgentQuery q = at(HeuristicId::goal, {0, -0.15f, 0}, {0, 1, 0}, {gx, 2, 0});
    const Vec3<float> f = force(s, q).wrench.force;
    EXPECT_TRUE(std::isfinite(f.x));
    if (!first) {
      EXPECT_LT(std::fabs(f.x - prev_x), 0.05f * q.params.k_f / (0.11f * 0.11f)) << "jump at gx=" << gx;
    }
    prev_x = f.x;
    first = false;
  }
  AgentQuery on_axis = at(HeuristicId::goal, {0, -0.15f, 0}, {0, 1, 0}, {0, 2, 0});
  EXPECT_NEAR(norm(force(s, on_axis).wrench.force), 0.0f, 1e-6f);
}

TEST(CircularFields, RepulsionGainAddsTheApfTerm) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  for (HeuristicId h : {HeuristicId::mfi, HeuristicId::goal, HeuristicId::obstacle, HeuristicId::goal_obstacle,
                        HeuristicId::random, HeuristicId::fixed}) {
    AgentQuery q = at(h, {0.03f, -0.15f, 0}, {0, 1, 0}, {1, 2, 0});
    q.params.k_r = 0.0f;
    const Vec3<float> cf = force(s, q).wrench.force;
    q.params.k_r = 2e-3f;
    const Vec3<float> both = force(s, q).wrench.force;
    AgentQuery apf = at(HeuristicId::apf, {0.03f, -0.15f, 0});
    apf.params = q.params;
    apf.params.k_f = 2e-3f;
    const Vec3<float> rep = force(s, apf).wrench.force;
    EXPECT_NEAR(both.x, cf.x + rep.x, 1e-5f * norm(both)) << heuristic_info(h).name;
    EXPECT_NEAR(both.y, cf.y + rep.y, 1e-5f * norm(both)) << heuristic_info(h).name;
  }
}

// With k_r = 0 with_repulsion returns k_f·cf without evaluating the APF term. Added into a sum
// that starts at +0 (as every backend's does), that gives the bits of k_f·cf + k_r·apf, also where
// a component of cf is a zero of either sign and for spheres in contact (d_O clamped to ε).
TEST(CircularFields, NoRepulsionGainSkipsTheApfTermWithTheSameBits) {
  const HeuristicParams k = heuristic_info(HeuristicId::random).defaults;
  const AgentView<float> a = make_agent_view<float>(Vec3<float>(0.01f, -0.15f, 0.02f), Vec3<float>(0.1f, 1.0f, 0.0f),
                                                    Vec3<float>(0.0f, 2.0f, 0.0f), k.k_f, k.r_d, k.r_a, k.eps, 7u, 0.0f);
  ASSERT_EQ(a.k_r, 0.0f);
  Vec3<float> skipped, full;
  int contact = 0;
  for (int i = 0; i < 500; ++i) {
    SphereView<float> s;
    s.c = a.p + Vec3<float>(std::sin(1.7f * i), std::cos(2.3f * i), std::sin(0.9f * i + 1.0f)) * (0.0006f * i);
    s.r = 0.02f;
    const PairGeometry<float> g = pair_geometry(a, s);
    contact += g.d_o == a.eps;
    const float zeros[3] = {0.0f, -0.0f, 1.0f};
    const Vec3<float> cf = i % 4 == 0 ? Vec3<float>(zeros[i % 3], zeros[(i + 1) % 3], -0.0f)
                                      : Vec3<float>(std::cos(0.3f * i), -std::sin(0.7f * i), 1e-30f * i);
    skipped += with_repulsion(a, g, cf);
    full += cf * a.k_f + apf_term(a, g) * a.k_r;
    ASSERT_EQ(std::memcmp(&skipped, &full, sizeof skipped), 0) << "sphere " << i;
  }
  EXPECT_GT(contact, 0);
}

TEST(CircularFields, ObstacleCurrentPointsAwayFromTheNeighbour) {
  world::SphereWorld w;
  w.add(0, 0, 0, 0.02f);
  w.add(-0.04f, 0, 0, 0.02f);  // neighbour on −x
  const auto s = world::make_snapshot(w);
  AgentQuery q = at(HeuristicId::obstacle, {0.0f, -0.15f, 0}, {0, 1, 0});
  q.params.r_d = 0.112f;  // sees only the first sphere (d_O 0.110; the neighbour's is 0.115)
  const ForceResult r = force(s, q);
  ASSERT_EQ(r.contributing, 1u);
  EXPECT_GT(r.wrench.force.x, 0) << "should swirl to +x, away from the neighbour";
  // goal_obstacle with the goal current also +x agrees.
  q.heuristic = HeuristicId::goal_obstacle;
  q.goal = Motorf::from_translation({1, 2, 0});
  EXPECT_GT(force(s, q).wrench.force.x, 0);
}

TEST(RandomCurrent, SeededStableAndSeedDependent) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  AgentQuery q = at(HeuristicId::random, {0.01f, -0.15f, 0.02f}, {0, 1, 0});
  const Vec3<float> a = force(s, q).wrench.force, b = force(s, q).wrench.force;
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.z, b.z);
  EXPECT_GT(norm(a), 0.0f);
  q.params.seed = 99;
  const Vec3<float> c = force(s, q).wrench.force;
  EXPECT_GT(norm(c - a), 1e-6f * norm(a));
  // The per-obstacle vector is unit length and identical in float and double, far away too.
  for (float x : {0.0f, 0.013f, -1.7f, 123.456f, 3.0e6f, -5.0e8f}) {
    const Vec3<float> rf = heuristics::obstacle_random_vector<float>({x, 0.5f, -x}, 7u);
    const Vec3<double> rd = heuristics::obstacle_random_vector<double>({double(x), 0.5, -double(x)}, 7u);
    EXPECT_NEAR(norm(rf), 1.0f, 1e-6f);
    EXPECT_NEAR(rf.x, rd.x, 1e-6);
    EXPECT_NEAR(rf.y, rd.y, 1e-6);
  }
}

// The rollout kernel's list keeps the random heuristic's r_i, computed when it gathers the spheres
// (has_sphere_term): a sphere's term from the list gives the bits of the term computed in place,
// for spheres far, near and within kDoubleBelow (the double path).
TEST(RandomCurrent, SphereTermComputedAheadGivesTheSameBits) {
  using H = heuristics::RandomCurrent;
  static_assert(has_sphere_term<H>::value && !has_sphere_term<heuristics::Apf>::value);
  const HeuristicParams k = heuristic_info(HeuristicId::random).defaults;
  const AgentView<float> a = make_agent_view<float>(Vec3<float>(0.01f, -0.15f, 0.02f), Vec3<float>(0.1f, 1.0f, 0.0f),
                                                    Vec3<float>(0.0f, 2.0f, 0.0f), k.k_f, k.r_d, k.r_a, k.eps, 7u, k.k_r);
  std::uint32_t active = 0, near = 0;
  for (int i = 0; i < 400; ++i) {
    SphereView<float> s;
    s.c = a.p + Vec3<float>(std::sin(1.7f * i), std::cos(2.3f * i), std::sin(0.9f * i + 1.0f)) * (0.0005f * i);
    s.r = 0.02f;
    Vec3<float> f_place, f_ahead;
    float m_place = std::numeric_limits<float>::infinity(), m_ahead = m_place;
    std::uint32_t n_place = 0, n_ahead = 0;
    exec::detail::accumulate_sphere<H>(a, k.r_d, s, f_place, m_place, n_place);
    const Vec3<float> term = H::sphere_term(a, s);
    exec::detail::accumulate_sphere_with<H>(a, k.r_d, s, f_ahead, m_ahead, n_ahead,
                                            [&](const PairGeometry<float>& g) { return H::force_with(a, g, term); });
    EXPECT_EQ(std::memcmp(&f_place, &f_ahead, sizeof f_place), 0) << "sphere " << i;
    EXPECT_EQ(n_place, n_ahead);
    EXPECT_EQ(m_place, m_ahead);
    active += n_place;
    near += n_place && m_place < exec::detail::kDoubleBelow;
  }
  EXPECT_GT(active, 100u);
  EXPECT_GT(near, 5u);
}

// The fixed current: one vector u per agent (from its seed), so in front of a wide wall normal to
// ĝ every sphere pushes the same way, ĉ ≈ −(u − ĝ(ĝ·u)); the random heuristic's per-obstacle
// vectors mostly cancel there.
TEST(FixedCurrent, OneRotationDirectionPerAgentInFrontOfAWall) {
  world::SphereWorld w;
  for (int i = -20; i <= 20; ++i)
    for (int j = -20; j <= 20; ++j) w.add(0.04f * i, 0.0f, 0.04f * j, 0.02f);
  const auto s = world::make_snapshot(w);
  for (std::uint32_t seed : {1u, 5u, 6u, 28u}) {
    AgentQuery q = at(HeuristicId::fixed, {0.0f, -0.3f, 0.0f}, {0, 1, 0});
    q.params.seed = seed;
    q.params.r_d = 1.0f;
    const Vec3<float> f = force(s, q).wrench.force;
    const Vec3<float> u = heuristics::FixedCurrent::agent_vector<float>(seed);
    const Vec3<float> lateral(-u.x, 0.0f, -u.z);  // −(u − ĝ(ĝ·u)) for ĝ = +y
    EXPECT_GT(dot(f, lateral), 0.95f * norm(f) * norm(lateral)) << "seed " << seed;
    EXPECT_NEAR(f.y, 0.0f, 1e-3f * norm(f)) << "seed " << seed << ": ⊥ to the velocity";
    // The same seed as a random agent: its per-obstacle currents mostly cancel.
    q.heuristic = HeuristicId::random;
    EXPECT_LT(norm(force(s, q).wrench.force), 0.25f * norm(f)) << "seed " << seed;
  }
  // u is the same for every obstacle and differs between seeds.
  EXPECT_GT(norm(heuristics::FixedCurrent::agent_vector<float>(1u) - heuristics::FixedCurrent::agent_vector<float>(5u)), 0.5f);
  EXPECT_NEAR(norm(heuristics::FixedCurrent::agent_vector<float>(6u)), 1.0f, 1e-6f);
}

class Degenerate : public ::testing::TestWithParam<HeuristicId> {};

TEST_P(Degenerate, InputsStayFinite) {
  const HeuristicId h = GetParam();
  world::SphereWorld w;
  w.add(0, 0, 0, 0.05f);
  w.add(0, 0, 0, 0.05f);  // coincident spheres
  w.add(0.3f, 0, 0, 0.02f);
  const auto s = world::make_snapshot(w);
  const auto empty = world::make_snapshot(world::SphereWorld());
  const Vec3<float> cases[] = {{0, 0, 0}, {0.01f, 0, 0}, {0.3f, 0, 0}, {0.3f, 0.02f, 0}};
  for (auto backend : {exec::cpu_scalar, exec::cpu_scalar_double, exec::cpu_simd, exec::cpu_grid}) {
    for (const Vec3<float>& p : cases) {
      for (const Vec3<float>& v : {Vec3<float>(), Vec3<float>(0, 1, 0), Vec3<float>(-1, 0, 0)}) {
        for (const Vec3<float>& g : {p, Vec3<float>(0, 2, 0)}) {  // goal at the agent, and away
          const AgentQuery q = at(h, p, v, g);
          const ForceResult r = force(s, q, backend);
          EXPECT_TRUE(std::isfinite(r.wrench.force.x) && std::isfinite(r.wrench.force.y) && std::isfinite(r.wrench.force.z))
              << heuristic_info(h).name << " at " << p.x << "," << p.y << " backend " << exec::to_string(backend.backend);
          EXPECT_TRUE(std::isfinite(r.min_distance));
          EXPECT_LE(r.min_distance, q.params.r_d);
        }
      }
      const ForceResult e = force(empty, at(h, p, {0, 1, 0}), backend);
      EXPECT_EQ(norm(e.wrench.force), 0.0f);
      EXPECT_EQ(e.contributing, 0u);
      EXPECT_TRUE(std::isinf(e.min_distance));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllHeuristics, Degenerate, ::testing::ValuesIn(test::all_heuristics()),
                         [](const auto& info) { return std::string(heuristic_info(info.param).name); });

TEST(ForceClip, LimitsTheSummedMagnitude) {
  const auto s = one_sphere(0, 0, 0, 0.02f);
  AgentQuery q = at(HeuristicId::apf, {0.045f, 0, 0});
  const float free_mag = norm(force(s, q).wrench.force);
  q.params.f_max = 0.5f * free_mag;
  const Vec3<float> f = force(s, q).wrench.force;
  EXPECT_NEAR(norm(f), 0.5f * free_mag, 1e-5f * free_mag);
  EXPECT_GT(f.x, 0);
}

// The GPU rollout skips clip_force where clip_cannot_scale says so: there clip_force must leave
// the float sum's bits alone. Sums over float's whole exponent range (subnormal components
// included), against an f_max drawn independently (log-uniform over 2^-60..2^70) and against one
// within ±10 % of the magnitude, where the 2 % margin is what keeps the shortcut exact; then the
// cases at the edges of the margin, of f_max's range, of overflow and of NaN.
TEST(ForceClip, CannotScaleOnlyWhereTheDoubleClipLeavesTheBits) {
  using exec::detail::clip_cannot_scale;
  using exec::detail::clip_force;
  std::uint32_t state = 12345u;
  auto uniform = [&state] {
    state = state * 1664525u + 1013904223u;
    return static_cast<float>(state >> 8) / 16777216.0f;
  };
  auto leaves_bits = [&](float x, float y, float z, float f_max) {
    double dx = x, dy = y, dz = z;
    clip_force(dx, dy, dz, f_max);
    return static_cast<float>(dx) == x && static_cast<float>(dy) == y && static_cast<float>(dz) == z;
  };
  int skipped = 0, clipped = 0, near_margin = 0;
  for (int i = 0; i < 400000; ++i) {
    const float scale = std::ldexp(1.0f, static_cast<int>(uniform() * 276.0f) - 149);  // 2^-149 .. 2^126
    const float x = (uniform() - 0.5f) * scale, y = (uniform() - 0.5f) * scale, z = (uniform() - 0.5f) * scale;
    const float mag = std::sqrt(static_cast<float>(double(x) * x + double(y) * y + double(z) * z));
    const float f_max =
        i % 2 == 0 ? std::ldexp(1.0f + uniform(), static_cast<int>(uniform() * 130.0f) - 60) : mag * (0.9f + 0.2f * uniform());
    const bool same = leaves_bits(x, y, z, f_max);
    if (clip_cannot_scale(x, y, z, f_max)) {
      ++skipped;
      near_margin += f_max > 0.0f && mag > 0.985f * f_max;
      EXPECT_TRUE(same) << x << " " << y << " " << z << " f_max " << f_max;
    }
    clipped += same ? 0 : 1;
  }
  EXPECT_GT(skipped, 100000);  // the shortcut is taken
  EXPECT_GT(clipped, 50000);  // and the clip happens where it must
  EXPECT_GT(near_margin, 100);  // close to the margin's edge, too
  // At the edge of the margin: |f| = 5·2^e against f_max a little above, skipped only below 0.98 f_max².
  for (int e : {-40, -3, 0, 7, 50}) {
    const float x = std::ldexp(3.0f, e), y = std::ldexp(4.0f, e), mag = std::ldexp(5.0f, e);
    EXPECT_FALSE(clip_cannot_scale(x, y, 0.0f, mag)) << e;  // |f| = f_max: the double path
    EXPECT_FALSE(clip_cannot_scale(x, y, 0.0f, mag * 1.005f)) << e;  // within 1 % of f_max²
    EXPECT_TRUE(clip_cannot_scale(x, y, 0.0f, mag * 1.02f)) << e;  // 4 % below f_max²
    EXPECT_TRUE(leaves_bits(x, y, 0.0f, mag * 1.02f)) << e;
  }
  EXPECT_TRUE(clip_cannot_scale(1.0f, 2.0f, 3.0f, 0.0f));  // no clip
  EXPECT_FALSE(clip_cannot_scale(0.0f, 0.0f, 0.0f, 1e-16f));  // f_max below the range: the double path decides
  EXPECT_FALSE(clip_cannot_scale(1.0f, 0.0f, 0.0f, 1e19f));  // above it, likewise
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(clip_cannot_scale(inf, 0.0f, 0.0f, 1.0f));  // overflowed: the double path decides
  EXPECT_FALSE(clip_cannot_scale(nan, 0.0f, 0.0f, 1.0f));
  EXPECT_FALSE(clip_cannot_scale(3e19f, 0.0f, 0.0f, 1e18f));  // the float square overflows: not "certainly below"
}

}  // namespace
}  // namespace gmapp
