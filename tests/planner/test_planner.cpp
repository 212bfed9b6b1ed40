// Agents, costs, selection and the planning cycle.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "gmapp/core/error.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/world/primitives.hpp"

namespace gmapp::planner {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(Costs, StraightLineAtConstantSpeed) {
  // 11 samples from (0,0,0) towards the goal (0,2,0), 0.1 m apart: L = 1 < d1 = 2.
  std::vector<Vec3<float>> p;
  for (int k = 0; k < 11; ++k) p.push_back({0.0f, 0.1f * k, 0.0f});
  std::vector<float> clear(11, kInf);
  CostParams cp;
  cp.r_goal = 0.5f;
  cp.r_obs = 0.3f;
  const Costs c = rollout_costs(p.data(), clear.data(), p.size(), {0, 2, 0}, cp, CostWeights{});
  EXPECT_FLOAT_EQ(c.goal, 1.0f);  // always beyond r_goal: min(d, r)/r = 1
  EXPECT_FLOAT_EQ(c.obs, 0.0f);  // nothing within r_obs
  EXPECT_NEAR(c.path, 1.0f - 1.0f / 2.0f, 1e-6f);
  EXPECT_NEAR(c.smooth, 0.0f, 1e-6f);  // constant velocity: no jerk
  EXPECT_NEAR(c.total, c.goal + c.obs + c.path + c.smooth, 1e-6f);
}

TEST(Costs, GoalObstaclePathAndJerkTerms) {
  std::vector<Vec3<float>> p = {{0, 0, 0}, {0.1f, 0, 0}, {0.1f, 0.1f, 0}, {0, 0.1f, 0}, {0, 0, 0}};
  std::vector<float> clear = {0.15f, 0.0f, -0.01f, kInf, 0.3f};
  CostParams cp;
  cp.r_goal = 0.2f;
  cp.r_obs = 0.3f;
  cp.dt = 0.1f;
  cp.a_max = 10.0f;
  const Vec3<float> g(0.1f, 0.0f, 0.0f);
  CostWeights w{1, 2, 3, 4};
  const Costs c = rollout_costs(p.data(), clear.data(), p.size(), g, cp, w);
  // goal: distances 0.1, 0, 0.1, 0.1414 (→ min with 0.2), 0.1 → /0.2, mean
  EXPECT_NEAR(c.goal, (0.5f + 0.0f + 0.5f + std::sqrt(0.02f) / 0.2f + 0.5f) / 5.0f, 1e-6f);
  // obs: 1 − min(d,r)/r with negative clearance as 0: 0.5, 1, 1, 0, 0 → 2.5/5
  EXPECT_NEAR(c.obs, 0.5f, 1e-6f);
  // path: L = 0.4 ≥ d1 = 0.1 → 1 − 0.1/0.4
  EXPECT_NEAR(c.path, 0.75f, 1e-6f);
  // jerk: k=4: p3 − 3p2 + 3p1 − p0 = (0,.1)−3(.1,.1)+3(.1,0) = (0, −0.2); k=5: p4−3p3+3p2−p1 = (0.2, 0)
  const double j = 0.04 + 0.04;
  EXPECT_NEAR(c.smooth, std::min(1.0, j / (5 * 1e-4 * 100)), 1e-6);
  EXPECT_NEAR(c.total, c.goal + 2 * c.obs + 3 * c.path + 4 * c.smooth, 1e-5f);
}

TEST(Costs, SamplesSummedInSharesGiveTheStreamsCosts) {
  // The CUDA rollout sums a trajectory's samples over a block's threads (add_sample on each share,
  // then merge); the CPU streams them (add). Same terms; only the order of the double sums differs.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  constexpr std::size_t kN = 203;
  std::vector<Vec3<float>> p(kN);
  std::vector<float> clear(kN);
  for (std::size_t k = 0; k < kN; ++k) {
    p[k] = {0.01f * k + 0.02f * u(rng), 0.5f * u(rng), 0.3f + 0.05f * u(rng)};
    clear[k] = k % 17 == 0 ? kInf : 0.4f * u(rng);
  }
  const Vec3<float> g(1.5f, 0.2f, 0.3f);
  CostParams cp;
  cp.r_goal = 0.7f;
  CostWeights w{1, 2, 3, 4};
  CostAccumulator stream;
  for (std::size_t k = 0; k < kN; ++k) stream.add(p[k], clear[k], g, cp);
  const Costs ref = stream.finish(cp, w, 0.05f);
  for (std::size_t shares : {1u, 7u, 32u, 384u}) {
    std::vector<CostAccumulator> part(shares);
    for (std::size_t k = 0; k < kN; ++k) {
      const Vec3<float>& b1 = k >= 1 ? p[k - 1] : p[k];
      const Vec3<float>& b2 = k >= 2 ? p[k - 2] : p[k];
      const Vec3<float>& b3 = k >= 3 ? p[k - 3] : p[k];
      part[k % shares].add_sample(k, p[k], b1, b2, b3, clear[k], g, cp);
    }
    CostAccumulator all;
    for (const CostAccumulator& a : part) all.merge(a);
    all.n = kN;
    all.p1 = Vec3<double>::cast(p[0] - g);
    const Costs c = all.finish(cp, w, 0.05f);
    SCOPED_TRACE(shares);
    EXPECT_NEAR(c.goal, ref.goal, 1e-6f * ref.goal);
    EXPECT_NEAR(c.obs, ref.obs, 1e-6f * ref.obs);
    EXPECT_NEAR(c.path, ref.path, 1e-6f * std::abs(ref.path));
    EXPECT_NEAR(c.smooth, ref.smooth, 1e-6f * ref.smooth);
    EXPECT_NEAR(c.total, ref.total, 1e-6f * ref.total);
    EXPECT_GT(ref.total, kCollisionPenalty);  // the worst clearance (negative) merged too
    if (shares == 1) {
      EXPECT_EQ(c.goal, ref.goal);  // one share in stream order: the same bits
      EXPECT_EQ(c.total, ref.total);
    }
  }
}

TEST(Select, HysteresisKeepsTheAgentInControl) {
  EXPECT_EQ(select_best({3, 1, 2}, -1, 0.9f), 1);  // no current: plain argmin
  EXPECT_EQ(select_best({1.0f, 0.95f, 2}, 0, 0.9f), 0);  // 0.95 is not < 0.9·1.0
  EXPECT_EQ(select_best({1.0f, 0.85f, 0.8f}, 0, 0.9f), 2);  // both beat 0.9, the argmin wins
  EXPECT_EQ(select_best({1.0f, 0.85f, 0.8f}, 0, 1.0f), 2);
  EXPECT_EQ(select_best({2, 2}, -1, 0.9f), 0);  // ties: lower index
  EXPECT_EQ(select_best({kInf, 1}, 0, 0.9f), 1);  // a non-finite current gives way
  EXPECT_EQ(select_best({}, -1, 0.9f), -1);
  EXPECT_THROW(select_best({1}, 0, 0.0f), Error);
  EXPECT_THROW(select_best({1}, 0, 1.5f), Error);
}

TEST(Agent, AttractorPullsTowardsTheGoalInTheBodyFrame) {
  AttractorGains k{2, 3, 0.5f, 0.25f};
  AgentState s;
  EXPECT_EQ(norm(attractor(k, s, Motorf()).force), 0.0f);
  // Agent rotated 90° about z, goal 1 m along world +x: in the body frame that is −y.
  s.pose = Motorf(Rotor<float>::from_rotation_vector({0, 0, 1.5707963f}), {0, 0, 0});
  const Wrench<float> f = attractor(k, s, Motorf::from_translation({1, 0, 0}));
  EXPECT_NEAR(f.force.x, 0.0f, 1e-5f);
  EXPECT_NEAR(f.force.y, -2.0f, 1e-5f);
  EXPECT_NEAR(f.torque.z, 3.0f * -1.5707963f, 1e-4f);  // and turn back by −90°
  // Damping opposes the body twist.
  s.pose = Motorf();
  s.twist = Twist<float>({0, 0, 1}, {1, 0, 0});
  const Wrench<float> d = attractor(k, s, Motorf());
  EXPECT_FLOAT_EQ(d.force.x, -0.5f);
  EXPECT_FLOAT_EQ(d.torque.z, -0.25f);
}

TEST(Agent, PointMassStepIsThePapersUpdate) {
  AgentConfig a;
  a.gains = AttractorGains{1, 1, 0, 0};
  a.inertia = Inertia{2.0f, 1.0f, 0.0f, 0.0f};
  AgentState s;
  s.twist = Twist<float>({}, {0.1f, 0, 0});
  const Motorf goal = Motorf::from_translation({1, 0, 0});
  const Wrench<float> f_r(Vec3<float>(), Vec3<float>(0, 0.4f, 0));
  const float dt = 0.1f;
  const AgentState n = step_point_mass(a, s, goal, f_r, dt);
  // v̇ = F/m = ((1, 0.4, 0))/2; v = v0 + ½ δt v̇; ξ' = ξ exp(δt v).
  EXPECT_NEAR(n.twist.linear.x, 0.1f + 0.5f * dt * 0.5f, 1e-6f);
  EXPECT_NEAR(n.twist.linear.y, 0.5f * dt * 0.2f, 1e-6f);
  EXPECT_NEAR(n.pose.translation.x, dt * n.twist.linear.x, 1e-6f);
  EXPECT_NEAR(n.pose.translation.y, dt * n.twist.linear.y, 1e-6f);
  // Speed limits clip the velocity.
  a.inertia.v_max = 0.05f;
  EXPECT_NEAR(norm(step_point_mass(a, s, goal, f_r, dt).twist.linear), 0.05f, 1e-6f);
}

// The split step (rotor from the torques, then the translation from the forces: what the rollout
// kernel computes in two phases) is ξ exp(δt v) with the rotor renormalised, bit for bit.
TEST(Agent, SplitStepIsTheMotorProductBitForBit) {
  AgentConfig a = apf_pair()[0];
  a.inertia.v_max = 0.4f;
  a.inertia.w_max = 0.3f;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  auto vec = [&](float s) { return Vec3<float>(u(rng) * s, u(rng) * s, u(rng) * s); };
  for (int i = 0; i < 500; ++i) {
    AgentState s;
    s.pose = Motorf(Rotor<float>::from_rotation_vector(vec(2.0f)), vec(3.0f));
    s.twist = Twist<float>(vec(0.5f), vec(0.5f));
    const Motorf goal(Rotor<float>::from_rotation_vector(vec(1.0f)), vec(3.0f));
    const Wrench<float> fa = attractor(a.gains, s, goal), fr(vec(0.2f), vec(2.0f));
    const float dt = 0.01f;
    const Twist<float> v = twist_update(a.inertia, s, fa, fr, dt);
    Motorf want = s.pose * Motorf::exp(v * dt);
    want.rotor = want.rotor.normalized();
    const AgentState got = integrate_point_mass(a.inertia, s, fa, fr, dt);
    const float w[] = {want.rotor.w,       want.rotor.x,       want.rotor.y, want.rotor.z, want.translation.x,
                       want.translation.y, want.translation.z, v.angular.x,  v.angular.y,  v.angular.z,
                       v.linear.x,         v.linear.y,         v.linear.z};
    const float g[] = {got.pose.rotor.w,       got.pose.rotor.x,       got.pose.rotor.y,       got.pose.rotor.z,
                       got.pose.translation.x, got.pose.translation.y, got.pose.translation.z, got.twist.angular.x,
                       got.twist.angular.y,    got.twist.angular.z,    got.twist.linear.x,     got.twist.linear.y,
                       got.twist.linear.z};
    ASSERT_EQ(std::memcmp(w, g, sizeof w), 0) << "sample " << i;
  }
}

// The rotation of a rollout follows from its start and goal alone (the repulsion has no torque):
// point_mass_rotor_halves gives, bit for bit, the rotors and angular velocities the CPU planner's
// rollouts reach step by step among obstacles, and attractor_force is attractor()'s force.
TEST(Agent, RotorTrajectoryAheadOfTimeIsTheRolloutsOwn) {
  const world::SphereWorld w =
      world::sample(world::Box{Motorf::from_translation({0.6f, 0.0f, 0.0f}), {0.05f, 0.8f, 0.8f}}, 0.02f);
  PlannerSettings ps;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid);
  planner.set_world(world::make_snapshot(w));
  AgentState s;
  s.pose = Motorf(Rotor<float>::from_rotation_vector({0.4f, -0.3f, 1.2f}), {0.0f, 0.05f, 0.0f});
  s.twist = Twist<float>({0.1f, 0.0f, -0.2f}, {0.2f, 0.1f, 0.0f});
  const Motorf goal(Rotor<float>::from_rotation_vector({-1.0f, 2.0f, 0.5f}), {1.2f, 0.0f, 0.1f});
  const Rollouts& r = planner.plan(s, goal).rollouts;
  std::vector<PointMassHalfStep> h(static_cast<std::size_t>(r.steps));
  for (int a = 0; a < r.agents; ++a) {
    const AgentConfig& ag = planner.agents()[static_cast<std::size_t>(a)];
    point_mass_rotor_halves(ag.gains, ag.inertia, s, goal, ps.dt, r.steps, h.data());
    for (int k = 0; k + 1 < r.steps; ++k) {
      const Motorf& p = r.pose(a, k + 1);
      const Twist<float>& v = r.twists[static_cast<std::size_t>(a) * r.steps + k + 1];
      ASSERT_EQ(std::memcmp(&p.rotor, &h[k].rotor, sizeof p.rotor), 0) << "agent " << a << " step " << k;
      ASSERT_EQ(std::memcmp(&v.angular, &h[k].angular, sizeof v.angular), 0) << "agent " << a << " step " << k;
      const AgentState sk{r.pose(a, k), r.twists[static_cast<std::size_t>(a) * r.steps + k]};
      const Vec3<float> f1 = attractor(ag.gains, sk, goal).force, f2 = attractor_force(ag.gains, sk, goal);
      ASSERT_EQ(std::memcmp(&f1, &f2, sizeof f1), 0) << "agent " << a << " step " << k;
    }
  }
}

TEST(Agent, FreeSpaceConvergesToTheGoal) {
  AgentConfig a = apf_pair()[0];
  AgentState s;
  s.pose = Motorf::from_translation({0, -2, 0});
  const Motorf goal(Rotor<float>::from_rotation_vector({0, 0, 0.5f}), {0, 2, 0});
  for (int k = 0; k < 3000; ++k) s = step_point_mass(a, s, goal, Wrench<float>(), 0.02f);
  EXPECT_LT(norm(s.pose.translation - goal.translation), 0.01f);
  EXPECT_LT(norm(s.pose.between(goal).canonical().log().angular), 0.01f);
}

world::SnapshotPtr wall_world() {
  world::Box wall;
  wall.size = {1.0f, 0.16f, 1.0f};
  return world::make_snapshot(world::sample(wall, 0.02f));
}

TEST(Planner, RolloutsStartAtTheStateAndAreScored) {
  PlannerSettings st;
  st.steps = 60;
  Planner p(multi_ensemble(), st);
  p.set_world(wall_world());
  AgentState s;
  s.pose = Motorf::from_translation({0, -0.6f, 0});
  const Motorf goal = Motorf::from_translation({0, 2, 0});
  const PlanResult& r = p.plan(s, goal);
  ASSERT_EQ(r.rollouts.agents, 16);
  ASSERT_GE(r.best, 0);
  EXPECT_EQ(r.previous, -1);
  EXPECT_FALSE(r.switched);
  float best_cost = kInf;
  for (int a = 0; a < r.rollouts.agents; ++a) {
    EXPECT_EQ(r.rollouts.pose(a, 0).translation.y, -0.6f);
    EXPECT_GT(norm(r.rollouts.pose(a, st.steps - 1).translation - s.pose.translation), 0.005f)
        << p.agents()[a].name << " did not move";
    best_cost = std::min(best_cost, r.rollouts.costs[a].total);
    EXPECT_TRUE(std::isfinite(r.rollouts.costs[a].total));
  }
  EXPECT_EQ(r.rollouts.costs[r.best].total, best_cost);
  // The wall is within r_obs = 0.3 m of some samples: the obstacle cost sees it.
  bool saw_wall = false;
  for (float c : r.rollouts.clearance) saw_wall |= std::isfinite(c);
  EXPECT_TRUE(saw_wall);
  // Deterministic.
  std::vector<Motorf> first(r.rollouts.poses);
  p.reset();
  const PlanResult& again = p.plan(s, goal);
  for (std::size_t i = 0; i < first.size(); ++i) ASSERT_EQ(first[i].translation.x, again.rollouts.poses[i].translation.x);
}

TEST(Stall, RolloutAtRestAwayFromTheGoal) {
  const Vec3<float> g(0, 2, 0);
  std::vector<Motorf> p;
  for (int k = 0; k < 200; ++k) p.push_back(Motorf::from_translation({0, -1.0f + 0.5f * (1 - std::exp(-0.05f * k)), 0}));
  // Settles 1.5 m short of the goal: over the last 2 s (100 steps of 0.02 s) it moves < 0.25 m.
  EXPECT_TRUE(rollout_stalled(p.data(), 200, 0.02f, g, 0.3f, 2.0f, 0.125f));
  // A constant 0.5 m/s does not stall, and neither does a rollout at rest within r_goal of the goal.
  std::vector<Motorf> moving, at_goal;
  for (int k = 0; k < 200; ++k) {
    moving.push_back(Motorf::from_translation({0, -1.0f + 0.01f * k, 0}));
    at_goal.push_back(Motorf::from_translation({0, 1.8f, 0}));
  }
  EXPECT_FALSE(rollout_stalled(moving.data(), 200, 0.02f, g, 0.3f, 2.0f, 0.125f));
  EXPECT_FALSE(rollout_stalled(at_goal.data(), 200, 0.02f, g, 0.3f, 2.0f, 0.125f));
  EXPECT_TRUE(rollout_stalled(at_goal.data(), 200, 0.02f, {0, 3, 0}, 0.3f, 2.0f, 0.125f));
  // The window is clamped to the rollout.
  EXPECT_TRUE(rollout_stalled(at_goal.data(), 5, 0.02f, {0, 3, 0}, 0.3f, 10.0f, 0.125f));
  EXPECT_FALSE(rollout_stalled(at_goal.data(), 1, 0.02f, {0, 3, 0}, 0.3f, 2.0f, 0.125f));
}

// APF stops in front of a wide wall (a local minimum): the stall rule adds its penalty to that
// rollout, and a fixed-current agent slides along the wall instead, without touching it, and wins.
TEST(Planner, StallRulePenalisesTheTrappedAgentAndAFixedCurrentSlides) {
  world::Box wall;
  wall.size = {4.0f, 0.08f, 2.0f};
  const auto world = world::make_snapshot(world::sample(wall, 0.02f));
  std::vector<AgentConfig> agents = apf_pair();
  const std::vector<AgentConfig> multi = multi_ensemble();
  for (const AgentConfig& a : multi)
    if (a.heuristic == HeuristicId::fixed && a.name == "fixed_px") agents.push_back(a);
  ASSERT_EQ(agents.size(), 3u);
  AgentState s;
  s.pose = Motorf::from_translation({0, -1.0f, 0});
  const Motorf goal = Motorf::from_translation({0, 2, 0});
  PlannerSettings on;
  PlannerSettings off = on;
  off.stall_penalty = 0.0f;
  Planner p_on(agents, on), p_off(agents, off);
  p_on.set_world(world);
  p_off.set_world(world);
  const PlanResult& a = p_on.plan(s, goal);
  const PlanResult& b = p_off.plan(s, goal);
  ASSERT_EQ(a.rollouts.stalled.size(), 3u);
  EXPECT_EQ(a.rollouts.stalled[0], 1) << "apf_large stops in front of the wall";
  EXPECT_EQ(a.rollouts.stalled[2], 0) << "the fixed current keeps moving";
  EXPECT_NEAR(a.rollouts.costs[0].total, b.rollouts.costs[0].total + on.stall_penalty, 1e-4f);
  for (unsigned char f : b.rollouts.stalled) EXPECT_EQ(f, 0);
  EXPECT_EQ(a.best, 2);
  const Vec3<float> end = a.rollouts.pose(2, on.steps - 1).translation;
  EXPECT_GT(end.x, 0.5f) << "fixed_px slides towards +x";
  EXPECT_LT(end.y, -0.04f) << "and stays in front of the wall";
  for (int k = 0; k < on.steps; ++k) EXPECT_GT(a.rollouts.clearance[2 * on.steps + k], on.min_clearance);
}

// The memory of visited places: a robot that stays fills its cell; a rollout that stays there costs
// memory_weight more than one that leaves; reset() and a new goal forget; the time decays it.
TEST(Planner, MemoryOfVisitedPlacesPenalisesRolloutsThatStay) {
  world::Box wall;
  wall.size = {4.0f, 0.08f, 2.0f};
  const auto world = world::make_snapshot(world::sample(wall, 0.02f));
  std::vector<AgentConfig> agents = apf_pair();
  for (const AgentConfig& a : multi_ensemble())
    if (a.name == "fixed_px") agents.push_back(a);
  ASSERT_EQ(agents.size(), 3u);
  AgentState s;
  s.pose = Motorf::from_translation({0.2f, -0.5f, 0.5f});  // inside the cell [0, 1) × [−1, 0) × [0, 1)
  const Motorf goal = Motorf::from_translation({0, 2, 0});
  PlannerSettings on;
  on.memory_weight = 1.0f;
  on.memory_dwell = 2.0f;
  on.memory_cell = 1.0f;  // APF's rollout, which stops in front of the wall, stays in the robot's cell
  PlannerSettings off = on;
  off.memory_weight = 0.0f;
  Planner p_on(agents, on), p_off(agents, off);
  p_on.set_world(world);
  p_off.set_world(world);
  // The robot stays at s for 10 s of cycles 0.1 s apart.
  for (int c = 0; c <= 100; ++c) p_on.plan(s, goal, 100.0 + 0.1 * c);
  const double t = 110.0;
  EXPECT_NEAR(p_on.visited(s.pose.translation, t), 10.0f * (1.0f - 10.0f / 60.0f), 0.6f) << "10 s, decayed with τ = 30 s";
  EXPECT_EQ(p_on.visited({1.5f, -0.5f, 0.5f}, t), 0.0f) << "a cell the robot never was in";
  EXPECT_EQ(p_off.visited(s.pose.translation, t), 0.0f) << "no memory where it is off";
  const PlanResult& a = p_on.plan(s, goal, t);
  std::vector<Costs> with(a.rollouts.costs);
  const PlanResult& b = p_off.plan(s, goal, t);
  // apf_large stays in front of the wall, within the robot's cell: nearly the whole weight.
  const float stay = with[0].total - b.rollouts.costs[0].total;
  const float leave = with[2].total - b.rollouts.costs[2].total;
  EXPECT_GT(stay, 0.8f * on.memory_weight);
  EXPECT_LE(stay, on.memory_weight + 1e-5f);
  EXPECT_GE(leave, 0.0f);
  EXPECT_LT(leave, stay) << "fixed_px slides away along the wall";
  // The memory decays: 300 s later it is all but gone.
  EXPECT_LT(p_on.visited(s.pose.translation, t + 300.0), 1e-3f);
  // A new goal (farther than r_goal) forgets it, and so does reset().
  p_on.plan(s, Motorf::from_translation({0, 2, 1}), t + 0.1);
  EXPECT_EQ(p_on.visited(s.pose.translation, t + 0.1), 0.0f);
  for (int c = 1; c <= 20; ++c) p_on.plan(s, goal, t + 0.1 + 0.1 * c);
  EXPECT_GT(p_on.visited(s.pose.translation, t + 2.1), 1.5f);
  p_on.reset();
  EXPECT_EQ(p_on.visited(s.pose.translation, t + 2.1), 0.0f);
  // A pause in planning is not a stay: at most a second counts.
  p_on.plan(s, goal, 1000.0);
  p_on.plan(s, goal, 2000.0);
  EXPECT_NEAR(p_on.visited(s.pose.translation, 2000.0), 1.0f, 1e-5f);
  // Identical inputs give identical costs (the memory is deterministic given the times).
  Planner q1(agents, on), q2(agents, on);
  q1.set_world(world);
  q2.set_world(world);
  for (int c = 0; c < 30; ++c) {
    const auto& r1 = q1.plan(s, goal, 0.05 * c);
    const std::vector<Costs> c1(r1.rollouts.costs);
    const auto& r2 = q2.plan(s, goal, 0.05 * c);
    for (std::size_t i = 0; i < c1.size(); ++i) EXPECT_EQ(c1[i].total, r2.rollouts.costs[i].total);
  }
}

TEST(Planner, SettingsAndInputsAreValidated) {
  EXPECT_THROW(Planner({}, PlannerSettings{}), Error);
  PlannerSettings bad;
  bad.steps = 1;
  EXPECT_THROW(Planner(apf_pair(), bad), Error);
  bad = PlannerSettings{};
  bad.alpha = 0;
  EXPECT_THROW(Planner(apf_pair(), bad), Error);
  auto agents = apf_pair();
  agents[1].inertia.mass = 0;
  EXPECT_THROW(Planner(agents, PlannerSettings{}), Error);
  agents = apf_pair();
  agents[0].params.r_d = -1;
  EXPECT_THROW(Planner(agents, PlannerSettings{}), Error);
  Planner p(apf_pair(), PlannerSettings{});
  EXPECT_THROW(p.plan(AgentState{}, Motorf()), Error) << "no world";
  p.set_world(wall_world());
  AgentState s;
  s.pose.translation.x = std::nanf("");
  EXPECT_THROW(p.plan(s, Motorf()), Error);
  PlannerSettings inf_obs;
  inf_obs.cost.r_obs = std::numeric_limits<float>::infinity();
  EXPECT_THROW(Planner(apf_pair(), inf_obs), Error);
  EXPECT_THROW(ensemble("nope"), Error);
  EXPECT_EQ(ensemble("multi").size(), 16u);
  PlannerSettings bad_stall;
  bad_stall.stall_window = 0.0f;
  EXPECT_THROW(Planner(apf_pair(), bad_stall), Error);
  bad_stall = PlannerSettings{};
  bad_stall.stall_penalty = -1.0f;
  EXPECT_THROW(Planner(apf_pair(), bad_stall), Error);
  for (int field = 0; field < 5; ++field) {
    PlannerSettings m;
    if (field == 0) m.memory_weight = -1.0f;
    if (field == 1) m.memory_cell = 0.0f;
    if (field == 2) m.memory_dwell = std::nanf("");
    if (field == 3) m.memory_decay = -2.0f;
    if (field == 4) m.memory_weight = std::numeric_limits<float>::infinity();
    EXPECT_THROW(Planner(apf_pair(), m), Error) << "memory field " << field;
  }
  Planner pt(apf_pair(), PlannerSettings{});
  pt.set_world(wall_world());
  EXPECT_THROW(pt.plan(AgentState{}, Motorf::from_translation({0, 2, 0}), std::nan("")), Error) << "a time that is not finite";
}

}  // namespace
}  // namespace gmapp::planner

namespace gmapp::planner {
namespace {
// exec::Policy::tune is a switch of the GPU rollouts: a CPU planner has nothing to tune, says
// nothing, and plans as without it.
TEST(Planner, TuningIsForTheGpuRolloutsOnly) {
  PlannerSettings ps;
  ps.steps = 20;
  Planner tuned(apf_pair(), ps, exec::cpu_grid.with_tuning()), plain(apf_pair(), ps, exec::cpu_grid);
  EXPECT_FALSE(tuned.tune_pending());
  world::SphereWorld w;
  w.add(0.0f, 0.6f, 0.0f, 0.1f);
  const auto snap = world::make_snapshot(w);
  tuned.set_world(snap);
  plain.set_world(snap);
  AgentState s;
  const Motorf goal = Motorf::from_translation({0.0f, 1.5f, 0.0f});
  EXPECT_TRUE(tuned.tune(s, goal).empty());
  const Rollouts a = tuned.plan(s, goal).rollouts, b = plain.plan(s, goal).rollouts;
  EXPECT_TRUE(tuned.tuning().empty());
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (std::size_t i = 0; i < a.poses.size(); ++i) EXPECT_EQ(a.poses[i].translation.y, b.poses[i].translation.y) << i;
}
}  // namespace
}  // namespace gmapp::planner
