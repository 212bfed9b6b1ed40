// Scenes (built-ins, sampling, true-geometry distances, JSON) and the closed-loop simulation.
#include <gtest/gtest.h>

#include <cmath>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/simulate.hpp"

#include <random>

#if defined(GMAPP_WITH_FCL)
#include "fcl_check.hpp"
#endif

namespace gmapp::eval {
namespace {

TEST(Scenes, BuiltinsLoadWithTheirProperties) {
  ASSERT_EQ(builtin_scene_names().size(), 9u);
  for (const auto& n : builtin_scene_names()) {
    const Scene s = builtin_scene(n);
    EXPECT_EQ(s.name, n);
    const world::SphereWorld w = sample_scene(s, 0.0f);
    EXPECT_GT(w.size(), 1000u) << n;
    EXPECT_EQ(s.dynamic(), n == "mobile_trap" || n == "complex") << n;
    // Start and goal are free.
    EXPECT_GT(distance_to_scene(s, 0, s.start.translation), s.agent_radius) << n;
    EXPECT_GT(distance_to_scene(s, 0, s.goal.translation), s.agent_radius) << n;
  }
  EXPECT_GT(sample_scene(builtin_scene("complex"), 0).size(), 100000u);
  EXPECT_THROW(builtin_scene("nope"), Error);
}

TEST(Scenes, VariationsMoveStartAndGoalWithinHalfAMetre) {
  const Scene a = builtin_scene("opening");
  for (std::uint32_t v = 1; v < 30; ++v) {
    const Scene b = builtin_scene("opening", v);
    EXPECT_LE(std::fabs(b.start.translation.x - a.start.translation.x), 0.5f);
    EXPECT_LE(std::fabs(b.goal.translation.z - a.goal.translation.z), 0.5f);
    EXPECT_EQ(b.start.translation.y, a.start.translation.y);
  }
  EXPECT_NE(builtin_scene("opening", 1).start.translation.x, builtin_scene("opening", 2).start.translation.x);
}

TEST(Scenes, SampledSpheresLieInsideTheTrueGeometry) {
  for (const char* n : {"trap", "cluttered", "complex"}) {
    const Scene s = builtin_scene(n);
    const world::SphereWorld w = sample_scene(s, 0.7f);
    for (std::size_t i = 0; i < w.size(); i += 7) EXPECT_LE(distance_to_scene(s, 0.7f, w.centre(i)), 1e-5f) << n;
  }
}

TEST(Scenes, DistancesAreExact) {
  Scene s;
  world::Box b;
  b.size = {2, 1, 0.5f};
  b.pose = Motorf(Rotor<float>::from_rotation_vector({0, 0, 1.5707963f}), {1, 0, 0});  // long axis along y
  s.add(b);
  EXPECT_NEAR(distance_to_scene(s, 0, {1, 0, 0}), -0.25f, 1e-5f);  // centre: nearest face is z
  EXPECT_NEAR(distance_to_scene(s, 0, {1, 1.5f, 0}), 0.5f, 1e-5f);  // beyond the end along y
  EXPECT_NEAR(distance_to_scene(s, 0, {2, 1.5f, 0}), std::hypot(0.5f, 0.5f), 1e-5f);  // edge
  Scene c;
  world::Cylinder cy;
  cy.radius = 0.5f;
  cy.height = 1.0f;
  c.add(cy, Motion{{1, 0, 0}, {}});
  EXPECT_NEAR(distance_to_scene(c, 0, {1, 0, 0}), 0.5f, 1e-5f);
  EXPECT_NEAR(distance_to_scene(c, 1.0f, {1, 0, 0}), -0.5f, 1e-5f);  // it moved onto the point
  EXPECT_NEAR(distance_to_scene(c, 0, {0, 0, 1}), 0.5f, 1e-5f);
  Scene e;
  EXPECT_TRUE(std::isinf(distance_to_scene(e, 0, {0, 0, 0})));
}

TEST(SceneJson, RoundTripsAndNamesBadFields) {
  const Scene a = builtin_scene("complex");
  const Scene b = parse_scene_json(to_scene_json(a), "complex.json");
  EXPECT_EQ(b.boxes.size(), a.boxes.size());
  EXPECT_EQ(b.dynamic(), a.dynamic());
  EXPECT_EQ(sample_scene(b, 1.0f).size(), sample_scene(a, 1.0f).size());
  EXPECT_FLOAT_EQ(b.goal.translation.y, a.goal.translation.y);
  // A plain sphere world is a scene with the default start and goal.
  const Scene w = parse_scene_json("{\"spheres\": [[0, 0, 0, 0.1]]}");
  EXPECT_EQ(sample_scene(w, 0).size(), 1u);
  EXPECT_FLOAT_EQ(w.start.translation.y, -2.0f);
  auto err = [](const std::string& t) {
    try {
      parse_scene_json(t, "s.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("{\"boxes\": [{\"size\": [1,1,1]}]}").find("boxes[0] needs \"centre\""), std::string::npos);
  EXPECT_NE(err("{\"boxes\": [{\"centre\": [0,0,0], \"size\": [1,0,1]}]}").find("size must be > 0"), std::string::npos);
  EXPECT_NE(err("{\"balls\": [{\"centre\": [0,0,0]}]}").find("balls[0] needs \"radius\""), std::string::npos);
  EXPECT_NE(err("{\"start\": {\"position\": [0, \"a\", 0]}}").find("start.position[1] must be a number"), std::string::npos);
  EXPECT_NE(err("{\"cylinders\": [{\"centre\": [0,0,0], \"radius\": 1, \"height\": 1, \"orientation\": [0,0,0,0]}]}")
                .find("must not be zero"),
            std::string::npos);
  EXPECT_NE(err("{\"robot\": \"arm\"}").find("robot must be"), std::string::npos);
  EXPECT_NE(err("{\"name\": 3}").find("name must be a string"), std::string::npos);
  // A size / r_O typo is caught when the scene is sampled, not by exhausting memory.
  const Scene huge = parse_scene_json("{\"r_o\": 0.001, \"boxes\": [{\"centre\": [0,0,0], \"size\": [10,10,10]}]}");
  try {
    sample_scene(huge, 0);
    ADD_FAILURE() << "a 1.25e11-sphere box was sampled";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("check its size and r_O"), std::string::npos) << e.what();
  }
  EXPECT_NE(err("{\"spheres\": [[0,0,0]]}").find("spheres[0] must be an array of 4"), std::string::npos);
  EXPECT_NE(err("{").find("not valid JSON at line 1"), std::string::npos);
  EXPECT_THROW(load_scene("/nonexistent/scene.json"), Error);
}

#if defined(GMAPP_WITH_FCL)
// FCL's contact test and the analytic distances agree on which agent positions touch the geometry
// (away from a 0.1 mm band around contact), for rotated boxes, cylinders, balls and raw spheres.
TEST(Collision, FclAgreesWithTheAnalyticDistances) {
  Scene s;
  world::Box b;
  b.size = {0.6f, 0.3f, 0.2f};
  b.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.5f, 0.9f}), {0.2f, 0.1f, -0.1f});
  s.add(b, Motion{{0.1f, 0, 0}, {0, 0, 0.4f}});
  world::Cylinder c;
  c.radius = 0.15f;
  c.height = 0.5f;
  c.pose = Motorf(Rotor<float>::from_rotation_vector({1.2f, 0.2f, 0}), {-0.5f, 0.3f, 0.2f});
  s.add(c);
  s.add(world::Sphere{{0.4f, -0.5f, 0.3f}, 0.2f});
  s.raw.add(-0.3f, -0.4f, -0.3f, 0.1f);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int touching = 0, compared = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec3<float> p(u(rng), u(rng), u(rng));
    const float t = 0.5f * (u(rng) + 1.0f);
    const float d = distance_to_scene(s, t, p) - 0.05f;
    if (std::fabs(d) < 1e-4f) continue;
    ++compared;
    touching += d < 0;
    EXPECT_EQ(detail::fcl_collides(s, t, p, 0.05f), d < 0.0f) << "at " << p.x << "," << p.y << "," << p.z << " d=" << d;
  }
  EXPECT_GT(touching, 50);  // both sides of contact are exercised (135 touching of 4000 here)
  EXPECT_GT(compared - touching, 200);
  EXPECT_STREQ(collision_checker(), "fcl");
}
#endif

SimSettings reproducible() {
  SimSettings s;
  s.fixed_plan_time = 0.004f;
  return s;
}

TEST(Simulate, MultiEscapesTheTrap) {
  planner::PlannerSettings ps;
  planner::Planner p(planner::multi_ensemble(), ps);
  const TrialResult r = simulate(builtin_scene("trap"), p, reproducible());
  EXPECT_TRUE(r.success);
  EXPECT_FALSE(r.collided);
  EXPECT_GT(r.l_min, 0.0f);
  EXPECT_LT(r.t_m, 60.0f);
  EXPECT_GT(r.cycles, 10);
  EXPECT_EQ(r.path.size(), r.agent.size());
  EXPECT_LE(norm(r.path.back() - builtin_scene("trap").goal.translation), 0.10f);
  // Reproducible with a fixed planning time.
  const TrialResult again = simulate(builtin_scene("trap"), p, reproducible());
  EXPECT_EQ(again.t_m, r.t_m);
  EXPECT_EQ(again.switches, r.switches);
}

TEST(Simulate, CollisionsAreJudgedAgainstTheTrueGeometry) {
  // An agent with no repulsion driven straight at a wall.
  Scene s;
  world::Box wall;
  wall.size = {1, 0.08f, 1};
  s.add(wall);
  s.start = Motorf::from_translation({0, -0.5f, 0});
  s.goal = Motorf::from_translation({0, 0.5f, 0});
  s.time_limit = 10;
  auto agents = planner::apf_pair();
  for (auto& a : agents) a.params.k_f = 0.0f;
  planner::PlannerSettings ps;
  ps.min_clearance = 0.0f;
  planner::Planner p(agents, ps);
  const TrialResult r = simulate(s, p, reproducible());
  EXPECT_TRUE(r.collided);
  EXPECT_FALSE(r.success);
  EXPECT_LT(r.l_min, 0.0f);
  EXPECT_LT(std::fabs(r.path.back().y), 0.04f + 0.02f + 0.011f) << "stops at the first contact";
}

TEST(Simulate, TimesOutAndValidatesSettings) {
  Scene s = builtin_scene("opening");
  s.time_limit = 0.3f;
  planner::Planner p(planner::apf_pair(), planner::PlannerSettings{});
  const TrialResult r = simulate(s, p, reproducible());
  EXPECT_TRUE(r.timed_out);
  EXPECT_FALSE(r.success);
  SimSettings bad;
  bad.control_rate = 0;
  EXPECT_THROW(simulate(s, p, bad), Error);
  Scene zero = s;
  zero.agent_radius = 0;
  EXPECT_THROW(simulate(zero, p, reproducible()), Error);
  // Back-to-back zero-time plans still advance the clock.
  SimSettings fast = reproducible();
  fast.fixed_plan_time = 0.0f;
  fast.plan_period = 0.0f;
  const TrialResult f = simulate(s, p, fast);
  EXPECT_TRUE(f.timed_out);
  EXPECT_GE(f.t_m, s.time_limit);
}

}  // namespace
}  // namespace gmapp::eval
