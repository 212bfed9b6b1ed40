// The CUDA backend against the CPU (label gpu). Without a CUDA device each test is skipped with
// the reason. Bounds as the issue sets them: forces within 1e-5 · Σ‖f_i‖ of cpu_scalar in double,
// minimum distances to float rounding, rollouts within 1e-4 over 200 steps.
#include <gtest/gtest.h>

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
#include "gmapp/eval/scene.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/world/primitives.hpp"
#include "parity.hpp"
#include "support.hpp"

namespace gmapp::exec {
namespace {

#define GMAPP_NEED_GPU() \
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device: " << cuda_unavailable_reason()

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
    const auto snap = world::make_snapshot(
        test::random_world(n, static_cast<std::uint32_t>(n) * 13 + 5, n >= 1000000 ? 6.0f : 2.0f));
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
      test::expect_parity(qs, got, want, *snap, std::string(to_string(p.backend)) + " " + heuristic_info(h).name + " n=" + std::to_string(n));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllHeuristics, GpuParity,
                         ::testing::Values(HeuristicId::apf, HeuristicId::mfi, HeuristicId::goal, HeuristicId::obstacle,
                                           HeuristicId::goal_obstacle, HeuristicId::random, HeuristicId::fixed),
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

// The whole-rollout kernel against the CPU. Two checks:
// 1. Step by step along the GPU's own trajectories: each sample's clearance equals the CPU engine's
//    minimum distance at that pose, each next sample equals the CPU step from it (from the CPU
//    engine's float force, or from the double reference force) within what the force parity bound
//    (1e-5 · Σ‖f_i‖) allows (Δp = ½δt²Δf/m, twice that for the clip), and the
//    costs equal the CPU costs of those samples. A step may exceed that only where the force itself
//    is not determined to the bound by the state: where moving the pose by 1e-7 m (float rounding)
//    changes the double-precision reference force by more than the bound (a circular field's
//    discrete switch: an obstacle counted as behind the agent or not, a test that reads the
//    velocity too, so the velocity is moved by float rounding as well: force_jump). Such steps
//    must be rare.
// 2. Whole trajectories within 1e-4 m over 200 steps of the CPU planner's, for every rollout that
//    is well-conditioned: one whose CPU trajectory moves by at most 1e-5 m when its start moves by
//    1e-7 m along any axis or its velocity by 2e-7 relative. (Elsewhere a rounding difference at a
//    switch sends the rollout on another path, on the CPU too; check 1 still covers every step.)
double max_gap(const planner::Rollouts& a, const planner::Rollouts& b, int agent, int* first = nullptr) {
  double worst = 0;
  if (first) *first = -1;
  for (int k = 0; k < a.steps; ++k) {
    const double d = norm(a.pose(agent, k).translation - b.pose(agent, k).translation);
    if (first && *first < 0 && d > 1e-6) *first = k;
    worst = std::max(worst, d);
  }
  return worst;
}

int switch_steps = 0, steps_checked = 0;
constexpr float Vec3<float>::*kAxis[3] = {&Vec3<float>::x, &Vec3<float>::y, &Vec3<float>::z};

// How far the double reference force moves when the query state moves by float rounding: 1e-7 m
// either way along each axis, or the velocity's direction by 2e-7 rad either way about each axis
// (the circular fields read the velocity: their "behind" test, and v̂, which a slow agent's
// rounding turns). Larger than the parity bound only where the force is not determined by the
// state to that bound: at a discrete switch of the field, or where v̂ is ill-conditioned.
double force_jump(ForceEngine& exact, const AgentQuery& q) {
  const Vec3<float> f0 = exact.reduce_one(q).wrench.force;
  const float speed = norm(q.twist.linear);
  double jump = 0;
  for (int k = 0; k < 12; ++k) {
    AgentQuery q2 = q;
    const float sign = k % 2 ? -1.0f : 1.0f;
    const int axis = (k / 2) % 3;
    if (k < 6) {
      q2.pose.translation.*kAxis[axis] += sign * 1e-7f;
    } else {
      Vec3<float> e;
      e.*kAxis[axis] = 1.0f;
      q2.twist.linear = q.twist.linear + cross(e, q.twist.linear) * (sign * 2e-7f) + e * (sign * 2e-7f * speed);
    }
    jump = std::max(jump, double(norm(Vec3<double>::cast(exact.reduce_one(q2).wrench.force - f0))));
  }
  return jump;
}

// A world, a start and a goal to compare the GPU rollouts with the CPU's on.
struct RolloutCase {
  const char* name;
  world::SnapshotPtr snap;
  Motorf start, goal;
  int steps = 200;
};

// Every step of the GPU rollouts against the CPU step from the same state (within the parity
// bound, or at a detected switch of the field), clearances and costs; and the whole trajectories
// against the CPU planner's where they are well-conditioned (counted in `conditioned`).
void check_rollouts(const RolloutCase& scene, const std::vector<planner::AgentConfig>& agents, std::vector<int>& conditioned,
                    const exec::Policy& gpu_policy) {
  const char* scene_name = scene.name;
  const world::SnapshotPtr& snap = scene.snap;
  planner::PlannerSettings ps;
  ps.steps = scene.steps;
  planner::Planner cpu(agents, ps, cpu_grid), gpu(agents, ps, gpu_policy);
  ASSERT_TRUE(gpu.gpu_rollouts());
  cpu.set_world(snap);
  gpu.set_world(snap);
  planner::AgentState s;
  s.pose = scene.start;
  s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f});
  const planner::Rollouts rc = cpu.plan(s, scene.goal).rollouts;
  // The CPU planner from float-rounding changes of the start: along each axis and of the velocity.
  std::vector<planner::Rollouts> moved;
  for (int k = 0; k < 4; ++k) {
    planner::AgentState s2 = s;
    if (k < 3)
      s2.pose.translation.*kAxis[k] += 1e-7f;
    else
      s2.twist.linear = s2.twist.linear * (1.0f + 2e-7f);
    moved.push_back(cpu.plan(s2, scene.goal).rollouts);
  }
  const planner::Rollouts rg = gpu.plan(s, scene.goal).rollouts;
  ForceEngine engine(cpu_grid), exact(cpu_scalar_double);
  engine.set_world(snap);
  exact.set_world(snap);
  for (int a = 0; a < rc.agents; ++a) {
    // 1. step by step
    double step_gap = 0, clear_gap = 0;
    planner::CostAccumulator acc;
    for (int k = 0; k < rg.steps; ++k) {
      const std::size_t at = static_cast<std::size_t>(a) * rg.steps + k;
      planner::AgentState sk{rg.poses[at], rg.twists[at]};
      AgentQuery q = planner::make_query(agents[a], sk, scene.goal);
      q.distance_cutoff = ps.cost.r_obs;
      const ForceResult f = engine.reduce_one(q);
      if (std::isfinite(f.min_distance) || std::isfinite(rg.clearance[at]))
        clear_gap = std::max(clear_gap, double(std::fabs(f.min_distance - rg.clearance[at])));
      acc.add(sk.pose.translation, rg.clearance[at], scene.goal.translation, ps.cost);
      if (k + 1 < rg.steps) {
        const auto gap_from = [&](const Wrench<float>& fr) {
          const planner::AgentState next = planner::step_point_mass(agents[a], sk, scene.goal, fr, ps.dt);
          return std::max(double(norm(next.pose.translation - rg.poses[at + 1].translation)),
                          double(norm(next.twist.linear - rg.twists[at + 1].linear)) * ps.dt);
        };
        const double df = 1e-5 * test::magnitude_sum(q, *snap);
        const double bound = 1e-6 + double(ps.dt) * ps.dt / agents[a].inertia.mass * df;
        // Against the CPU engine's float step, else against the step from the double-precision
        // reference force (the oracle: where float rounding decides a switch, the CPU's float
        // evaluation may be the one that is off).
        double gap = gap_from(f.wrench);
        if (gap > bound) gap = std::min(gap, gap_from(exact.reduce_one(q).wrench));
        if (gap > bound) {
          const double jump = force_jump(exact, q);
          if (jump <= df) {  // what the failure report needs: the forces, and the jump at coarser probes
            ForceEngine gpu_engine(cuda_grid);
            gpu_engine.set_world(snap);
            const Vec3<float> fc = f.wrench.force, fe = exact.reduce_one(q).wrench.force,
                              fg = gpu_engine.reduce_one(q).wrench.force;
            const planner::AgentState next = planner::step_point_mass(agents[a], sk, scene.goal, exact.reduce_one(q).wrench, ps.dt);
            const Vec3<float> dv = rg.twists[at + 1].linear - next.twist.linear;
            std::printf("[ rollout diag ] p (%.9g %.9g %.9g) v (%.9g %.9g %.9g) |v| %.3g\n"
                        "  f_cpu (%.7g %.7g %.7g) f_exact (%.7g %.7g %.7g) f_cuda_grid (%.7g %.7g %.7g) sum|f_i| %.4g contributing %d\n"
                        "  next v gpu-exact (%.3g %.3g %.3g) -> implied force gap %.4g N; next p gap %.3g m\n",
                        sk.pose.translation.x, sk.pose.translation.y, sk.pose.translation.z, sk.twist.linear.x,
                        sk.twist.linear.y, sk.twist.linear.z, double(norm(sk.twist.linear)), fc.x, fc.y, fc.z, fe.x, fe.y,
                        fe.z, fg.x, fg.y, fg.z, test::magnitude_sum(q, *snap), int(f.contributing), dv.x, dv.y, dv.z,
                        double(norm(dv)) * agents[a].inertia.mass / ps.dt,
                        double(norm(next.pose.translation - rg.poses[at + 1].translation)));
            for (float scale : {1e-6f, 1e-5f, 1e-4f}) {
              double jmp = 0;
              for (int ax = 0; ax < 3; ++ax)
                for (float sg : {-1.0f, 1.0f}) {
                  AgentQuery q2 = q;
                  q2.pose.translation.*kAxis[ax] += sg * scale;
                  jmp = std::max(jmp, double(norm(Vec3<double>::cast(exact.reduce_one(q2).wrench.force - fe))));
                }
              std::printf("  jump under %.0e m: %.4g N\n", double(scale), jmp);
            }
          }
          EXPECT_GT(jump, df) << scene_name << " agent " << a << " " << agents[a].name << " step " << k << ": the GPU step is "
                              << gap << " m off the CPU step (bound " << bound << ") where the force is continuous";
          ++switch_steps;
        } else {
          step_gap = std::max(step_gap, gap);
        }
        ++steps_checked;
      }
    }
    planner::Costs want = acc.finish(ps.cost, ps.weights, ps.min_clearance);
    if (planner::rollout_stalled(&rg.pose(a, 0), rg.steps, ps.dt, scene.goal.translation, ps.cost.r_goal, ps.stall_window,
                                 ps.stall_speed))
      want.total += ps.stall_penalty;  // the host-side stall rule (docs/planner.md)
    EXPECT_LE(clear_gap, 1e-6) << scene_name << " agent " << a;
    EXPECT_NEAR(rg.costs[a].total, want.total, 1e-5 * (1.0 + std::fabs(want.total))) << scene_name << " agent " << a;
    // 2. whole trajectories where they are well-conditioned
    int first = -1;
    double spread = 0;
    for (const planner::Rollouts& r : moved) spread = std::max(spread, max_gap(rc, r, a));
    const double gap = max_gap(rc, rg, a, &first);
    const bool well = spread <= 1e-5;
    if (well) {
      ++conditioned[static_cast<int>(agents[a].heuristic)];
      EXPECT_LE(gap, 1e-4) << scene_name << " agent " << a << " " << agents[a].name;
      EXPECT_NEAR(rc.costs[a].total, rg.costs[a].total, 1e-3) << scene_name << " agent " << a;
    }
    std::printf("[ rollout ] %-9s agent %2d %-20s step %.2g m, clearance %.2g m | gpu-cpu %.3g m (first > 1e-6 at %d), "
                "cpu under 1e-7 m start change %.3g m%s\n",
                scene_name, a, agents[a].name.c_str(), step_gap, clear_gap, gap, first, spread,
                well ? "" : "  (ill-conditioned: path not compared)");
  }
}

void check_scene(const char* scene_name, const std::vector<planner::AgentConfig>& agents, std::vector<int>& conditioned,
                 const exec::Policy& gpu_policy = cuda) {
  const eval::Scene scene = eval::builtin_scene(scene_name);
  check_rollouts({scene_name, world::make_snapshot(eval::sample_scene(scene, 0.0f)), scene.start, scene.goal}, agents,
                 conditioned, gpu_policy);
}

// A small wall of 2 cm spheres 0.4 m in front of four agents of the heuristics whose lists carry
// something beside the sphere (neighbour offsets, the random sphere term) and two that do not,
// 40 steps: small enough for compute-sanitizer racecheck, which `gpu-check sanitize` runs it
// under (the list gather, the list loop and the cluster's exchange over real spheres), also with
// ranks walking the grid beside the lists (GMAPP_CUDA_WALK_RANKS).
TEST(Gpu, RolloutInASmallWorldStepsLikeTheCpu) {
  GMAPP_NEED_GPU();
  world::Box wall;
  wall.size = {0.4f, 0.08f, 0.4f};
  wall.pose = Motorf::from_translation({0.0f, 0.4f, 0.0f});
  const auto snap = world::make_snapshot(world::sample(wall, 0.02f));
  ASSERT_GT(snap->size(), 100u);
  std::vector<planner::AgentConfig> agents;
  for (const planner::AgentConfig& a : planner::multi_ensemble())
    if (a.name == "apf_large" || a.name == "mfi_large" || a.name == "obstacle_large" || a.name == "random_large")
      agents.push_back(a);
  ASSERT_EQ(agents.size(), 4u);
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  check_rollouts({"small wall", snap, Motorf::from_translation({0.05f, 0.0f, 0.02f}), Motorf::from_translation({0.0f, 1.0f, 0.0f}), 40},
                 agents, conditioned, cuda);
  EXPECT_EQ(steps_checked, 4 * 39);
}

// Every step of the five scenes' rollouts (check_scene) with the kernel `policy` selects.
void check_every_scene(const exec::Policy& policy, const char* label) {
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  for (const char* scene : {"trap", "opening", "opening2", "cluttered", "complex"})
    check_scene(scene, planner::multi_ensemble(), conditioned, policy);
  int well = 0;
  for (int h = 0; h < kHeuristicCount; ++h) well += conditioned[h];
  std::printf("[ rollout ] %s%d well-conditioned rollouts compared whole; %d of %d steps at a force switch\n", label, well,
              switch_steps, steps_checked);
  EXPECT_GE(well, 10) << label << "too few well-conditioned rollouts: the whole-trajectory check says little";
  EXPECT_LE(switch_steps * 200, steps_checked) << label << "more than 0.5% of the steps sit at a force switch";
}

TEST(Gpu, RolloutKernelMatchesTheCpuPlanner) {
  GMAPP_NEED_GPU();
  check_every_scene(cuda, "");
}

// exec::Policy::fast_math: the kernel with FMA contraction and approximate division and square
// root, held to the same step-by-step and whole-trajectory bounds as the IEEE build.
TEST(Gpu, FastMathRolloutsMatchTheCpuPlanner) {
  GMAPP_NEED_GPU();
  check_every_scene(cuda.with_fast_math(), "fast math: ");
}

// An environment variable set for a scope, restored (or unset) at its end.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value, 1);
  }
  ~ScopedEnv() {
    if (old_)
      setenv(name_, old_->c_str(), 1);
    else
      unsetenv(name_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  const char* name_;
  std::optional<std::string> old_;
};

// Lists gathered ahead of the agents along their velocity (GMAPP_CUDA_LEAD for all; the tuner may
// choose it per agent, RolloutAgent::lead): every step of every scene still steps like the CPU
// planner, since the rebuild test keeps each list a superset of the spheres within reach; in the
// IEEE and the fast build.
TEST(Gpu, RolloutListsGatheredAheadStepLikeTheCpu) {
  GMAPP_NEED_GPU();
  ScopedEnv lead("GMAPP_CUDA_LEAD", "0.75");
  check_every_scene(cuda, "lists 0.75 skin ahead: ");
  check_every_scene(cuda.with_fast_math(), "lists 0.75 skin ahead, fast math: ");
  // The variable reaches the agents and fixes their leads for the tuning, which says so.
  const eval::Scene scene = eval::builtin_scene("complex");
  planner::Planner tuned(planner::multi_ensemble(), planner::PlannerSettings{}, cuda.with_tuning());
  tuned.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  tuned.plan(planner::AgentState{Motorf(Rotor<float>(), scene.start.translation), Twist<float>()}, scene.goal);
  EXPECT_NE(tuned.tuning().find(" leads 0.75,0.75,"), std::string::npos) << tuned.tuning();
}

// exec::Policy::tune: the first plan() times other plans of blocks an agent and other skins and
// keeps the fastest (tune_rollouts). The rollouts under what it chose are held to the bounds of
// the automatic plan's; a later plan() does not tune again and repeats the same bits.
TEST(Gpu, TunedRolloutsMatchTheCpuPlanner) {
  GMAPP_NEED_GPU();
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  for (const char* scene : {"cluttered", "complex"})
    for (const exec::Policy& p : {cuda.with_tuning(), cuda.with_fast_math().with_tuning()})
      check_scene(scene, planner::multi_ensemble(), conditioned, p);
  EXPECT_LE(switch_steps * 200, steps_checked) << "more than 0.5% of the steps sit at a force switch";

  const eval::Scene scene = eval::builtin_scene("complex");
  planner::Planner gpu(planner::multi_ensemble(), planner::PlannerSettings{}, cuda.with_tuning());
  gpu.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  planner::AgentState s;
  s.pose = scene.start;
  EXPECT_TRUE(gpu.tuning().empty());
  const planner::Rollouts first = gpu.plan(s, scene.goal).rollouts;
  const std::string line = gpu.tuning();
  EXPECT_EQ(line.rfind("tuning: blocks ", 0), 0u) << line;
  EXPECT_NE(line.find(" skins "), std::string::npos) << line;
  std::printf("[ rollout ] %s\n", line.c_str());
  const planner::Rollouts again = gpu.plan(s, scene.goal).rollouts;
  EXPECT_EQ(gpu.tuning(), line);
  ASSERT_EQ(first.poses.size(), again.poses.size());
  EXPECT_EQ(std::memcmp(first.poses.data(), again.poses.data(), first.poses.size() * sizeof(Motorf)), 0);
  EXPECT_EQ(std::memcmp(first.clearance.data(), again.clearance.data(), first.clearance.size() * sizeof(float)), 0);

  // Planner::tune runs it ahead of the first plan(), once.
  planner::Planner early(planner::multi_ensemble(), planner::PlannerSettings{}, cuda.with_tuning());
  early.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  EXPECT_TRUE(early.tune_pending());
  const std::string ahead = early.tune(s, scene.goal);
  EXPECT_FALSE(early.tune_pending());
  EXPECT_EQ(ahead.rfind("tuning: blocks ", 0), 0u) << ahead;
  early.plan(s, scene.goal);
  EXPECT_EQ(early.tuning(), ahead);

  // What the variables fix, the tuning leaves: with both fixed, nothing is tuned.
  ScopedEnv blocks("GMAPP_CUDA_BLOCKS_PER_AGENT", "4"), skin("GMAPP_CUDA_SKIN", "0.2");
  planner::Planner fixed(planner::multi_ensemble(), planner::PlannerSettings{}, cuda.with_tuning());
  fixed.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  fixed.plan(s, scene.goal);
  EXPECT_NE(fixed.tuning().find("nothing to tune"), std::string::npos) << fixed.tuning();
}

// The tuning variables a GPU planner is built under: blocks an agent, threads a block, the fast
// build, and the cluster ranks that walk the grid beside the others' lists.
struct KernelShape {
  const char* blocks;
  const char* threads;
  const char* fast;
  const char* walk = "0";
};
planner::Rollouts gpu_rollouts_with(const KernelShape& k, const std::vector<planner::AgentConfig>& agents,
                                    const char* scene_name) {
  const eval::Scene scene = eval::builtin_scene(scene_name);
  planner::PlannerSettings ps;
  std::unique_ptr<planner::Planner> gpu;
  {
    ScopedEnv b("GMAPP_CUDA_BLOCKS_PER_AGENT", k.blocks), t("GMAPP_CUDA_THREADS", k.threads), f("GMAPP_CUDA_FAST", k.fast),
        w("GMAPP_CUDA_WALK_RANKS", k.walk);
    gpu = std::make_unique<planner::Planner>(agents, ps, cuda);
  }
  gpu->set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  planner::AgentState s;
  s.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f}), scene.start.translation);
  s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f});
  return gpu->plan(s, scene.goal).rollouts;
}

// A block whose Verlet list overflows walks the grid while the other blocks of its cluster read
// their lists: the shares must still partition the spheres (each counted once). On the H100 a
// 256-thread run of the test above failed in the complex scene (mfi_large, a 2.8 N force gap
// where the force is continuous) when the walk took the box around the agent and the lists the
// box, larger by the skin, around where they were gathered. GMAPP_CUDA_WALK_RANKS makes ranks
// walk every step. A walk over the gather's box visits a thread's spheres in its list's order,
// so in the IEEE build the rollouts are the same bits whichever ranks walk, for clusters of 2, 8
// and 16 blocks and every block size; the fast build (contraction may round the two paths'
// arithmetic differently) is checked step by step against the CPU as above.
TEST(Gpu, RolloutBlocksMixingListsAndGridWalksCountEverySphereOnce) {
  GMAPP_NEED_GPU();
  const auto agents = planner::multi_ensemble();
  for (const char* scene : {"complex", "trap"})
    for (const char* blocks : {"2", "8", "16"})
      for (const char* threads : {"512", "384", "256"}) {
        const planner::Rollouts lists = gpu_rollouts_with({blocks, threads, "0", "0"}, agents, scene);
        for (const char* walk : {"0x5555", "0xffff"}) {
          const planner::Rollouts mixed = gpu_rollouts_with({blocks, threads, "0", walk}, agents, scene);
          const std::string what = std::string(scene) + ", blocks " + blocks + ", threads " + threads + ", walking ranks " + walk;
          ASSERT_EQ(mixed.poses.size(), lists.poses.size()) << what;
          std::size_t differ = 0;
          for (std::size_t i = 0; i < lists.poses.size(); ++i)
            differ += std::memcmp(&lists.poses[i], &mixed.poses[i], sizeof(Motorf)) != 0 ||
                      std::memcmp(&lists.twists[i], &mixed.twists[i], sizeof(Twist<float>)) != 0 ||
                      std::memcmp(&lists.clearance[i], &mixed.clearance[i], sizeof(float)) != 0;
          EXPECT_EQ(differ, 0u) << what << ": samples that differ from the rollouts with every block reading its list";
        }
      }
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  {
    ScopedEnv w("GMAPP_CUDA_WALK_RANKS", "0x55");
    for (const char* scene : {"complex", "trap"}) check_scene(scene, agents, conditioned, cuda.with_fast_math());
  }
  std::printf("[ rollout ] mixed lists and walks, fast math: %d of %d steps at a force switch\n", switch_steps, steps_checked);
  EXPECT_LE(switch_steps * 200, steps_checked) << "fast math: more than 0.5% of the steps sit at a force switch";
}

// The rotor half of every step comes from the host (the rotation never sees an obstacle), one
// trajectory per class of agents with equal gains and inertia: every rotor and angular velocity
// of the GPU rollouts is the CPU planner's bit for bit, and the first steps' positions, before
// float summation order can matter, agree closely. In every shape of the kernel (blocks an agent,
// threads a block), in the GMAPP_CUDA_FAST build, and with agents of three classes.
TEST(Gpu, RolloutRotorsAreTheCpuPlannersBitForBit) {
  GMAPP_NEED_GPU();
  std::vector<planner::AgentConfig> classes = planner::multi_ensemble();  // all of one class
  classes[3].gains.k_ang *= 1.5f;                                          // a second class
  classes[7].inertia.rot_inertia *= 2.0f;                                  // a third
  classes[12].inertia.rot_inertia *= 2.0f;                                 // the third again
  for (const char* name : {"trap", "complex"}) {
    for (const bool three : {true, false}) {
      const std::vector<planner::AgentConfig> ens = three ? classes : planner::multi_ensemble();
      const eval::Scene scene = eval::builtin_scene(name);
      planner::PlannerSettings ps;
      planner::Planner cpu(ens, ps, cpu_grid);
      cpu.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
      planner::AgentState s;
      s.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f}), scene.start.translation);
      s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f});
      const planner::Rollouts rc = cpu.plan(s, scene.goal).rollouts;
      // 384 threads: 12 warps, the one block size whose warps are not a power of two (also with one
      // block an agent: "1"); 16 blocks: a non-portable cluster.
      for (const KernelShape& k : {KernelShape{"0", "512", "0"}, KernelShape{"1", "512", "0"}, KernelShape{"2", "512", "0"},
                                   KernelShape{"4", "256", "0"}, KernelShape{"0", "256", "0"}, KernelShape{"0", "512", "1"},
                                   KernelShape{"0", "384", "0"}, KernelShape{"1", "384", "0"}, KernelShape{"16", "384", "0"}}) {
        const std::string what = std::string(name) + (three ? ", three classes" : "") + ", blocks " + k.blocks + ", threads " +
                                 k.threads + ", fast " + k.fast;
        const planner::Rollouts g = gpu_rollouts_with(k, ens, name);
        ASSERT_EQ(g.poses.size(), rc.poses.size()) << what;
        std::size_t rotor_diff = 0;
        for (std::size_t i = 0; i < rc.poses.size(); ++i)
          rotor_diff += std::memcmp(&rc.poses[i].rotor, &g.poses[i].rotor, sizeof(Rotor<float>)) != 0 ||
                        std::memcmp(&rc.twists[i].angular, &g.twists[i].angular, sizeof(Vec3<float>)) != 0;
        EXPECT_EQ(rotor_diff, 0u) << what << ": samples whose rotor differs from the CPU's";
        for (int a = 0; a < rc.agents; ++a)
          EXPECT_LE(norm(g.pose(a, 10).translation - rc.pose(a, 10).translation), 1e-5f) << what << " agent " << a;
      }
    }
  }
}

// The rotor halves are uploaded again only where the start's rotor or angular velocity or the
// goal's rotor changed (a robot that does not turn reuses them every cycle): a planner kept across
// cycles of other states and goals still has the CPU planner's rotors bit for bit, and the same
// translations, at every cycle.
TEST(Gpu, RolloutRotorHalvesFollowEveryCyclesStartAndGoal) {
  GMAPP_NEED_GPU();
  const eval::Scene scene = eval::builtin_scene("complex");
  const world::SnapshotPtr w = world::make_snapshot(eval::sample_scene(scene, 0.0f));
  planner::PlannerSettings ps;
  planner::Planner gpu(planner::multi_ensemble(), ps, cuda);
  gpu.set_world(w);
  const Rotor<float> turned = Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f});
  const Rotor<float> other = Rotor<float>::from_rotation_vector({-0.5f, 0.1f, 0.2f});
  struct Cycle {
    const char* what;
    Rotor<float> start;
    Vec3<float> offset, angular, linear;
    Rotor<float> goal;
  };
  const Cycle cycles[] = {
      {"turned start", turned, {0, 0, 0}, {0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f}, scene.goal.rotor},
      {"same rotors, moved and faster", turned, {0.05f, -0.03f, 0.02f}, {0.0f, 0.0f, 0.1f}, {0.3f, 0.0f, 0.1f}, scene.goal.rotor},
      {"same rotors again", turned, {0.05f, -0.03f, 0.02f}, {0.0f, 0.0f, 0.1f}, {0.3f, 0.0f, 0.1f}, scene.goal.rotor},
      {"other angular velocity", turned, {0, 0, 0}, {0.2f, 0.0f, 0.0f}, {0.1f, 0.3f, 0.0f}, scene.goal.rotor},
      {"other start rotor", other, {0, 0, 0}, {0.2f, 0.0f, 0.0f}, {0.1f, 0.3f, 0.0f}, scene.goal.rotor},
      {"other goal rotor", other, {0, 0, 0}, {0.2f, 0.0f, 0.0f}, {0.1f, 0.3f, 0.0f}, turned},
      {"not turning", Rotor<float>(), {0, 0, 0}, {0, 0, 0}, {0.1f, 0.3f, 0.0f}, Rotor<float>()},
  };
  for (const Cycle& c : cycles) {
    planner::AgentState s;
    s.pose = Motorf(c.start, scene.start.translation + c.offset);
    s.twist = Twist<float>(c.angular, c.linear);
    const Motorf goal(c.goal, scene.goal.translation);
    planner::Planner cpu(planner::multi_ensemble(), ps, cpu_grid);
    cpu.set_world(w);
    const planner::Rollouts rc = cpu.plan(s, goal).rollouts;
    const planner::Rollouts g = gpu.plan(s, goal).rollouts;
    ASSERT_EQ(g.poses.size(), rc.poses.size()) << c.what;
    std::size_t rotor_diff = 0;
    for (std::size_t i = 0; i < rc.poses.size(); ++i)
      rotor_diff += std::memcmp(&rc.poses[i].rotor, &g.poses[i].rotor, sizeof(Rotor<float>)) != 0 ||
                    std::memcmp(&rc.twists[i].angular, &g.twists[i].angular, sizeof(Vec3<float>)) != 0;
    EXPECT_EQ(rotor_diff, 0u) << c.what << ": samples whose rotor differs from the CPU's";
    for (int a = 0; a < rc.agents; ++a)
      EXPECT_LE(norm(g.pose(a, 10).translation - rc.pose(a, 10).translation), 1e-5f) << c.what << " agent " << a;
  }
}

// The kernels write the samples into the caller's arrays (registered with the driver), or, where
// the driver refuses to register them (forced by GMAPP_CUDA_NO_REGISTER=1), into the rollouts'
// pinned outputs, which run() copies: both give the same bits, cycle after cycle (the log says
// which path each took). And the rotor
// halves are computed once for cycles that start from the same rotors and angular velocity
// towards the same goal rotor (GMAPP_CUDA_HOST_TIMES counts the cycles that computed them).
TEST(Gpu, RolloutOutputsCopiedOrWrittenInPlaceAreTheSameBitsAndHalvesAreReused) {
  GMAPP_NEED_GPU();
  const eval::Scene scene = eval::builtin_scene("complex");
  const world::SnapshotPtr w = world::make_snapshot(eval::sample_scene(scene, 0.0f));
  planner::PlannerSettings ps;
  constexpr int kCycles = 3;
  auto cycles = [&](const char* no_register, std::string& log) {
    std::vector<planner::Rollouts> out;
    ScopedEnv r("GMAPP_CUDA_NO_REGISTER", no_register), h("GMAPP_CUDA_HOST_TIMES", "1");
    testing::internal::CaptureStderr();
    try {
      planner::Planner gpu(planner::multi_ensemble(), ps, cuda);
      gpu.set_world(w);
      for (int i = 0; i < kCycles; ++i) {
        planner::AgentState s;
        s.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f}), scene.start.translation + Vec3<float>(0.01f * i, 0.0f, 0.0f));
        s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f + 0.05f * i, 0.3f, 0.0f});
        out.push_back(gpu.plan(s, scene.goal).rollouts);
      }
    } catch (...) {  // stderr back before the failure is reported
      log = testing::internal::GetCapturedStderr();
      throw;
    }  // the rollouts print their host phases when they go
    log = testing::internal::GetCapturedStderr();
    return out;
  };
  std::string in_place_log, copied_log;
  const std::vector<planner::Rollouts> in_place = cycles("0", in_place_log), copied = cycles("1", copied_log);
  for (int i = 0; i < kCycles; ++i) {
    const planner::Rollouts &a = in_place[static_cast<std::size_t>(i)], &b = copied[static_cast<std::size_t>(i)];
    ASSERT_EQ(a.poses.size(), b.poses.size());
    ASSERT_FALSE(a.poses.empty());
    EXPECT_EQ(std::memcmp(a.poses.data(), b.poses.data(), a.poses.size() * sizeof(Motorf)), 0) << "cycle " << i << ": poses";
    EXPECT_EQ(std::memcmp(a.twists.data(), b.twists.data(), a.twists.size() * sizeof(Twist<float>)), 0) << "cycle " << i << ": twists";
    EXPECT_EQ(std::memcmp(a.clearance.data(), b.clearance.data(), a.clearance.size() * sizeof(float)), 0) << "cycle " << i << ": clearances";
    ASSERT_EQ(a.costs.size(), b.costs.size());
    for (std::size_t j = 0; j < a.costs.size(); ++j) EXPECT_EQ(a.costs[j].total, b.costs[j].total) << "cycle " << i << ", agent " << j;
  }
  // The cycles differ (another start translation and linear velocity), the rollouts with them.
  EXPECT_NE(std::memcmp(in_place[0].poses.data(), in_place[1].poses.data(), in_place[0].poses.size() * sizeof(Motorf)), 0);
  for (const std::string* log : {&in_place_log, &copied_log}) {
    EXPECT_NE(log->find("mean of 3 cycles"), std::string::npos) << *log;
    EXPECT_NE(log->find("computed in 1 cycles"), std::string::npos) << *log;
  }
  // Both paths were taken: the planner's arrays registered and written in place, or all copied.
  EXPECT_NE(in_place_log.find("in place 3 of 3 arrays"), std::string::npos) << in_place_log;
  EXPECT_NE(copied_log.find("in place 0 of 3 arrays"), std::string::npos) << copied_log;
}

// Agents of different cluster sizes run in one launch a size, each on its own stream. An agent's
// rollout depends on its own cluster size only: those of the agents whose size did not change are
// the same bits as with one size for all (which catches a launch running the wrong agents or
// writing another's samples), and the others still step like the CPU planner. Also the automatic
// plan for the benchmark's 11 agents (on an H100: clusters of 16 for the six of reach 1 m, 4 and 8
// for the others) in every scene.
TEST(Gpu, RolloutAgentsOfMixedClusterSizesStepLikeTheCpu) {
  GMAPP_NEED_GPU();
  const auto agents = planner::multi_ensemble();
  ASSERT_EQ(agents.size(), 16u);
  const char* mixed = "8,16,8,4,8,2,8,1,8,16,8,4,8,2,8,1";
  for (const char* scene : {"complex", "trap"}) {
    const planner::Rollouts uniform = gpu_rollouts_with({"8", "384", "0"}, agents, scene);
    planner::Rollouts m;
    {
      ScopedEnv p("GMAPP_CUDA_BLOCKS_PLAN", mixed);
      m = gpu_rollouts_with({"0", "384", "0"}, agents, scene);
    }
    ASSERT_EQ(m.poses.size(), uniform.poses.size());
    const std::size_t steps = uniform.poses.size() / agents.size();
    std::size_t differ = 0, moved = 0, odd_differ = 0;
    for (std::size_t a = 0; a < agents.size(); ++a)
      for (std::size_t k = 0; k < steps; ++k) {
        const std::size_t i = a * steps + k;
        const bool d = std::memcmp(&uniform.poses[i], &m.poses[i], sizeof(Motorf)) != 0 ||
                       std::memcmp(&uniform.clearance[i], &m.clearance[i], sizeof(float)) != 0;
        (a % 2 == 0 ? differ : odd_differ) += d;
      }
    // Another cluster size partitions an agent's spheres differently, so its float sums round
    // differently somewhere: were the plan not applied, nothing would differ.
    EXPECT_GT(odd_differ, 0u) << scene << ": the agents given other cluster sizes are the uniform plan's bits (plan not applied?)";
    for (std::size_t a = 0; a < agents.size(); ++a)
      moved += norm(m.pose(static_cast<int>(a), static_cast<int>(steps) - 1).translation - m.pose(static_cast<int>(a), 0).translation) > 1e-3f;
    EXPECT_EQ(differ, 0u) << scene << ": samples of the 8-block agents that differ from the uniform plan's";
    EXPECT_EQ(moved, agents.size()) << scene << ": agents that did not move";
  }
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  {
    ScopedEnv p("GMAPP_CUDA_BLOCKS_PLAN", mixed);
    for (const char* scene : {"complex", "trap", "cluttered"}) check_scene(scene, agents, conditioned);
  }
  const std::vector<planner::AgentConfig> eleven(agents.begin(), agents.begin() + 11);
  for (const char* scene : {"trap", "opening", "opening2", "cluttered", "complex"}) check_scene(scene, eleven, conditioned);
  std::printf("[ rollout ] mixed cluster sizes: %d of %d steps at a force switch\n", switch_steps, steps_checked);
  EXPECT_LE(switch_steps * 200, steps_checked) << "mixed cluster sizes: more than 0.5% of the steps sit at a force switch";
}

TEST(Gpu, RolloutTuningVariablesAreChecked) {
  GMAPP_NEED_GPU();
  for (const auto& [var, bad] : {std::pair{"GMAPP_CUDA_SKIN", "-1"}, std::pair{"GMAPP_CUDA_LEAD", "-0.5"},
                                 std::pair{"GMAPP_CUDA_LEAD", "1.5"}, std::pair{"GMAPP_CUDA_THREADS", "1024"},
                                 std::pair{"GMAPP_CUDA_BLOCKS_PER_AGENT", "32"}, std::pair{"GMAPP_CUDA_BLOCKS_PER_AGENT", "16x"},
                                 std::pair{"GMAPP_CUDA_FAST", "yes"}, std::pair{"GMAPP_CUDA_WALK_RANKS", "0x10000"},
                                 std::pair{"GMAPP_CUDA_BLOCKS_PLAN", "8,8"}, std::pair{"GMAPP_CUDA_BLOCKS_PLAN", "8,8,8,8,8,8,8,8,8,8,8,8,8,8,8,3"},
                                 std::pair{"GMAPP_CUDA_BLOCKS_PLAN", "8,8,8,8,8,8,8,8,8,8,8,8,8,8,8,8,"}, std::pair{"GMAPP_CUDA_ABLATE", "32"},
                                 std::pair{"GMAPP_CUDA_EXCHANGE", "pull"}}) {
    ScopedEnv env(var, bad);
    try {
      planner::Planner gpu(planner::multi_ensemble(), planner::PlannerSettings{}, cuda);
      ADD_FAILURE() << var << "=" << bad << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(var), std::string::npos) << e.what();
    }
  }
  // A plan and a count for every agent exclude each other: one would be dropped silently.
  ScopedEnv plan("GMAPP_CUDA_BLOCKS_PLAN", "8,8,8,8,8,8,8,8,8,8,8,8,8,8,8,8"), blocks("GMAPP_CUDA_BLOCKS_PER_AGENT", "4");
  try {
    planner::Planner gpu(planner::multi_ensemble(), planner::PlannerSettings{}, cuda);
    ADD_FAILURE() << "GMAPP_CUDA_BLOCKS_PLAN with GMAPP_CUDA_BLOCKS_PER_AGENT was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("exclude"), std::string::npos) << e.what();
  }
}

TEST(Gpu, RolloutInEmptyWorldAndBadState) {
  GMAPP_NEED_GPU();
  planner::PlannerSettings ps;
  ps.steps = 50;
  planner::Planner gpu(planner::multi_ensemble(), ps, cuda), cpu(planner::multi_ensemble(), ps, cpu_grid);
  planner::AgentState s;
  EXPECT_THROW(gpu.plan(s, Motorf::from_translation({1, 0, 0})), Error);  // no world
  const auto empty = world::make_snapshot(world::SphereWorld{});
  gpu.set_world(empty);
  cpu.set_world(empty);
  const auto& rg = gpu.plan(s, Motorf::from_translation({1, 0, 0}));
  EXPECT_TRUE(std::isinf(rg.rollouts.clearance[10]));
  const Vec3<float> end_gpu = rg.rollouts.pose(0, 49).translation;
  const auto& rc = cpu.plan(s, Motorf::from_translation({1, 0, 0}));
  EXPECT_LE(norm(end_gpu - rc.rollouts.pose(0, 49).translation), 1e-5f);
  EXPECT_GT(end_gpu.x, 0.05f);  // it moved towards the goal
  s.twist.linear.x = std::nanf("");
  EXPECT_THROW(gpu.plan(s, Motorf::from_translation({1, 0, 0})), Error);
}

}  // namespace
}  // namespace gmapp::exec
