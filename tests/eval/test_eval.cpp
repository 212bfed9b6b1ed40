// Scenes (built-ins, sampling, true-geometry distances, JSON) and the closed-loop simulation.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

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

TEST(Scenes, VariationsOfAnySceneStayClearOfItsObstacles) {
  // A scene file's scene: a ball beside the straight line; every variation keeps start and goal
  // agent_radius + 5 cm away from it, and the built-in scenes vary by the same draws.
  Scene s;
  s.name = "ball";
  s.start = Motorf::from_translation({0.0f, -0.3f, 0.0f});
  s.goal = Motorf::from_translation({0.0f, 0.3f, 0.0f});
  s.add(world::Sphere{{0.4f, -0.3f, 0.0f}, 0.25f});
  EXPECT_EQ(varied_scene(s, 0).start.translation.x, 0.0f);
  int moved_again = 0;
  for (std::uint32_t v = 1; v < 200; ++v) {
    const Scene b = varied_scene(s, v);
    EXPECT_GE(distance_to_scene(s, 0.0f, b.start.translation), s.agent_radius + 0.05f) << v;
    EXPECT_GE(distance_to_scene(s, 0.0f, b.goal.translation), s.agent_radius + 0.05f) << v;
    EXPECT_LE(std::fabs(b.start.translation.x), 0.5f);
    // Without the ball, the first draw stands: a redrawn variation differs from it.
    Scene free = s;
    free.balls.clear();
    free.ball_motion.clear();
    moved_again += varied_scene(free, v).start.translation.x != b.start.translation.x;
  }
  EXPECT_GT(moved_again, 0) << "some first draws fell inside the ball and were drawn again";
  Scene opening = builtin_scene("opening");
  EXPECT_EQ(varied_scene(opening, 3).start.translation.x, builtin_scene("opening", 3).start.translation.x);
}

TEST(Scenes, AVariationWithNoClearDrawIsAnError) {
  // The start sits in a 14.1 cm hole of a wall that fills the ±0.5 m square around it: no draw
  // keeps 7 cm of clearance.
  Scene s;
  s.name = "hole";
  const float h = 0.0705f, y = -2.0f;
  s.add(world::Box{Motorf::from_translation({-0.4f - h / 2, y, 0.0f}), {0.8f - h, 0.2f, 1.6f}});
  s.add(world::Box{Motorf::from_translation({0.4f + h / 2, y, 0.0f}), {0.8f - h, 0.2f, 1.6f}});
  s.add(world::Box{Motorf::from_translation({0.0f, y, 0.4f + h / 2}), {2 * h, 0.2f, 0.8f - h}});
  s.add(world::Box{Motorf::from_translation({0.0f, y, -0.4f - h / 2}), {2 * h, 0.2f, 0.8f - h}});
  ASSERT_GT(distance_to_scene(s, 0.0f, s.start.translation), s.agent_radius + 0.05f);
  try {
    varied_scene(s, 1);
    FAIL() << "expected gmapp::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene 'hole': variation 1 found no start and goal clear of the obstacles"),
              std::string::npos)
        << e.what();
  }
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
    EXPECT_NE(std::string(e.what()).find("check the primitives' sizes and r_o"), std::string::npos) << e.what();
  }
  EXPECT_NE(err("{\"spheres\": [[0,0,0]]}").find("spheres[0] must be an array of 4"), std::string::npos);
  EXPECT_NE(err("{").find("not valid JSON at line 1"), std::string::npos);
  EXPECT_THROW(load_scene("/nonexistent/scene.json"), Error);
}

std::string scene_error(const std::string& text, bool require_world = false) {
  try {
    parse_scene_json(text, "s.json", require_world);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Issue 24: 1e400 in a scene ended the process (json out_of_range.406); every nlohmann::json
// exception is a gmapp::Error, and numbers beyond float's range or the file bounds are named.
TEST(SceneJson, NumbersOutOfRangeNameTheirField) {
  EXPECT_THROW(parse_scene_json("{\"start\": {\"position\": [0, 1e400, 0]}}"), Error);
  EXPECT_EQ(scene_error("{\"spheres\": [], \"start\": {\"position\": [0, 1e400, 0]}}"),
            "s.json: start.position[1]: the number 1e400 is outside float's range");
  EXPECT_NE(scene_error(
                "{\"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, 1, 1]}, {\"centre\": [0, 0, 0], \"size\": [1, -1e400, 1]}]}")
                .find("s.json: boxes[1].size[1]: the number -1e400"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"q_start\": [0, 0, 0, -1, 0, 1, 1e999]}").find("q_start[6]: the number 1e999"), std::string::npos);
  EXPECT_NE(scene_error("{\"balls\": [{\"centre\": [0, 0, 0], \"radius\": 1e39}]}")
                .find("balls[0].radius = 1e+39 is outside float's range"),
            std::string::npos);
  // Huge coordinates (float's spacing beyond 10 km would blur the lattice), speeds, a time limit.
  EXPECT_NE(scene_error("{\"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1e6, 1, 1]}]}")
                .find("boxes[0].size[0] = 1e+06 is beyond ±10000 m"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"goal\": {\"position\": [0, 0, -2e4]}}").find("goal.position[2] = -20000 is beyond ±10000 m"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"spheres\": [[0, 0, 1e5, 0.1]]}").find("spheres[0][2] = 100000 is beyond"), std::string::npos);
  EXPECT_NE(scene_error("{\"balls\": [{\"centre\": [0, 0, 0], \"radius\": 1, \"velocity\": [0, 2000, 0]}]}")
                .find("balls[0].velocity[1] = 2000 is beyond ±1000 m/s"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"time_limit\": 1e6}").find("scene.time_limit must be in (0, 3600] s, got 1e+06"), std::string::npos);
}

TEST(SceneJson, ZeroOrNegativeSizesAndBadQuaternionsAreNamed) {
  EXPECT_NE(
      scene_error("{\"balls\": [{\"centre\": [0, 0, 0], \"radius\": 0}]}").find("balls[0].radius must be in (0, 10000] m, got 0"),
      std::string::npos);
  EXPECT_NE(scene_error("{\"cylinders\": [{\"centre\": [0, 0, 0], \"radius\": 1, \"height\": -2}]}")
                .find("cylinders[0].height must be in (0"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, -1, 1]}]}")
                .find("boxes[0].size must be > 0, got [1, -1, 1]"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"spheres\": [[0, 0, 0, -0.1]]}").find("spheres[0]: radius must be > 0"), std::string::npos);
  EXPECT_NE(scene_error("{\"r_o\": 0}").find("scene.r_o must be in (0"), std::string::npos);
  EXPECT_NE(scene_error("{\"agent_radius\": -1}").find("scene.agent_radius must be in (0"), std::string::npos);
  EXPECT_NE(scene_error("{\"start\": {\"position\": [0, 0, 0], \"orientation\": [0, 0, 0, 0]}}")
                .find("start.orientation must not be zero"),
            std::string::npos);
  // A quaternion of another length is a mistake (an axis, degrees), not a rotation.
  EXPECT_NE(scene_error("{\"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, 1, 1], \"orientation\": [1, 1, 0, 0]}]}")
                .find("boxes[0].orientation must be a unit quaternion [qw, qx, qy, qz], its norm is 1.41421"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"goal\": {\"position\": [0, 0, 0], \"orientation\": [0, 0, 0, 90]}}")
                .find("goal.orientation[3] = 90 is beyond ±2"),
            std::string::npos);
  // One written with four digits is normalised.
  const Scene q = parse_scene_json("{\"start\": {\"position\": [0, 0, 0], \"orientation\": [0.7071, 0, 0, 0.7071]}}");
  EXPECT_NEAR(q.start.rotor.squared_norm(), 1.0f, 1e-6f);
}

// Issue 24: a scene {} or one with a misspelt key planned in an empty world and reported success.
TEST(SceneJson, UnknownKeysAndUnsaidEmptyWorldsAreErrors) {
  EXPECT_EQ(scene_error("{\"sphere\": [[0, 0, 0, 0.1]]}"), "s.json: unknown key \"sphere\" (did you mean \"spheres\"?)");
  EXPECT_EQ(scene_error("{\"spheres\": [], \"goal\": {\"positon\": [0, 0, 0]}}"),
            "s.json: goal: unknown key \"positon\" (did you mean \"position\"?)");
  EXPECT_EQ(scene_error("{\"boxes\": [{\"center\": [0, 0, 0], \"size\": [1, 1, 1]}]}"),
            "s.json: boxes[0]: unknown key \"center\" (did you mean \"centre\"?)");
  EXPECT_NE(scene_error("{\"cylinders\": [{\"centre\": [0, 0, 0], \"radius\": 1, \"height\": 1, \"orientaton\": [1, 0, 0, 0]}]}")
                .find("cylinders[0]: unknown key \"orientaton\" (did you mean \"orientation\"?)"),
            std::string::npos);
  EXPECT_NE(scene_error("{\"balls\": [{\"centre\": [0, 0, 0], \"radius\": 1, \"velocty\": [0, 0, 0]}]}")
                .find("did you mean \"velocity\""),
            std::string::npos);
  EXPECT_NE(scene_error("{\"spheres\": [], \"xyzzy\": 1}").find("unknown key \"xyzzy\" (valid keys: name, robot,"),
            std::string::npos);
  // The file must say that its world is empty.
  const std::string none = "s.json: the scene has no obstacles: give \"boxes\", \"balls\", \"cylinders\" or \"spheres\"";
  EXPECT_NE(scene_error("{}", true).find(none), std::string::npos);
  EXPECT_NE(scene_error("{\"name\": \"x\", \"goal\": {\"position\": [0, 1, 0]}}", true).find(none), std::string::npos);
  EXPECT_EQ(scene_error("{\"spheres\": []}", true), "");
  EXPECT_EQ(scene_error("{\"boxes\": []}", true), "");
  EXPECT_EQ(sample_scene(parse_scene_json("{\"spheres\": []}", "s.json", true), 0).size(), 0u);
  // load_scene requires it.
  const std::string path = ::testing::TempDir() + "gmapp_empty_scene.json";
  {
    std::ofstream f(path);
    f << "{}";
  }
  try {
    load_scene(path);
    ADD_FAILURE() << "{} loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the scene has no obstacles"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
  // Every built-in scene's export reads back under the file rules.
  for (const auto& n : builtin_scene_names()) {
    const Scene s = builtin_scene(n);
    const Scene r = parse_scene_json(to_scene_json(s), n + ".json", true);
    EXPECT_EQ(sample_scene(r, 0).size(), sample_scene(s, 0).size()) << n;
  }
}

// Issue 24: ten boxes sampled to 6e7 spheres (68 s, 8.8 GB, std::bad_alloc). The count is
// estimated from the primitives and refused before any sampling.
TEST(Scenes, SphereBudgetIsCheckedBeforeSampling) {
  // Boxes are counted exactly, balls and cylinders by their volume fraction.
  for (const auto& n : builtin_scene_names()) {
    const Scene s = builtin_scene(n);
    const double est = estimated_spheres(s), real = static_cast<double>(sample_scene(s, 0).size());
    if (s.balls.empty() && s.cylinders.empty())
      EXPECT_EQ(est, real) << n;
    else
      EXPECT_NEAR(est / real, 1.0, 0.25) << n;
  }
  Scene ten;
  ten.name = "ten_boxes";
  for (int i = 0; i < 10; ++i) {
    world::Box b;
    b.pose = Motorf::from_translation({8.0f * i, 10.0f, 0.0f});
    b.size = {7, 7, 7};
    ten.add(b);
  }
  EXPECT_EQ(estimated_spheres(ten), 10.0 * 175 * 175 * 175);
  EXPECT_EQ(ten.max_spheres, kDefaultMaxSpheres);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    sample_scene(ten, 0);
    ADD_FAILURE() << "53.6 million spheres sampled";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene 'ten_boxes' would sample to about 53593750 spheres (the largest, boxes[0], "
                                         "5359375), more than its limit of 10000000"),
              std::string::npos)
        << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 0.1) << "refused before sampling";
  // The limit is the scene's setting.
  Scene trap = builtin_scene("trap");
  trap.max_spheres = 6249;
  EXPECT_THROW(sample_scene(trap, 0), Error);
  trap.max_spheres = 6250;
  EXPECT_EQ(sample_scene(trap, 0).size(), 6250u);
  // A box of 1 m at r_o = 1 um: 1.25e17 spheres, refused the same way.
  Scene tiny = parse_scene_json("{\"r_o\": 1e-6, \"boxes\": [{\"centre\": [0, 0, 0], \"size\": [1, 1, 1]}]}");
  try {
    sample_scene(tiny, 0);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("would sample to about 1.25e+17 spheres"), std::string::npos) << e.what();
  }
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
