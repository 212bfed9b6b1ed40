// Robots from URDF (robot/urdf.hpp) on the real robot descriptions in ../shared/data/real/robots
// ($GMAPP_DATA_DIR/real/robots where set): FK equal to the built-in Panda's DH model and to KDL
// (a KDL::Chain built here from urdfdom's model), Jacobians against finite differences, the sphere
// covers against the URDF's shapes and the STL meshes' vertices, the sphere file, and every error.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <urdf_parser/urdf_parser.h>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/robot/chain_arm.hpp"
#include "gmapp/world/primitives.hpp"
#include "gmapp/world/snapshot.hpp"
#include "gmapp/robot/panda.hpp"
#include "gmapp/robot/urdf.hpp"

namespace gmapp::robot {
namespace {

namespace fs = std::filesystem;
using V = Vec3<double>;
constexpr double kPi = 3.14159265358979323846;

fs::path robots_dir() {
  const char* env = std::getenv("GMAPP_DATA_DIR");
  if (env != nullptr && *env != '\0') return fs::path(env) / "real" / "robots";
  return fs::path(GMAPP_TEST_ROBOTS_DIR);
}
#define REQUIRE_ROBOTS()                                      \
  if (!fs::is_directory(robots_dir() / "example-robot-data")) \
  GTEST_SKIP() << "no robot descriptions in " << robots_dir() << " (../shared/data/real/robots, or set GMAPP_DATA_DIR)"

fs::path erd() { return robots_dir() / "example-robot-data" / "robots"; }
std::string panda_collision() { return (erd() / "panda_description/urdf/panda_collision.urdf").string(); }
std::string panda_meshes() { return (erd() / "panda_description/urdf/panda.urdf").string(); }
std::string ur5() { return (erd() / "ur_description/urdf/ur5_robot.urdf").string(); }

UrdfOptions options(const std::string& base, const std::string& tip, bool spheres = true) {
  UrdfOptions o;
  o.base = base;
  o.tip = tip;
  o.spheres = spheres;
  o.package_paths = {robots_dir().string()};
  return o;
}

std::vector<double> random_q(const UrdfRobot& r, std::mt19937& rng) {
  std::vector<double> q;
  for (const UrdfJoint& j : r.joints) {
    const double lo = std::isfinite(j.lower) ? j.lower : -kPi, hi = std::isfinite(j.upper) ? j.upper : kPi;
    q.push_back(std::uniform_real_distribution<double>(lo, hi)(rng));
  }
  return q;
}

void expect_same_pose(const Motord& a, const Motord& b, double tol, const std::string& what) {
  double ma[16], mb[16];
  a.to_matrix(ma);
  b.to_matrix(mb);
  for (int k = 0; k < 12; ++k) ASSERT_NEAR(ma[k], mb[k], tol) << what << " entry " << k;
}

// A folder of small files for the error cases, removed at the end.
class TempDir {
 public:
  TempDir() : dir_(fs::temp_directory_path() / ("gmapp_urdf_" + std::to_string(::getpid()))) { fs::create_directories(dir_); }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  const fs::path& path() const { return dir_; }

 private:
  fs::path dir_;
};

// --- kinematics ------------------------------------------------------------------------------------

TEST(Urdf, PandaEqualsTheBuiltInDhModel) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(panda_collision(), options("panda_link0", "panda_hand_tcp"));
  ASSERT_EQ(r.joints.size(), 7u);
  const std::vector<std::string> links = {"panda_link0", "panda_link1", "panda_link2",   "panda_link3",
                                          "panda_link4", "panda_link5", "panda_link6",   "panda_link7",
                                          "panda_link8", "panda_hand",  "panda_hand_tcp"};
  EXPECT_EQ(r.links, links);
  for (int i = 0; i < 7; ++i) {
    EXPECT_EQ(r.joints[i].name, "panda_joint" + std::to_string(i + 1));
    EXPECT_EQ(r.joints[i].lower, PandaModel::q_min[i]);
    EXPECT_EQ(r.joints[i].upper, PandaModel::q_max[i]);
    EXPECT_EQ(r.joints[i].velocity, PandaModel::dq_max[i]);
  }
  std::mt19937 rng(11);
  double worst = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const std::vector<double> q = random_q(r, rng);
    JointVector qp;
    for (int i = 0; i < 7; ++i) qp[i] = q[static_cast<std::size_t>(i)];
    const std::vector<Motord> f = r.frames(q);
    const auto dh = panda_link_frames(qp);
    for (int i = 0; i <= 8; ++i) expect_same_pose(f[static_cast<std::size_t>(i)], dh[i], 1e-12, links[i]);
    expect_same_pose(f[10], panda_tcp(qp), 1e-12, "panda_hand_tcp");
    worst = std::max(worst, norm(f[10].translation - panda_tcp(qp).translation));
  }
  std::cout << "[ numbers  ] panda_hand_tcp against panda_tcp: largest |p - p_DH| " << worst << " m over 200 configurations\n";
}

// The Panda from its URDF as a ChainArm moves as the built-in PandaArm: the same resolution rule
// (one definition, src/robot/joint_resolve.hpp) on the URDF's chain, to rounding, also where
// position and velocity limits cut the step.
TEST(Urdf, PandaChainArmStepsAsThePandaArm) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(panda_collision(), options("panda_link0", "panda_hand_tcp", false));
  const Motorf base = Motorf::from_translation({0.1f, -0.2f, 0.3f});
  const ChainArm chain(r, base);
  PandaArm panda;
  panda.base = base;
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  double worst_q = 0, worst_dq = 0, worst_twist = 0;
  int limited_steps = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<double> q = random_q(r, rng);
    if (trial % 3 == 0)
      q[static_cast<std::size_t>(trial % 7)] = r.joints[static_cast<std::size_t>(trial % 7)].upper;  // on a limit
    PandaState ps;
    for (int i = 0; i < 7; ++i) ps.q[i] = q[static_cast<std::size_t>(i)];
    const Twist<double> v(V(u(rng), u(rng), u(rng)) * (trial % 2 ? 4.0 : 1.0), V(u(rng), u(rng), u(rng)));
    Twist<double> a_chain, a_panda;
    bool l_chain = false, l_panda = false;
    const ChainState n = chain.step({q, {}}, v, 0.02, &a_chain, &l_chain);
    const PandaState m = panda.step(ps, v, 0.02, &a_panda, &l_panda);
    EXPECT_EQ(l_chain, l_panda) << "trial " << trial;
    limited_steps += l_panda;
    for (int i = 0; i < 7; ++i) {
      worst_q = std::max(worst_q, std::fabs(n.q[static_cast<std::size_t>(i)] - m.q[i]));
      worst_dq = std::max(worst_dq, std::fabs(n.dq[static_cast<std::size_t>(i)] - m.dq[i]));
    }
    for (int i = 0; i < 6; ++i) worst_twist = std::max(worst_twist, std::fabs(a_chain[i] - a_panda[i]));
    const Motorf pc = chain.pose(q), pp = panda.pose(ps.q);
    EXPECT_LT(norm(pc.translation - pp.translation), 1e-6f) << "trial " << trial;
  }
  std::cout << "[ numbers  ] ChainArm (URDF) against PandaArm over 300 steps: |q| " << worst_q << ", |dq| " << worst_dq
            << ", |achieved twist| " << worst_twist << "; " << limited_steps << " steps limited\n";
  EXPECT_LT(worst_q, 1e-9);
  EXPECT_LT(worst_dq, 1e-7);
  EXPECT_LT(worst_twist, 1e-7);
  EXPECT_GT(limited_steps, 50);
}

// The planner driving the Panda's URDF as a chain arm plans as it does with the built-in Panda:
// the same rollouts to rounding (poses, joints, costs, the best agent), and a chain arm plans from
// its joints, refusing a state of the wrong length by name.
TEST(Urdf, PlannerWithTheChainArmPlansAsWithThePanda) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(panda_collision(), options("panda_link0", "panda_hand_tcp", false));
  world::SphereWorld w;
  w.append(world::sample(world::Sphere{{0.5f, 0.1f, 0.35f}, 0.06f}, 0.01f));
  const world::SnapshotPtr snap = world::make_snapshot(std::move(w));
  planner::PlannerSettings builtin, chain;
  builtin.steps = chain.steps = 60;
  builtin.robot = planner::RobotModel::panda_at(Motorf());
  chain.robot = planner::RobotModel::chain_arm(std::make_shared<ChainArm>(r));
  planner::Planner pb(planner::multi_ensemble(), builtin), pc(planner::multi_ensemble(), chain);
  pb.set_world(snap);
  pc.set_world(snap);
  planner::RobotState sb, sc;
  sb.joints.q = kPandaReady;
  sb.agent.pose = panda_fk(sb.joints.q);
  sc.chain.q.assign(kPandaReady.begin(), kPandaReady.end());
  sc.agent.pose = sb.agent.pose;
  const Motorf goal(Rotor<float>::from_rotation_vector({3.14159265f, 0, 0}), {0.6f, 0.25f, 0.3f});
  const planner::PlanResult& b = pb.plan(sb, goal);
  const planner::PlanResult& c = pc.plan(sc, goal);
  ASSERT_EQ(c.rollouts.dof, 7);
  ASSERT_EQ(c.rollouts.chain_q.size(), c.rollouts.poses.size() * 7);
  EXPECT_TRUE(c.rollouts.joints.empty());
  double worst_q = 0;
  float worst_p = 0;
  for (std::size_t i = 0; i < b.rollouts.poses.size(); ++i) {
    worst_p = std::max(worst_p, norm(b.rollouts.poses[i].translation - c.rollouts.poses[i].translation));
    for (int j = 0; j < 7; ++j) worst_q = std::max(worst_q, std::fabs(b.rollouts.joints[i][j] - c.rollouts.chain_q[i * 7 + j]));
  }
  std::cout << "[ numbers  ] planner, Panda URDF chain against the built-in Panda: |q| " << worst_q << " rad, |p| " << worst_p
            << " m over " << b.rollouts.poses.size() << " samples\n";
  EXPECT_LT(worst_q, 1e-4);
  EXPECT_LT(worst_p, 1e-4f);
  EXPECT_EQ(b.best, c.best);
  for (std::size_t a = 0; a < b.rollouts.costs.size(); ++a)
    EXPECT_NEAR(b.rollouts.costs[a].total, c.rollouts.costs[a].total, 1e-3 * (1 + std::fabs(b.rollouts.costs[a].total))) << a;
  // An arm plans from its joints.
  EXPECT_THROW(pc.plan(sc.agent, goal), Error);
  planner::RobotState short_q = sc;
  short_q.chain.q.pop_back();
  try {
    pc.plan(short_q, goal);
    ADD_FAILURE() << "a joint state of the wrong length was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("6 joint values for 7 joints"), std::string::npos) << e.what();
  }
  planner::RobotState outside = sc;
  outside.chain.q[3] = 0.0;  // panda_joint4's range is [-3.0718, -0.0698]
  try {
    pc.plan(outside, goal);
    ADD_FAILURE() << "joints outside the limits were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("joint 'panda_joint4'"), std::string::npos) << e.what();
  }
  planner::PlannerSettings none = chain;
  none.robot.arm = nullptr;
  EXPECT_THROW(planner::Planner(planner::apf_pair(), none), Error);
}

// A closed-loop trial with the Panda's URDF as a chain arm runs as with the built-in Panda (a
// fixed plan time: the same trial to rounding), and reports the arm's clearance from the URDF's
// own collision spheres.
TEST(Urdf, ClosedLoopTrialWithTheChainArmRunsAsWithThePanda) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(panda_collision(), options("panda_link0", "panda_hand_tcp"));
  ASSERT_FALSE(r.spheres.empty());
  eval::Scene sc;
  sc.name = "panda_small";
  sc.robot = "panda";
  sc.add(world::Sphere{{0.4035f, -0.065f, 0.3135f}, 0.04f});
  sc.q_start = kPandaReady;
  sc.arm_q_start.assign(kPandaReady.begin(), kPandaReady.end());
  sc.start = panda_fk(sc.q_start);
  sc.goal = Motorf(Rotor<float>::from_rotation_vector({3.14159265f, 0, 0}), {0.5f, -0.25f, 0.3f});
  sc.time_limit = 20.0f;
  eval::SimSettings fixed;
  fixed.fixed_plan_time = 0.004f;
  planner::PlannerSettings builtin, chain;
  builtin.steps = chain.steps = 100;
  builtin.robot = planner::RobotModel::panda_at(sc.robot_base);
  const auto arm = std::make_shared<ChainArm>(r, sc.robot_base);
  chain.robot = planner::RobotModel::chain_arm(arm);
  chain.robot.whole_body.enabled = false;  // the built-in Panda's links are reported only
  planner::Planner pb(planner::mfi_pair(), builtin), pc(planner::mfi_pair(), chain);
  const eval::TrialResult b = eval::simulate(sc, pb, fixed);
  const eval::TrialResult c = eval::simulate(sc, pc, fixed);
  EXPECT_TRUE(b.success);
  EXPECT_EQ(c.success, b.success);
  EXPECT_EQ(c.collided, b.collided);
  EXPECT_EQ(c.switches, b.switches);
  EXPECT_NEAR(c.t_m, b.t_m, 0.02f);
  ASSERT_EQ(c.arm_dof, 7);
  ASSERT_EQ(c.arm_joints.size(), 7 * c.path.size());
  for (std::size_t i = 0; i < c.path.size(); ++i) {
    const std::vector<double> q(c.arm_joints.begin() + static_cast<std::ptrdiff_t>(7 * i),
                                c.arm_joints.begin() + static_cast<std::ptrdiff_t>(7 * i + 7));
    ASSERT_LT(norm(arm->pose(q).translation - c.path[i]), 1e-5f) << "the path is FK of the joints, tick " << i;
  }
  EXPECT_TRUE(std::isfinite(c.arm_clearance));
  EXPECT_FALSE(c.arm_contact);
  EXPECT_TRUE(c.joints.empty());
  // The arm's spheres are the URDF's, posed in the world.
  const std::vector<double> q0 = sc.arm_q_start;
  const std::vector<world::Sphere> posed = arm->posed_spheres(q0);
  const std::vector<UrdfSphere> in_base = r.posed_spheres(q0);
  ASSERT_EQ(posed.size(), in_base.size());
  for (std::size_t i = 0; i < posed.size(); ++i) {
    EXPECT_LT(norm(posed[i].centre - sc.robot_base.act(Vec3<float>::cast(in_base[i].centre))), 1e-6f) << i;
    EXPECT_FLOAT_EQ(posed[i].radius, static_cast<float>(in_base[i].radius)) << i;
  }
  // The chain arm needs its start configuration.
  eval::Scene no_start = sc;
  no_start.arm_q_start.clear();
  EXPECT_THROW(eval::simulate(no_start, pc, fixed), Error);
}

// A scene naming a URDF arm: read, written back and read again to the same arm, start
// configuration and start pose; its variations turn the joints within the limits and start where
// the arm is.
TEST(Urdf, SceneWithAUrdfArmRoundTripsAndVaries) {
  REQUIRE_ROBOTS();
  const std::string text = R"({"robot": {"urdf": ")" + panda_collision() +
                           R"(", "tip": "panda_hand_tcp", "base": {"position": [0.1, 0, 0]},
      "q_start": [0, -0.785398, 0, -2.356194, 0, 1.570796, 0.785398]},
      "goal": {"position": [0.5, 0.1, 0.3]}, "balls": [{"centre": [0.6, -0.3, 0.2], "radius": 0.05}]})";
  const eval::Scene a = eval::parse_scene_json(text);
  ASSERT_EQ(a.robot, "urdf");
  ASSERT_NE(a.arm.arm, nullptr);
  EXPECT_EQ(a.arm.tip, "panda_hand_tcp");
  EXPECT_EQ(a.arm_q_start.size(), 7u);
  EXPECT_LT(norm(a.start.translation - a.arm.arm->pose(a.arm_q_start).translation), 1e-6f);
  EXPECT_LT(norm(a.robot_base.translation - Vec3<float>(0.1f, 0, 0)), 1e-7f);
  const eval::Scene b = eval::parse_scene_json(eval::to_scene_json(a));
  EXPECT_EQ(b.robot, "urdf");
  EXPECT_EQ(b.arm.urdf, a.arm.urdf);
  EXPECT_EQ(b.arm_q_start, a.arm_q_start);
  EXPECT_LT(norm(b.start.translation - a.start.translation), 1e-6f);
  for (std::uint32_t k = 1; k <= 5; ++k) {
    const eval::Scene v = eval::varied_scene(a, k);
    ASSERT_EQ(v.arm_q_start.size(), 7u);
    EXPECT_NO_THROW(v.arm.arm->validate(v.arm_q_start)) << k;
    EXPECT_NE(v.arm_q_start, a.arm_q_start) << k;
    EXPECT_LT(norm(v.start.translation - v.arm.arm->pose(v.arm_q_start).translation), 1e-6f) << k;
  }
  // Without q_start the arm starts at zeros clamped into its limits.
  const eval::Scene z = eval::parse_scene_json(R"({"robot": {"urdf": ")" + panda_collision() + R"(", "tip": "panda_hand_tcp"}})");
  EXPECT_EQ(z.arm_q_start[3], -0.0698);
  EXPECT_EQ(z.arm_q_start[0], 0.0);
  EXPECT_THROW(eval::parse_scene_json(R"({"robot": {"urdf": ")" + panda_collision() +
                                      R"(", "tip": "panda_hand_tcp"}, "q_start": [0, 0, 0, -1, 0, 1, 0]})"),
               Error);
}

// Whole-body avoidance: a ball where a link sphere of the arm passes on its way (found from a
// trial in the free scene: the sphere of links 2-5 that has moved most halfway through it, the
// ball just ahead of its position then, clear of every sphere at the start). Without whole-body avoidance the
// links touch the ball (reported, not judged); with it they keep clear, and the tool still
// reaches the goal.
TEST(Urdf, WholeBodyAvoidanceKeepsTheLinksClear) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(panda_collision(), options("panda_link0", "panda_hand_tcp"));
  const auto arm = std::make_shared<ChainArm>(r);
  const std::vector<double> q0(kPandaReady.begin(), kPandaReady.end());
  eval::Scene sc;
  sc.name = "link_ball";
  sc.robot = "panda";
  sc.arm_q_start = q0;
  sc.start = arm->pose(q0);
  sc.goal = Motorf(Rotor<float>::from_rotation_vector({3.14159265f, 0, 0}), {0.2f, -0.45f, 0.35f});
  sc.time_limit = 20.0f;
  sc.add(world::Sphere{{5.0f, 5.0f, 5.0f}, 0.01f});  // out of reach: the free scene
  eval::SimSettings fixed;
  fixed.fixed_plan_time = 0.004f;
  planner::PlannerSettings off, on;
  off.steps = on.steps = 100;
  on.robot = planner::RobotModel::chain_arm(arm);
  EXPECT_TRUE(on.robot.whole_body.enabled) << "whole-body avoidance is a chain arm's default";
  off.robot = on.robot;
  off.robot.whole_body.enabled = false;
  planner::Planner p_off(planner::mfi_pair(), off), p_on(planner::mfi_pair(), on);
  const eval::TrialResult free = eval::simulate(sc, p_off, fixed);
  ASSERT_TRUE(free.success);
  const std::size_t tick = free.path.size() / 2;
  const std::vector<double> qt(free.arm_joints.begin() + static_cast<std::ptrdiff_t>(7 * tick),
                               free.arm_joints.begin() + static_cast<std::ptrdiff_t>(7 * tick + 7));
  const std::vector<world::Sphere> s0 = arm->posed_spheres(q0), st = arm->posed_spheres(qt);
  std::size_t most = 0;
  float moved = -1;
  for (std::size_t i = 0; i < s0.size(); ++i) {
    const int link = r.spheres[i].link;
    if (link < 2 || link > 5) continue;
    const float m = norm(st[i].centre - s0[i].centre);
    if (m > moved) moved = m, most = i;
  }
  std::cout << "[ numbers  ] free trial: T_M " << free.t_m << " s, sphere " << most << " moved " << moved << " m by tick " << tick
            << "\n";
  ASSERT_GT(moved, 0.03f);
  const world::Sphere ball{st[most].centre + (st[most].centre - s0[most].centre) * (0.02f / moved), 0.03f};
  float start_clear = 1e9f;
  for (const world::Sphere& sp : s0) start_clear = std::min(start_clear, norm(sp.centre - ball.centre) - sp.radius - ball.radius);
  ASSERT_GT(start_clear, 0.0f) << "the ball must not touch the arm at the start";
  ASSERT_GT(norm(sc.start.translation - ball.centre), 0.2f);
  sc.add(ball);
  const eval::TrialResult a = eval::simulate(sc, p_off, fixed);
  const eval::TrialResult b = eval::simulate(sc, p_on, fixed);
  std::cout << "[ numbers  ] link ball (sphere " << most << " on link " << r.links[static_cast<std::size_t>(r.spheres[most].link)]
            << ", start clearance " << start_clear << " m): arm L_min " << a.arm_clearance
            << " m without whole-body avoidance (success " << a.success << ", T_M " << a.t_m << " s), " << b.arm_clearance
            << " m with it (success " << b.success << ", collided " << b.collided << ", T_M " << b.t_m << " s)\n";
  EXPECT_TRUE(a.arm_contact);
  EXPECT_FALSE(b.arm_contact);
  EXPECT_GT(b.arm_clearance, 0.0f);
  EXPECT_TRUE(b.success);
  EXPECT_FALSE(b.collided);
}

KDL::Frame kdl_frame(const urdf::Pose& p) {
  return KDL::Frame(KDL::Rotation::Quaternion(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w),
                    KDL::Vector(p.position.x, p.position.y, p.position.z));
}

// The KDL chain from base to tip: one segment a joint, the joint's axis in the parent's frame.
KDL::Chain kdl_chain(const urdf::ModelInterface& m, const std::string& base, const std::string& tip) {
  std::vector<urdf::LinkConstSharedPtr> path;
  for (urdf::LinkConstSharedPtr l = m.getLink(tip); l && l->name != base; l = l->getParent()) path.insert(path.begin(), l);
  KDL::Chain chain;
  for (const auto& l : path) {
    const urdf::Joint& j = *l->parent_joint;
    const KDL::Frame f = kdl_frame(j.parent_to_joint_origin_transform);
    KDL::Vector axis = f.M * KDL::Vector(j.axis.x, j.axis.y, j.axis.z);
    axis.Normalize();
    KDL::Joint kj(j.name, KDL::Joint::None);
    if (j.type == urdf::Joint::PRISMATIC) kj = KDL::Joint(j.name, f.p, axis, KDL::Joint::TransAxis);
    if (j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS)
      kj = KDL::Joint(j.name, f.p, axis, KDL::Joint::RotAxis);
    chain.addSegment(KDL::Segment(l->name, kj, f));
  }
  return chain;
}

struct ChainCase {
  std::string file, base, tip;
};

TEST(Urdf, FramesEqualKdlOnEveryRobot) {
  REQUIRE_ROBOTS();
  // Every robot, both Panda files, and chains through a prismatic joint (a finger) and from the
  // UR5's 'world' root.
  const std::vector<ChainCase> cases = {{panda_collision(), "panda_link0", "panda_hand_tcp"},
                                        {panda_collision(), "panda_link0", "panda_leftfinger"},
                                        {panda_collision(), "panda_link3", "panda_leftfinger"},
                                        {panda_meshes(), "panda_link0", "panda_hand_tcp"},
                                        {panda_meshes(), "", "panda_leftfinger"},
                                        {ur5(), "base_link", "tool0"},
                                        {ur5(), "", "ee_link"},
                                        {ur5(), "shoulder_link", "wrist_2_link"}};
  std::mt19937 rng(7);
  for (const ChainCase& c : cases) {
    SCOPED_TRACE(c.file + " " + c.base + " → " + c.tip);
    const UrdfRobot r = load_urdf(c.file, options(c.base, c.tip, false));
    const urdf::ModelInterfaceSharedPtr m = urdf::parseURDFFile(c.file);
    ASSERT_TRUE(m);
    const KDL::Chain kc = kdl_chain(*m, r.base, c.tip);
    ASSERT_EQ(static_cast<int>(kc.getNrOfSegments()), r.chain.num_links - 1);
    ASSERT_EQ(kc.getNrOfJoints(), r.joints.size());
    KDL::ChainFkSolverPos_recursive fk(kc);
    double worst = 0;
    for (int trial = 0; trial < 100; ++trial) {
      const std::vector<double> q = random_q(r, rng);
      KDL::JntArray kq(static_cast<unsigned>(q.size()));
      for (std::size_t i = 0; i < q.size(); ++i) kq(static_cast<unsigned>(i)) = q[i];
      const std::vector<Motord> f = r.frames(q);
      for (int i = 1; i < r.chain.num_links; ++i) {
        KDL::Frame kf;
        ASSERT_GE(fk.JntToCart(kq, kf, i), 0);
        const Motord& g = f[static_cast<std::size_t>(i)];
        const V p = g.translation;
        worst = std::max({worst, std::abs(p.x - kf.p.x()), std::abs(p.y - kf.p.y()), std::abs(p.z - kf.p.z())});
        double mg[16];
        g.to_matrix(mg);
        for (int a = 0; a < 3; ++a)
          for (int b = 0; b < 3; ++b) ASSERT_NEAR(mg[4 * a + b], kf.M(a, b), 1e-12) << r.links[static_cast<std::size_t>(i)];
      }
    }
    EXPECT_LE(worst, 1e-9);
    std::cout << "[ numbers  ] " << fs::path(c.file).filename().string() << " " << r.base << " -> " << c.tip
              << ": largest |p - p_KDL| " << worst << " m over 100 configurations\n";
  }
}

template <class T>
void jacobian_against_differences(const UrdfRobot& r, T h, T tol) {
  const Chain<T> c = r.chain.cast<T>();
  std::mt19937 rng(13);
  for (int trial = 0; trial < 10; ++trial) {
    const std::vector<double> qd = random_q(r, rng);
    std::vector<T> q(qd.begin(), qd.end());
    Motor<T> f[kMaxChainLinks];
    link_frames(c, q.data(), f);
    for (const UrdfSphere& s : r.spheres) {
      const Vec3<T> local(T(s.centre.x), T(s.centre.y), T(s.centre.z));
      const ChainJacobian<T> jac = point_jacobian(c, f, s.link, f[s.link].act(local));
      for (int j = 0; j < c.num_joints; ++j) {
        std::vector<T> qp = q, qm = q;
        qp[static_cast<std::size_t>(j)] += h;
        qm[static_cast<std::size_t>(j)] -= h;
        Motor<T> fp[kMaxChainLinks], fm[kMaxChainLinks];
        link_frames(c, qp.data(), fp);
        link_frames(c, qm.data(), fm);
        const Vec3<T> v = (fp[s.link].act(local) - fm[s.link].act(local)) * (T(1) / (T(2) * h));
        const Vec3<T> w = (fp[s.link].rotor * fm[s.link].rotor.reverse()).to_rotation_vector() * (T(1) / (T(2) * h));
        const T num[6] = {w.x, w.y, w.z, v.x, v.y, v.z};
        for (int row = 0; row < 6; ++row) ASSERT_NEAR(jac(row, j), num[row], tol) << "link " << s.link << " joint " << j;
      }
    }
  }
}

TEST(Urdf, JacobiansOfEverySphereMatchFiniteDifferences) {
  REQUIRE_ROBOTS();
  for (const ChainCase& c :
       {ChainCase{panda_collision(), "panda_link0", "panda_hand_tcp"}, ChainCase{ur5(), "base_link", "tool0"}}) {
    SCOPED_TRACE(c.file);
    UrdfOptions o = options(c.base, c.tip);
    o.max_bulge = 0.04;  // fewer spheres: the points, not the cover, are under test here
    const UrdfRobot r = load_urdf(c.file, o);
    ASSERT_FALSE(r.spheres.empty());
    jacobian_against_differences<double>(r, 1e-6, 1e-8);
    jacobian_against_differences<float>(r, 1e-2f, 3e-3f);
  }
}

// --- spheres ---------------------------------------------------------------------------------------

bool inside_any(const UrdfRobot& r, int link, const V& p) {
  for (const UrdfSphere& s : r.spheres)
    if (s.link == link && norm(p - s.centre) <= s.radius * (1 + 1e-12) + 1e-12) return true;
  return false;
}

Motord to_motor(const urdf::Pose& p) {
  return Motord(Rotor<double>(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z).normalized(),
                V(p.position.x, p.position.y, p.position.z));
}

// Points of a shape in its own frame: the ball, a grid through the box, the cylinder's discs.
std::vector<V> shape_points(const urdf::Geometry& g) {
  std::vector<V> pts;
  const int n = 16;
  if (g.type == urdf::Geometry::BOX) {
    const auto& d = static_cast<const urdf::Box&>(g).dim;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j)
        for (int k = 0; k <= n; ++k)
          pts.emplace_back(d.x * (i / double(n) - 0.5), d.y * (j / double(n) - 0.5), d.z * (k / double(n) - 0.5));
  } else if (g.type == urdf::Geometry::CYLINDER || g.type == urdf::Geometry::SPHERE) {
    const bool cyl = g.type == urdf::Geometry::CYLINDER;
    const double r = cyl ? static_cast<const urdf::Cylinder&>(g).radius : static_cast<const urdf::Sphere&>(g).radius;
    const double l = cyl ? static_cast<const urdf::Cylinder&>(g).length : 2 * r;
    for (int i = 0; i <= n; ++i)
      for (int k = 0; k <= n; ++k)
        for (int a = 0; a < 48; ++a) {
          const double z = -l / 2 + l * i / n;
          const double rr = (cyl ? r : std::sqrt(std::max(r * r - z * z, 0.0))) * k / n, ang = 2 * kPi * a / 48;
          pts.emplace_back(rr * std::cos(ang), rr * std::sin(ang), z);
        }
  }
  return pts;
}

TEST(Urdf, PandaSpheresCoverEveryPrimitive) {
  REQUIRE_ROBOTS();
  UrdfOptions o = options("panda_link0", "panda_hand_tcp");
  o.max_bulge = 0.01;
  const UrdfRobot r = load_urdf(panda_collision(), o);
  EXPECT_EQ(r.sphere_source, SphereSource::primitives);
  EXPECT_GT(r.cover_bulge, 0);
  EXPECT_LE(r.cover_bulge, 0.01);
  const urdf::ModelInterfaceSharedPtr m = urdf::parseURDFFile(panda_collision());
  int shapes = 0;
  for (std::size_t i = 0; i < r.links.size(); ++i) {
    for (const auto& c : m->getLink(r.links[i])->collision_array) {
      const Motord pose = to_motor(c->origin);
      for (const V& p : shape_points(*c->geometry))
        ASSERT_TRUE(inside_any(r, static_cast<int>(i), pose.act(p))) << r.links[i] << " shape " << c->geometry->type;
      ++shapes;
    }
  }
  EXPECT_GE(shapes, 24);
  std::cout << "[ numbers  ] panda_collision.urdf, max_bulge 0.01: " << r.spheres.size() << " spheres, bulge bound "
            << r.cover_bulge << " m\n";
  // The fingers hang from the hand by prismatic joints: off the chain, said so.
  bool finger_note = false, mimic_note = false;
  for (const std::string& n : r.notes) {
    finger_note |= n.find("panda_finger_joint1") != std::string::npos;
    mimic_note |= n.find("panda_finger_joint2") != std::string::npos && n.find("mimics") != std::string::npos;
  }
  EXPECT_TRUE(finger_note);
  EXPECT_TRUE(mimic_note);
}

// Binary STL, read here without assimp: the vertices the library's cover must hold.
std::vector<V> stl_vertices(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  char header[80];
  f.read(header, 80);
  std::uint32_t n = 0;
  f.read(reinterpret_cast<char*>(&n), 4);
  std::vector<V> v;
  for (std::uint32_t t = 0; t < n && f; ++t) {
    float d[12];
    std::uint16_t attr;
    f.read(reinterpret_cast<char*>(d), 48);
    f.read(reinterpret_cast<char*>(&attr), 2);
    for (int k = 1; k <= 3; ++k) v.emplace_back(d[3 * k], d[3 * k + 1], d[3 * k + 2]);
  }
  return v;
}

TEST(Urdf, Ur5MeshCoversHoldEveryVertex) {
  REQUIRE_ROBOTS();
  UrdfOptions o = options("base_link", "tool0");
  const UrdfRobot r = load_urdf(ur5(), o);
  EXPECT_EQ(r.sphere_source, SphereSource::mixed);  // the meshes and ee_link's box
  EXPECT_LE(r.cover_bulge, o.max_bulge);
  const urdf::ModelInterfaceSharedPtr m = urdf::parseURDFFile(ur5());
  int meshes = 0;
  std::size_t vertices = 0;
  for (std::size_t i = 0; i < r.links.size(); ++i)
    for (const auto& c : m->getLink(r.links[i])->collision_array) {
      if (c->geometry->type != urdf::Geometry::MESH) continue;
      const std::string uri = static_cast<const urdf::Mesh&>(*c->geometry).filename;
      const fs::path file = robots_dir() / uri.substr(std::string("package://").size());
      const std::vector<V> v = stl_vertices(file);
      ASSERT_GT(v.size(), 100u) << file;
      const Motord pose = to_motor(c->origin);
      for (const V& p : v)
        ASSERT_TRUE(inside_any(r, static_cast<int>(i), pose.act(p))) << file << " " << p.x << " " << p.y << " " << p.z;
      // Points across every triangle's surface, not only its corners.
      const std::vector<std::pair<double, double>> bary = {{1 / 3., 1 / 3.}, {0.5, 0.5}, {0.5, 0}, {0, 0.5}, {0.2, 0.7}};
      for (std::size_t t = 0; t + 2 < v.size(); t += 3)
        for (const auto& [a, b] : bary) {
          const V p = v[t] + (v[t + 1] - v[t]) * a + (v[t + 2] - v[t]) * b;
          ASSERT_TRUE(inside_any(r, static_cast<int>(i), pose.act(p))) << file << " triangle " << t / 3;
        }
      ++meshes;
      vertices += v.size();
    }
  EXPECT_EQ(meshes, 7);
  std::cout << "[ numbers  ] ur5_robot.urdf, max_bulge " << o.max_bulge << ": " << r.spheres.size() << " spheres, bulge bound "
            << r.cover_bulge << " m, " << vertices << " vertices and 5 points a triangle inside\n";
}

TEST(Urdf, PosedSpheresMoveWithTheirLinks) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(ur5(), options("base_link", "tool0"));
  const std::vector<double> q = {0.3, -1.0, 1.2, -0.4, 0.8, 2.0};
  const std::vector<Motord> f = r.frames(q);
  const std::vector<UrdfSphere> posed = r.posed_spheres(q);
  ASSERT_EQ(posed.size(), r.spheres.size());
  for (std::size_t i = 0; i < posed.size(); ++i) {
    const V want = f[static_cast<std::size_t>(r.spheres[i].link)].act(r.spheres[i].centre);
    EXPECT_NEAR(norm(posed[i].centre - want), 0, 1e-15);
    EXPECT_EQ(posed[i].radius, r.spheres[i].radius);
  }
  EXPECT_THROW(r.frames({0, 0}), Error);
  EXPECT_THROW(r.frames({0, 0, 0, 0, 0, NAN}), Error);
}

TEST(Urdf, SphereFileInCuroboLayout) {
  REQUIRE_ROBOTS();
  TempDir tmp;
  const std::string yml = tmp.write("spheres.yml",
                                    "collision_spheres:\n"
                                    "  panda_link1:\n"
                                    "    - center: [0.0, -0.08, 0.0]\n"
                                    "      radius: 0.06\n"
                                    "    - {center: [0.0, -0.03, 0.0], radius: 0.06}\n"
                                    "  panda_hand:\n"
                                    "    - center: [0.0, 0.0, 0.02]\n"
                                    "      radius: 0.05\n"
                                    "  panda_leftfinger:\n"
                                    "    - center: [0.0, 0.01, 0.043]\n"
                                    "      radius: 0.011\n"
                                    "  panda_link8: []\n");
  UrdfOptions o = options("panda_link0", "panda_hand_tcp");
  o.sphere_file = yml;
  const UrdfRobot r = load_urdf(panda_collision(), o);
  EXPECT_EQ(r.sphere_source, SphereSource::sphere_file);
  EXPECT_EQ(r.cover_bulge, 0);
  ASSERT_EQ(r.spheres.size(), 3u);
  EXPECT_EQ(r.spheres[0].link, 1);
  EXPECT_EQ(r.spheres[0].centre.y, -0.08);
  EXPECT_EQ(r.spheres[1].radius, 0.06);
  EXPECT_EQ(r.spheres[2].link, r.link_index("panda_hand"));
  bool noted = false;
  for (const std::string& n : r.notes)
    noted |= n.find("panda_leftfinger") != std::string::npos && n.find(yml) != std::string::npos;
  EXPECT_TRUE(noted);

  const auto fails = [&](const std::string& text, const std::string& expect) {
    UrdfOptions bad = o;
    bad.sphere_file = tmp.write("bad.yml", text);
    try {
      load_urdf(panda_collision(), bad);
      ADD_FAILURE() << "no error for: " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(bad.sphere_file), std::string::npos) << e.what();
    }
  };
  fails("collision_spheres:\n  no_such_link:\n    - {center: [0, 0, 0], radius: 0.1}\n", "link 'no_such_link' is not in");
  fails("collision_spheres:\n  panda_link1:\n    - {center: [0, 0], radius: 0.1}\n",
        "collision_spheres.panda_link1[0].center is not [x, y, z]");
  fails("collision_spheres:\n  panda_link1:\n    - {center: [0, 0, 0], radius: big}\n", "'big' is not a number");
  fails("collision_spheres:\n  panda_link1:\n    - {center: [0, 0, 0], radius: -0.1}\n", "radius must be > 0");
  fails("spheres: {}\n", "no map 'collision_spheres");
  fails("collision_spheres:\n  ? {a: 1}\n  : - {center: [0, 0, 0], radius: 0.1}\n", "has a key that is not a link name");
  fails("collision_spheres: [unclosed\n", "is not YAML");
  fails("collision_spheres: " + std::string(10000, '[') + "\n", "nests [ ] or { } deeper than 64");
  o.sphere_file = (tmp.path() / "missing.yml").string();
  EXPECT_THROW(load_urdf(panda_collision(), o), Error);
}

// --- errors ----------------------------------------------------------------------------------------

std::string two_links(const std::string& joint) {
  return "<robot name='r'><link name='a'/><link name='b'/>" + joint + "</robot>";
}

void expect_error(const std::string& file, const UrdfOptions& o, const std::vector<std::string>& parts) {
  try {
    load_urdf(file, o);
    ADD_FAILURE() << "no error for " << file;
  } catch (const Error& e) {
    for (const std::string& p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << "'" << p << "' not in: " << e.what();
  }
}

TEST(Urdf, ErrorsNameTheFileAndTheElement) {
  TempDir tmp;
  const UrdfOptions ab = [] {
    UrdfOptions o;
    o.tip = "b";
    return o;
  }();
  const std::string missing = (tmp.path() / "none.urdf").string();
  expect_error(missing, ab, {"cannot open the URDF file", missing});
  const std::string garbage = tmp.write("garbage.urdf", "this is <not xml");
  expect_error(garbage, ab, {"is not a valid URDF", garbage});
  const std::string rev = "<joint name='j' type='revolute'><parent link='a'/><child link='b'/><axis xyz='0 0 1'/>";
  const std::string ok = tmp.write("ok.urdf", two_links(rev + "<limit lower='-1' upper='1' velocity='2' effort='1'/></joint>"));
  EXPECT_EQ(load_urdf(ok, ab).joints.size(), 1u);
  UrdfOptions o = ab;
  o.tip = "c";
  expect_error(ok, o, {ok, "no link 'c' (the tip)"});
  o = ab;
  o.base = "x";
  expect_error(ok, o, {ok, "no link 'x' (the base)"});
  o.base = "b";
  o.tip = "a";
  expect_error(ok, o, {ok, "the tip link 'a' is not below the base link 'b'"});
  o = ab;
  o.tip = "";
  expect_error(ok, o, {ok, "no tip link"});

  const std::string no_limit = tmp.write("no_limit.urdf", two_links(rev + "</joint>"));
  expect_error(no_limit, ab, {no_limit, "j"});  // urdfdom's own message names the joint
  const std::string cont =
      tmp.write("cont.urdf", two_links("<joint name='c1' type='continuous'><parent link='a'/><child link='b'/></joint>"));
  expect_error(cont, ab, {cont, "joint 'c1'", "continuous joint needs <limit velocity"});
  const std::string cont_ok = tmp.write(
      "cont_ok.urdf",
      two_links(
          "<joint name='c1' type='continuous'><parent link='a'/><child link='b'/><limit velocity='3' effort='1'/></joint>"));
  const UrdfRobot rc = load_urdf(cont_ok, ab);
  EXPECT_EQ(rc.joints[0].type, JointType::continuous);
  EXPECT_TRUE(std::isinf(rc.joints[0].upper));
  const std::string empty_range = tmp.write("range.urdf", two_links(rev + "<limit velocity='2' effort='1'/></joint>"));
  expect_error(empty_range, ab, {empty_range, "joint 'j'", "lower < upper"});
  std::string deep = "<robot name='r'><link name='a'/><link name='b'/>";
  for (int i = 0; i < 5000; ++i) deep += "<x>";
  const std::string deep_file = tmp.write("deep.urdf", deep);
  expect_error(deep_file, ab, {deep_file, "nests its elements deeper than 100"});
  const std::string nan_origin = tmp.write(
      "nan.urdf", two_links(rev + "<origin xyz='0 1e999 0'/><limit lower='-1' upper='1' velocity='2' effort='1'/></joint>"));
  expect_error(nan_origin, ab, {nan_origin, "[1e999]", "joint [j]"});  // urdfdom's own refusal
  const std::string floating =
      tmp.write("floating.urdf", two_links("<joint name='f' type='floating'><parent link='a'/><child link='b'/></joint>"));
  expect_error(floating, ab, {floating, "joint 'f'", "floating or planar"});
  const std::string mimic =
      tmp.write("mimic.urdf", "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>" + rev +
                                  "<limit lower='-1' upper='1' velocity='2' effort='1'/></joint>"
                                  "<joint name='m' type='revolute'><parent link='b'/><child link='c'/><mimic joint='j'/>"
                                  "<limit lower='-1' upper='1' velocity='2' effort='1'/></joint></robot>");
  o = ab;
  o.tip = "c";
  expect_error(mimic, o, {mimic, "joint 'm'", "mimic joint on the chain"});
  const std::string loop =
      tmp.write("loop.urdf", "<robot name='r'><link name='a'/><link name='b'/>" + rev +
                                 "<limit lower='-1' upper='1' velocity='2' effort='1'/></joint>"
                                 "<joint name='back' type='fixed'><parent link='b'/><child link='a'/></joint></robot>");
  expect_error(loop, ab, {loop, "is not a valid URDF"});

  // Meshes: a missing file, a package nobody provides, a relative path resolved beside the URDF.
  const std::string mesh_link = "<link name='b'><collision><geometry><mesh filename='%'/></geometry></collision></link>";
  const auto with_mesh = [&](const std::string& name, const std::string& uri) {
    std::string l = mesh_link;
    l.replace(l.find('%'), 1, uri);
    return tmp.write(name, "<robot name='r'><link name='a'/>" + l + rev +
                               "<limit lower='-1' upper='1' velocity='2' effort='1'/></joint></robot>");
  };
  const std::string gone = with_mesh("gone.urdf", "meshes/gone.stl");
  expect_error(gone, ab, {gone, "link 'b'", "meshes/gone.stl", "does not exist"});
  const std::string pkg = with_mesh("pkg.urdf", "package://nopkg/m.stl");
  expect_error(pkg, ab, {pkg, "link 'b'", "package://nopkg/m.stl", "no package path"});
  o = ab;
  o.package_paths = {tmp.path().string()};
  expect_error(pkg, o, {pkg, "not found in the package paths", (tmp.path() / "nopkg/m.stl").string()});
  const std::string bad_mesh = with_mesh("badmesh.urdf", "bad.stl");
  tmp.write("bad.stl", "solid nothing\nendsolid\n");
  expect_error(bad_mesh, ab, {bad_mesh, "link 'b'", "bad.stl"});
  o = ab;
  o.spheres = false;  // the kinematics alone never read the meshes
  EXPECT_EQ(load_urdf(gone, o).joints.size(), 1u);
}

TEST(Urdf, PandaMeshUrdfWithoutItsMeshes) {
  REQUIRE_ROBOTS();
  // panda.urdf's collision meshes are not in the data set: a clear error with the spheres, the
  // kinematics without them.
  expect_error(
      panda_meshes(), options("panda_link0", "panda_hand_tcp"),
      {panda_meshes(), "link 'panda_link0'", "package://example-robot-data/robots/panda_description/meshes/collision/link0.stl"});
  EXPECT_EQ(load_urdf(panda_meshes(), options("panda_link0", "panda_hand_tcp", false)).joints.size(), 7u);
}

TEST(Urdf, Ur5NotesAndPackagePaths) {
  REQUIRE_ROBOTS();
  const UrdfRobot r = load_urdf(ur5(), options("base_link", "tool0"));
  EXPECT_EQ(r.name, "ur5");
  EXPECT_EQ(r.joints.size(), 6u);
  std::string all;
  for (const std::string& n : r.notes) all += n + "\n";
  EXPECT_NE(all.find("link 'ee_link' is fixed to chain link 'wrist_3_link'"), std::string::npos) << all;
  EXPECT_NE(all.find("link(s) 'world': above the base or on another branch"), std::string::npos) << all;
  // A package path that names the package folder itself resolves too.
  UrdfOptions o = options("base_link", "tool0");
  o.package_paths = {(robots_dir() / "example-robot-data").string()};
  EXPECT_EQ(load_urdf(ur5(), o).spheres.size(), r.spheres.size());
}

}  // namespace
}  // namespace gmapp::robot
