// The Panda as the planner's and the simulation's robot: the arm step, rollouts, closed-loop trials,
// Panda scenes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/planner/arm_agent.hpp"
#include "gmapp/planner/planner.hpp"

namespace gmapp {
namespace {

using robot::JointVector;
using robot::PandaModel;

bool within_limits(const JointVector& q) {
  for (int i = 0; i < robot::kPandaJoints; ++i)
    if (!(q[i] >= PandaModel::q_min[i] && q[i] <= PandaModel::q_max[i])) return false;
  return true;
}
float pose_gap(const Motorf& a, const Motorf& b) {
  Rotor<float> e = a.rotor.reverse() * b.rotor;
  if (e.w < 0) e = -e;
  return norm(a.translation - b.translation) + norm(e.to_rotation_vector());
}
const Motorf kDown(Rotor<float>::from_rotation_vector({3.14159265f, 0, 0}), {});

TEST(ArmAgent, StepMovesLikeThePointMassAndFollowsFk) {
  const planner::AgentConfig a = planner::apf_pair()[0];
  const Motorf base(Rotor<float>::from_rotation_vector({0, 0, 0.4f}), {0.2f, -0.1f, 0.05f});
  const Motorf goal(kDown.rotor, base.act({0.45f, 0.15f, 0.35f}));
  const Wrench<float> push({0.01f, 0, 0}, {0.2f, -0.1f, 0.3f});
  for (const double lambda : {1e-6, 0.02}) {
    robot::PandaArm arm;
    arm.base = base;
    arm.damping = lambda;
    robot::PandaState j;
    planner::AgentState s;
    s.pose = arm.pose(j.q);
    planner::AgentState pm = s;
    for (int k = 0; k < 20; ++k) {
      s = planner::step_panda(a, s, j, arm, goal, push, 0.01f);
      pm = planner::step_point_mass(a, pm, goal, push, 0.01f);
      // The pose is FK of the joints, never integrated on its own.
      EXPECT_LT(pose_gap(s.pose, arm.base * robot::panda_fk(j.q)), 1e-6f) << k;
    }
    EXPECT_GT(norm(s.pose.translation - arm.pose(robot::kPandaReady).translation), 3e-3f) << "it moved";
    // Far from limits and singularities the arm realises the agent's twist (exactly when undamped,
    // up to first-order integration; λ = 0.02 costs a little along the weakest directions), and
    // the agent keeps its own twist: it moves like the point mass.
    const bool undamped = lambda < 1e-3;
    EXPECT_LT(norm(s.pose.translation - pm.pose.translation), undamped ? 2e-5f : 2e-4f);
    EXPECT_LT(pose_gap(s.pose, pm.pose), undamped ? 1e-4f : 2e-3f);
    EXPECT_LT(norm(s.twist.linear - pm.twist.linear), 1e-3f * norm(pm.twist.linear));
    EXPECT_LT(norm(s.twist.angular - pm.twist.angular), 1e-3f * norm(pm.twist.angular));
  }
}

TEST(ArmAgent, AHeldArmDoesNotWindTheTwistUp) {
  // A force far beyond what the joints' speed limits allow: the agent's twist becomes the achieved
  // J_b q̇, not the commanded v.
  planner::AgentConfig a = planner::apf_pair()[0];
  a.inertia.v_max = 0.0f;  // no task-space speed limit: only the joints' limits remain
  a.inertia.w_max = 0.0f;
  const robot::PandaArm arm;
  robot::PandaState j;
  planner::AgentState s;
  s.pose = arm.pose(j.q);
  const Motorf goal = s.pose;
  const Wrench<float> shove({0, 0, 0}, {0, 0, -5000.0f});  // world frame, down
  const Twist<float> commanded = planner::twist_update(a, s, goal, shove, 0.01f);
  const robot::JointVector q0 = j.q;
  s = planner::step_panda(a, s, j, arm, goal, shove, 0.01f);
  double worst = 0;
  for (int i = 0; i < robot::kPandaJoints; ++i) worst = std::max(worst, std::fabs(j.dq[i]) / PandaModel::dq_max[i]);
  EXPECT_NEAR(worst, 1.0, 1e-9) << "a joint runs at its speed limit";
  const Twist<double> achieved = robot::twist_from(robot::body_jacobian(q0), j.dq);
  EXPECT_NEAR(s.twist.linear.z, achieved.linear.z, 1e-5);
  EXPECT_NEAR(norm(s.twist.linear), norm(achieved.linear), 1e-5);
  EXPECT_LT(norm(s.twist.linear), 0.5f * norm(commanded.linear));
}

world::SnapshotPtr one_ball_world(Vec3<float> c, float r) {
  world::SphereWorld w;
  w.append(world::sample(world::Sphere{c, r}, 0.01f));
  return world::make_snapshot(std::move(w));
}

TEST(ArmAgent, PlannerRollsOutTheArm) {
  planner::PlannerSettings ps;
  ps.steps = 60;
  ps.robot = planner::RobotModel::panda_at(Motorf());
  planner::Planner p(planner::multi_ensemble(), ps);
  p.set_world(one_ball_world({0.5f, 0.1f, 0.35f}, 0.06f));
  planner::RobotState s;
  s.joints.q = robot::kPandaReady;
  s.agent.pose = robot::panda_fk(s.joints.q);
  const Motorf goal(kDown.rotor, {0.6f, 0.25f, 0.3f});
  const planner::PlanResult& r = p.plan(s, goal);
  ASSERT_EQ(r.rollouts.joints.size(), r.rollouts.poses.size());
  for (int a = 0; a < r.rollouts.agents; ++a) {
    for (int k = 0; k < r.rollouts.steps; ++k) {
      const std::size_t at = static_cast<std::size_t>(a) * r.rollouts.steps + k;
      ASSERT_TRUE(within_limits(r.rollouts.joints[at])) << a << " " << k;
      ASSERT_LT(pose_gap(r.rollouts.poses[at], robot::panda_fk(r.rollouts.joints[at])), 1e-5f) << a << " " << k;
    }
  }
  EXPECT_GE(r.best, 0);
  // The goal agents get closer to the goal along the rollout.
  const int last = r.rollouts.steps - 1;
  EXPECT_LT(norm(r.rollouts.pose(4, last).translation - goal.translation), norm(s.agent.pose.translation - goal.translation));
  // The Panda plans from its joints; bad joints are named.
  EXPECT_THROW(p.plan(s.agent, goal), Error);
  planner::RobotState bad = s;
  bad.joints.q[3] = 0.0;
  try {
    p.plan(bad, goal);
    ADD_FAILURE() << "joints outside the limits were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("joint 4 (q4)"), std::string::npos) << e.what();
  }
  planner::PlannerSettings nan_base = ps;
  nan_base.robot.panda.base.translation.x = std::nanf("");
  EXPECT_THROW(planner::Planner(planner::apf_pair(), nan_base), Error);
}

TEST(ArmAgent, PointMassPathIsUnchangedThroughRobotState) {
  planner::PlannerSettings ps;
  ps.steps = 40;
  planner::Planner p1(planner::multi_ensemble(), ps), p2(planner::multi_ensemble(), ps);
  const auto w = one_ball_world({0.0f, 0.3f, 0.0f}, 0.1f);
  p1.set_world(w);
  p2.set_world(w);
  planner::AgentState s;
  s.twist.linear = {0.1f, 0.2f, 0.0f};
  planner::RobotState rs;
  rs.agent = s;
  rs.joints.q[3] = 0.0;  // ignored for the point mass
  const Motorf goal = Motorf::from_translation({0, 1, 0});
  const planner::PlanResult& a = p1.plan(s, goal);
  const planner::PlanResult& b = p2.plan(rs, goal);
  EXPECT_TRUE(b.rollouts.joints.empty());
  ASSERT_EQ(a.rollouts.poses.size(), b.rollouts.poses.size());
  for (std::size_t i = 0; i < a.rollouts.poses.size(); ++i) {
    ASSERT_EQ(a.rollouts.poses[i].translation.x, b.rollouts.poses[i].translation.x) << i;
    ASSERT_EQ(a.rollouts.poses[i].translation.y, b.rollouts.poses[i].translation.y) << i;
    ASSERT_EQ(a.rollouts.poses[i].rotor.w, b.rollouts.poses[i].rotor.w) << i;
  }
  EXPECT_EQ(a.best, b.best);
}

eval::SimSettings reproducible() {
  eval::SimSettings s;
  s.fixed_plan_time = 0.004f;
  return s;
}

eval::Scene small_panda_scene() {
  // A ball 6 cm beside the straight line from the ready pose to a goal in front of and below it.
  eval::Scene s;
  s.name = "panda_small";
  s.robot = "panda";
  s.add(world::Sphere{{0.4035f, -0.065f, 0.3135f}, 0.04f});
  s.q_start = robot::kPandaReady;
  s.start = robot::panda_fk(s.q_start);
  s.goal = Motorf(kDown.rotor, {0.5f, -0.25f, 0.3f});
  s.time_limit = 20.0f;
  return s;
}

TEST(ArmAgent, ClosedLoopTrialReachesTheGoal) {
  const eval::Scene sc = small_panda_scene();
  planner::PlannerSettings ps;
  ps.steps = 100;
  ps.robot = planner::RobotModel::panda_at(sc.robot_base);
  // The MFI pair: APF agents settle ~0.15 m short of a goal this close to an obstacle (their
  // repulsion outweighs the attractor's 1 N/m), with the point mass alike.
  planner::Planner p(planner::mfi_pair(), ps);
  const eval::TrialResult r = eval::simulate(sc, p, reproducible());
  EXPECT_TRUE(r.success);
  EXPECT_FALSE(r.collided);
  EXPECT_GT(r.l_min, 0.0f);
  EXPECT_LT(r.t_m, 10.0f);
  ASSERT_EQ(r.joints.size(), r.path.size());
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    ASSERT_TRUE(within_limits(r.joints[i])) << i;
    ASSERT_LT(norm(robot::panda_fk(r.joints[i]).translation - r.path[i]), 1e-5f) << "the path is FK of the joints, tick " << i;
  }
  EXPECT_LE(norm(r.path.back() - sc.goal.translation), 0.10f);
  // Whole-arm clearance is reported: finite, no contact, at most the clearance of the posed spheres
  // at the start and at the end (it is the minimum over every tick).
  EXPECT_TRUE(std::isfinite(r.arm_clearance));
  EXPECT_FALSE(r.arm_contact);
  auto clearance_at = [&](const JointVector& q) {
    float c = 1e9f;
    for (const world::Sphere& sp : robot::posed_spheres(q, sc.robot_base))
      c = std::min(c, eval::distance_to_scene(sc, 0, sp.centre) - sp.radius);
    return c;
  };
  EXPECT_LE(r.arm_clearance, clearance_at(sc.q_start));
  EXPECT_LE(r.arm_clearance, clearance_at(r.joints.back()));
  EXPECT_GT(r.arm_clearance, 0.0f);
  // Reproducible with a fixed planning time.
  const eval::TrialResult again = eval::simulate(sc, p, reproducible());
  EXPECT_EQ(again.t_m, r.t_m);
  EXPECT_EQ(again.joints.back(), r.joints.back());
}

TEST(ArmAgent, ArmContactIsReportedNotJudged) {
  // A ball touching the elbow's collision sphere at the start, far from the TCP's path: the arm's
  // contact is reported, the trial still succeeds (success and collisions concern the TCP).
  eval::Scene sc = small_panda_scene();
  const Vec3<float> elbow = Vec3<float>::cast(robot::panda_link_frames(sc.q_start)[4].translation);
  sc.add(world::Sphere{elbow + Vec3<float>(0, 0, 0.09f), 0.04f});  // elbow sphere r 0.06: 1 cm deep
  planner::PlannerSettings ps;
  ps.steps = 100;
  ps.robot = planner::RobotModel::panda_at(sc.robot_base);
  planner::Planner p(planner::mfi_pair(), ps);
  const eval::TrialResult r = eval::simulate(sc, p, reproducible());
  EXPECT_TRUE(r.success);
  EXPECT_FALSE(r.collided);
  EXPECT_GT(r.l_min, 0.0f);
  EXPECT_TRUE(r.arm_contact);
  EXPECT_LT(r.arm_clearance, -0.005f);
  // The point mass reports no arm.
  planner::Planner pm(planner::mfi_pair(), planner::PlannerSettings{});
  const eval::TrialResult q = eval::simulate(sc, pm, reproducible());
  EXPECT_TRUE(std::isinf(q.arm_clearance));
  EXPECT_FALSE(q.arm_contact);
  EXPECT_TRUE(q.joints.empty());
}

TEST(ArmAgent, SimulationChecksTheArmSetup) {
  eval::Scene sc = small_panda_scene();
  planner::PlannerSettings ps;
  ps.robot = planner::RobotModel::panda_at(Motorf::from_translation({0.1f, 0, 0}));
  planner::Planner p(planner::apf_pair(), ps);
  try {
    eval::simulate(sc, p, reproducible());
    ADD_FAILURE() << "a base mismatch was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("robot_base"), std::string::npos) << e.what();
  }
  planner::PlannerSettings ok;
  ok.robot = planner::RobotModel::panda_at(sc.robot_base);
  planner::Planner p2(planner::apf_pair(), ok);
  sc.q_start[5] = 4.0;  // joint 6's upper limit is 3.7525
  try {
    eval::simulate(sc, p2, reproducible());
    ADD_FAILURE() << "q_start outside the limits was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("q_start: joint 6 (q6) = 4 rad is outside"), std::string::npos) << e.what();
  }
}

TEST(PandaScenes, BuiltinsStartAtFkAndVary) {
  for (const char* n : {"bookshelf", "tabletop"}) {
    const eval::Scene s = eval::builtin_scene(n);
    EXPECT_EQ(s.robot, "panda") << n;
    EXPECT_LT(pose_gap(s.start, s.robot_base * robot::panda_fk(s.q_start)), 1e-6f) << n;
    EXPECT_GT(eval::distance_to_scene(s, 0, s.goal.translation), 0.05f) << n;
    // The whole arm is clear of the scene at the start.
    for (const world::Sphere& sp : robot::posed_spheres(s.q_start, s.robot_base))
      EXPECT_GT(eval::distance_to_scene(s, 0, sp.centre), sp.radius) << n;
    for (std::uint32_t v = 1; v < 20; ++v) {
      const eval::Scene b = eval::builtin_scene(n, v);
      ASSERT_TRUE(within_limits(b.q_start)) << n << " " << v;
      double moved = 0;
      for (int i = 0; i < robot::kPandaJoints; ++i) {
        EXPECT_LE(std::fabs(b.q_start[i] - s.q_start[i]), 0.15 + 1e-12) << n << " " << v;
        moved += std::fabs(b.q_start[i] - s.q_start[i]);
      }
      EXPECT_GT(moved, 0.01) << n << " " << v;
      EXPECT_LT(pose_gap(b.start, b.robot_base * robot::panda_fk(b.q_start)), 1e-6f) << n << " " << v;
      EXPECT_LE(norm(b.goal.translation - s.goal.translation), 0.05f * std::sqrt(2.0f) + 1e-6f) << n << " " << v;
      EXPECT_EQ(b.goal.translation.x, s.goal.translation.x);
      EXPECT_GT(eval::distance_to_scene(b, 0, b.start.translation), b.agent_radius) << n << " " << v;
      EXPECT_GT(eval::distance_to_scene(b, 0, b.goal.translation), b.agent_radius) << n << " " << v;
    }
  }
}

TEST(PandaScenes, JsonCarriesBaseAndStartConfiguration) {
  eval::Scene s = eval::builtin_scene("tabletop");
  s.robot_base = Motorf(Rotor<float>::from_rotation_vector({0, 0, 0.5f}), {0.1f, 0.2f, 0.0f});
  s.q_start = {0.1, -0.5, 0.2, -2.0, 0.3, 1.8, PandaModel::q_max[6]};
  const eval::Scene b = eval::parse_scene_json(eval::to_scene_json(s), "t.json");
  EXPECT_EQ(b.q_start, s.q_start);
  EXPECT_LT(pose_gap(b.robot_base, s.robot_base), 1e-6f);
  // Without a start, a Panda scene starts at base · FK(q_start).
  const eval::Scene c = eval::parse_scene_json(
      "{\"robot\": \"panda\", \"robot_base\": {\"position\": [1, 0, 0]}, \"q_start\": [0, -0.5, 0, -2, 0, 1.5, 0.7]}");
  EXPECT_LT(pose_gap(c.start, c.robot_base * robot::panda_fk(c.q_start)), 1e-6f);
  EXPECT_NEAR(c.start.translation.x, 1.0f + robot::panda_fk(c.q_start).translation.x, 1e-6f);
  auto err = [](const std::string& t) {
    try {
      eval::parse_scene_json(t, "s.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err("{\"q_start\": [0, 0, 0]}").find("s.json: q_start must be an array of 7"), std::string::npos);
  EXPECT_NE(err("{\"q_start\": [0, 0, 0, -1, 0, 1, \"x\"]}").find("q_start[6] must be a finite number"), std::string::npos);
  EXPECT_NE(err("{\"q_start\": [0, 0, 0, 0, 0, 1, 0]}").find("s.json: q_start: joint 4 (q4) = 0 rad is outside"),
            std::string::npos);
  EXPECT_NE(err("{\"robot_base\": [0, 0, 0]}").find("robot_base must be an object"), std::string::npos);
}

}  // namespace
}  // namespace gmapp
