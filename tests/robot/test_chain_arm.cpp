// robot::ChainArm on a hand-built six-joint arm (no URDF): the resolved step realises the twist,
// moves the tip along it, keeps the joint limits, and refuses bad input by name. The Panda from
// its URDF against the built-in PandaArm is in test_urdf.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/robot/chain_arm.hpp"
#include "gmapp/world/primitives.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::robot {
namespace {

using V = Vec3<double>;

// Shoulder (z, y), elbow (y), wrist (x, y, x) and a fixed tool frame 5 cm beyond the last joint.
Chain<double> six_joint_arm(double limit = 2.5, double velocity = 2.0) {
  struct J {
    JointType type;
    V xyz, axis;
  };
  const J joints[] = {{JointType::revolute, {0, 0, 0.1}, {0, 0, 1}}, {JointType::revolute, {0, 0, 0.1}, {0, 1, 0}},
                      {JointType::revolute, {0.4, 0, 0}, {0, 1, 0}}, {JointType::revolute, {0.35, 0, 0}, {1, 0, 0}},
                      {JointType::revolute, {0.1, 0, 0}, {0, 1, 0}}, {JointType::revolute, {0.08, 0, 0}, {1, 0, 0}},
                      {JointType::fixed, {0.05, 0, 0}, {0, 0, 1}}};
  Chain<double> c;
  for (const J& j : joints) {
    const int i = c.num_links++;
    c.origin[i] = Motord::from_translation(j.xyz);
    c.axis[i] = j.axis;
    c.type[i] = j.type;
    c.joint[i] = j.type == JointType::fixed ? -1 : c.num_joints++;
    if (c.joint[i] >= 0) {
      c.lower[c.joint[i]] = -limit;
      c.upper[c.joint[i]] = limit;
      c.velocity[c.joint[i]] = velocity;
      c.link_of_joint[c.joint[i]] = i;
    }
  }
  return c;
}
const std::vector<std::string> kNames = {"j1", "j2", "j3", "j4", "j5", "j6"};
const std::vector<double> kQ = {0.3, -0.5, 1.0, 0.2, 0.7, -0.4};  // away from the wrist singularity (j5 = 0)

double twist_gap(const Twist<double>& a, const Twist<double>& b) {
  double g = 0;
  for (int i = 0; i < 6; ++i) g = std::max(g, std::fabs(a[i] - b[i]));
  return g;
}

TEST(ChainArm, StepRealisesTheTwistAndMovesTheTipAlongIt) {
  const ChainArm arm(six_joint_arm(), kNames, Motorf(), 0.0);  // no damping: the exact inverse
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int trial = 0; trial < 50; ++trial) {
    const Twist<double> v(V(u(rng), u(rng), u(rng)), V(u(rng), u(rng), u(rng)));
    Twist<double> achieved;
    bool limited = true;
    const double dt = 1e-4;
    const ChainState n = arm.step({kQ, {}}, v, dt, &achieved, &limited);
    EXPECT_FALSE(limited);
    EXPECT_LT(twist_gap(achieved, v), 1e-9) << "trial " << trial;
    // The tip moves by its body twist: tip(q + dt q̇) = tip(q) · exp(dt v) + O(dt²).
    const Motord before = arm.tip(kQ), after = arm.tip(n.q);
    const V predicted = before.translation + before.rotor.rotate(v.linear) * dt;
    EXPECT_LT(norm(after.translation - predicted), 1e-6 * dt / 1e-4) << "trial " << trial;
  }
  // With damping the step still goes the twist's way, a little short of it.
  const ChainArm damped(six_joint_arm(), kNames);
  const Twist<double> v(V(0.1, -0.2, 0.05), V(0.2, 0.1, -0.1));
  Twist<double> achieved;
  (void)damped.step({kQ, {}}, v, 0.01, &achieved);
  double dot_av = 0, dot_vv = 0;
  for (int i = 0; i < 6; ++i) dot_av += achieved[i] * v[i], dot_vv += v[i] * v[i];
  EXPECT_GT(dot_av / dot_vv, 0.9);
  EXPECT_LE(dot_av / dot_vv, 1.0 + 1e-12);
}

TEST(ChainArm, PositionAndVelocityLimitsHold) {
  const ChainArm arm(six_joint_arm(1.2, 0.5), kNames);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-3.0, 3.0), uq(-1.2, 1.2);
  int limited_steps = 0;
  for (int trial = 0; trial < 200; ++trial) {
    ChainState s;
    for (int i = 0; i < 6; ++i) s.q.push_back(uq(rng));
    const Twist<double> v(V(u(rng), u(rng), u(rng)), V(u(rng), u(rng), u(rng)));
    bool limited = false;
    const ChainState n = arm.step(s, v, 0.05, nullptr, &limited);
    limited_steps += limited;
    for (int i = 0; i < 6; ++i) {
      EXPECT_GE(n.q[static_cast<std::size_t>(i)], -1.2);
      EXPECT_LE(n.q[static_cast<std::size_t>(i)], 1.2);
      EXPECT_LE(std::fabs(n.dq[static_cast<std::size_t>(i)]), 0.5 * (1 + 1e-12)) << "joint " << i;
    }
  }
  EXPECT_GT(limited_steps, 100) << "twists of up to 3 m/s should meet the 0.5 rad/s limits";
  // A joint on its upper limit pushed further stays there and the step says so.
  std::vector<double> q = kQ;
  q[2] = 1.2;
  const ChainState n = arm.step({q, {}}, Twist<double>(V(), V(0, 0, -0.3)), 0.05);
  EXPECT_LE(n.q[2], 1.2);
  // The velocity limits scale the whole motion: its direction is the unlimited one's.
  const ChainArm fast(six_joint_arm(1.2, 100.0), kNames), slow(six_joint_arm(1.2, 0.05), kNames);
  const Twist<double> v(V(0.2, 0.1, -0.1), V(0.1, -0.2, 0.05));
  const std::vector<double> a = fast.resolve(kQ, v, 0.01), b = slow.resolve(kQ, v, 0.01);
  double na = 0, nb = 0, ab = 0;
  for (int i = 0; i < 6; ++i) na += a[i] * a[i], nb += b[i] * b[i], ab += a[i] * b[i];
  EXPECT_NEAR(ab / std::sqrt(na * nb), 1.0, 1e-12);
  EXPECT_LT(std::sqrt(nb), std::sqrt(na));
}

void expect_error(const std::function<void()>& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no error (expected one naming '" << part << "')";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(ChainArm, BadInputsAreErrorsNamingTheJoint) {
  const ChainArm arm(six_joint_arm(), kNames);
  const Twist<double> v(V(), V(0.1, 0, 0));
  expect_error([&] { arm.step({{0.1, 0.2}, {}}, v, 0.01); }, "2 joint values for 6 joints");
  expect_error([&] { arm.step({{0, 0, NAN, 0, 0, 0}, {}}, v, 0.01); }, "joint 'j3' is not finite");
  expect_error([&] { arm.step({{0, 0, 0, 0, 3.0, 0}, {}}, v, 0.01); }, "joint 'j5' = 3 is outside its limits");
  expect_error([&] { arm.step({kQ, {}}, v, 0.0); }, "dt must be finite and > 0");
  expect_error([&] { arm.step({kQ, {}}, Twist<double>(V(NAN, 0, 0), V()), 0.01); }, "twist is not finite");
  expect_error([&] { arm.tip({0, 0, 0}); }, "3 joint values");
  Chain<double> slow = six_joint_arm();
  slow.velocity[3] = 0;
  expect_error([&] { ChainArm(slow, kNames); }, "joint 'j4' needs a finite velocity limit > 0");
  Chain<double> crossed = six_joint_arm();
  crossed.lower[1] = 1, crossed.upper[1] = -1;
  expect_error([&] { ChainArm(crossed, kNames); }, "joint 'j2': its lower limit");
  expect_error([&] { ChainArm(six_joint_arm(), {"a"}); }, "1 joint names for 6 joints");
  expect_error([&] { ChainArm(Chain<double>{}, {}); }, "movable joints");
  expect_error([&] { ChainArm(six_joint_arm(), kNames, Motorf(), -1.0); }, "damping");
  expect_error([&] { ChainArm(six_joint_arm(), kNames, Motorf::from_translation({NAN, 0, 0})); }, "base pose is not finite");
  ChainArm with_spheres(six_joint_arm(), kNames);
  expect_error([&] { with_spheres.set_spheres({{9, {0, 0, 0}, 0.05}}); }, "sphere 0: link 9 is not on the chain");
  expect_error([&] { with_spheres.set_spheres({{2, {0, 0, 0}, 0.05}, {3, {0, 0, 0}, 0.0}}); }, "sphere 1: the radius");
  expect_error([&] { with_spheres.set_spheres({{2, {NAN, 0, 0}, 0.05}}); }, "sphere 0: the centre is not finite");
  EXPECT_TRUE(with_spheres.spheres().empty()) << "a refused set leaves the spheres as they were";
  with_spheres.set_spheres({{7, {0.01, 0, 0}, 0.03}});
  const std::vector<world::Sphere> posed = with_spheres.posed_spheres(kQ);
  ASSERT_EQ(posed.size(), 1u);
  EXPECT_LT(norm(posed[0].centre - Vec3<float>::cast(with_spheres.tip(kQ).act(V(0.01, 0, 0)))), 1e-6f);
  // A refused step leaves nothing changed: the arm is the same object, and its next step works.
  EXPECT_NO_THROW(arm.step({kQ, {}}, v, 0.01));
}

// The avoidance step: rows of weight 0 change nothing (bit for bit the plain step); an active row
// moves its sphere its way, the tool still mostly on its task; bad rows are refused by index.
TEST(ChainArm, AvoidanceRowsPushTheirSphereAndOnlyThen) {
  ChainArm arm(six_joint_arm(), kNames);
  arm.set_spheres({{3, {0.2, 0, 0}, 0.05}, {5, {0.05, 0, 0}, 0.04}});
  const Twist<double> v(V(0.1, 0, 0), V(0.05, -0.1, 0.02));
  const ChainState plain = arm.step({kQ, {}}, v, 0.01);
  const ChainState zero = arm.step({kQ, {}}, v, 0.01, {{0, V(0, 0, 0.3), 0.0}, {1, V(0.3, 0, 0), 0.0}});
  EXPECT_EQ(zero.q, plain.q);
  EXPECT_EQ(zero.dq, plain.dq);
  // Sphere 0 (on the elbow's link) asked to move up at 0.3 m/s with weight 1.
  const V up(0, 0, 1);
  const auto sphere_velocity = [&](const ChainState& n) {
    const Vec3<float> a = arm.posed_spheres(kQ)[0].centre, b = arm.posed_spheres(n.q)[0].centre;
    return Vec3<double>::cast(b - a) * 100.0;
  };
  // The weight trades the tool's task against the push: a heavier row pushes more and follows the
  // tool's twist less (a six-joint arm has no null space to spare).
  const auto task_gap = [&](const Twist<double>& a) {
    double g = 0;
    for (int i = 0; i < 6; ++i) g += (a[i] - v[i]) * (a[i] - v[i]);
    return std::sqrt(g);
  };
  Twist<double> light_twist, heavy_twist;
  const ChainState light = arm.step({kQ, {}}, v, 0.01, {{0, up * 0.3, 0.1}}, &light_twist);
  const ChainState heavy = arm.step({kQ, {}}, v, 0.01, {{0, up * 0.3, 1.0}}, &heavy_twist);
  EXPECT_GT(dot(sphere_velocity(light), up), dot(sphere_velocity(plain), up));
  EXPECT_GT(dot(sphere_velocity(heavy), up), dot(sphere_velocity(light), up) + 0.05);
  EXPECT_LT(task_gap(light_twist), task_gap(heavy_twist));
  expect_error([&] { arm.step({kQ, {}}, v, 0.01, {{2, up, 1.0}}); }, "avoid[0] names sphere 2 of 2");
  expect_error(
      [&] {
        arm.step({kQ, {}}, v, 0.01, {{0, up, 1.0}, {1, V(NAN, 0, 0), 1.0}});
      },
      "avoid[1]: the velocity is not finite");
  expect_error([&] { arm.step({kQ, {}}, v, 0.01, {{0, up, -1.0}}); }, "avoid[0]: the weight must be finite and >= 0");
  // The limits still hold with avoidance.
  const ChainArm slow(six_joint_arm(1.2, 0.05), kNames);
  ChainArm slow_spheres = slow;
  slow_spheres.set_spheres({{3, {0.2, 0, 0}, 0.05}});
  const ChainState lim = slow_spheres.step({kQ, {}}, v, 0.01, {{0, up * 3.0, 10.0}});
  for (double d : lim.dq) EXPECT_LE(std::fabs(d), 0.05 * (1 + 1e-12));
}

// The planner drives a chain arm: every sample's pose is the arm's FK at that sample's joints,
// within the limits, and the goal agents close in on the goal.
TEST(ChainArm, PlannerRollsOutTheChain) {
  const auto arm = std::make_shared<ChainArm>(six_joint_arm(), kNames, Motorf::from_translation({0.0f, 0.0f, 0.2f}));
  planner::PlannerSettings ps;
  ps.steps = 60;
  ps.robot = planner::RobotModel::chain_arm(arm);
  planner::Planner p(planner::multi_ensemble(), ps);
  world::SphereWorld w;
  w.append(world::sample(world::Sphere{{0.6f, 0.3f, 0.5f}, 0.06f}, 0.01f));
  p.set_world(world::make_snapshot(std::move(w)));
  planner::RobotState s;
  s.chain.q = kQ;
  s.agent.pose = arm->pose(kQ);
  const Motorf goal(s.agent.pose.rotor, s.agent.pose.translation + Vec3<float>(0.1f, 0.15f, -0.1f));
  const planner::Rollouts& r = p.plan(s, goal).rollouts;
  ASSERT_EQ(r.dof, 6);
  ASSERT_EQ(r.chain_q.size(), r.poses.size() * 6);
  float worst = 0;
  for (std::size_t i = 0; i < r.poses.size(); ++i) {
    const std::vector<double> q(r.chain_q.begin() + static_cast<std::ptrdiff_t>(6 * i),
                                r.chain_q.begin() + static_cast<std::ptrdiff_t>(6 * i + 6));
    for (double v : q) ASSERT_TRUE(v >= -2.5 && v <= 2.5) << "sample " << i;
    worst = std::max(worst, norm(arm->pose(q).translation - r.poses[i].translation));
  }
  EXPECT_LT(worst, 1e-5f);
  const int goal_agent = 4, last = r.steps - 1;  // multi_ensemble's goal agent (r_d 1 m)
  EXPECT_LT(norm(r.pose(goal_agent, last).translation - goal.translation), norm(s.agent.pose.translation - goal.translation));
}

}  // namespace
}  // namespace gmapp::robot
