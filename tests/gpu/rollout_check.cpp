// The GPU rollouts against the CPU planner: the checks every rollout test shares (rollout_check.hpp).
#include "rollout_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "gmapp/eval/scene.hpp"
#include "parity.hpp"
#include "support.hpp"

namespace gmapp::exec::test_gpu {

double max_gap(const planner::Rollouts& a, const planner::Rollouts& b, int agent, int* first) {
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

std::size_t rotor_diff(const planner::Rollouts& a, const planner::Rollouts& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.poses.size(); ++i)
    n += std::memcmp(&a.poses[i].rotor, &b.poses[i].rotor, sizeof(Rotor<float>)) != 0 ||
         std::memcmp(&a.twists[i].angular, &b.twists[i].angular, sizeof(Vec3<float>)) != 0;
  return n;
}

namespace {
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

}  // namespace

// Every step of the GPU rollouts against the CPU step from the same state (within the parity
// bound, or at a detected switch of the field), clearances and costs; and the whole trajectories
// against the CPU planner's where they are well-conditioned (counted in `conditioned`).
void check_rollouts(const RolloutCase& scene, const std::vector<planner::AgentConfig>& agents, std::vector<int>& conditioned,
                    const Policy& gpu_policy, const RolloutOptions& gpu_options) {
  const char* scene_name = scene.name;
  const world::SnapshotPtr& snap = scene.snap;
  planner::PlannerSettings ps;
  ps.steps = scene.steps;
  planner::PlannerSettings gs = ps;
  gs.gpu = gpu_options;
  planner::Planner cpu(agents, ps, cpu_grid), gpu(agents, gs, gpu_policy);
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
            const planner::AgentState next =
                planner::step_point_mass(agents[a], sk, scene.goal, exact.reduce_one(q).wrench, ps.dt);
            const Vec3<float> dv = rg.twists[at + 1].linear - next.twist.linear;
            std::printf(
                "[ rollout diag ] p (%.9g %.9g %.9g) v (%.9g %.9g %.9g) |v| %.3g\n"
                "  f_cpu (%.7g %.7g %.7g) f_exact (%.7g %.7g %.7g) f_cuda_grid (%.7g %.7g %.7g) sum|f_i| %.4g contributing %d\n"
                "  next v gpu-exact (%.3g %.3g %.3g) -> implied force gap %.4g N; next p gap %.3g m\n",
                sk.pose.translation.x, sk.pose.translation.y, sk.pose.translation.z, sk.twist.linear.x, sk.twist.linear.y,
                sk.twist.linear.z, double(norm(sk.twist.linear)), fc.x, fc.y, fc.z, fe.x, fe.y, fe.z, fg.x, fg.y, fg.z,
                test::magnitude_sum(q, *snap), int(f.contributing), dv.x, dv.y, dv.z,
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
    std::printf(
        "[ rollout ] %-9s agent %2d %-20s step %.2g m, clearance %.2g m | gpu-cpu %.3g m (first > 1e-6 at %d), "
        "cpu under 1e-7 m start change %.3g m%s\n",
        scene_name, a, agents[a].name.c_str(), step_gap, clear_gap, gap, first, spread,
        well ? "" : "  (ill-conditioned: path not compared)");
  }
}

void check_scene(const char* scene_name, const std::vector<planner::AgentConfig>& agents, std::vector<int>& conditioned,
                 const Policy& gpu_policy, const RolloutOptions& gpu) {
  const eval::Scene scene = eval::builtin_scene(scene_name);
  check_rollouts({scene_name, world::make_snapshot(eval::sample_scene(scene, 0.0f)), scene.start, scene.goal}, agents,
                 conditioned, gpu_policy, gpu);
}

void check_every_scene(const Policy& policy, const char* label, const RolloutOptions& gpu) {
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  for (const char* scene : {"trap", "opening", "opening2", "cluttered", "complex"})
    check_scene(scene, planner::multi_ensemble(), conditioned, policy, gpu);
  int well = 0;
  for (int h = 0; h < kHeuristicCount; ++h) well += conditioned[h];
  std::printf("[ rollout ] %s%d well-conditioned rollouts compared whole; %d of %d steps at a force switch\n", label, well,
              switch_steps, steps_checked);
  EXPECT_GE(well, 10) << label << "too few well-conditioned rollouts: the whole-trajectory check says little";
  EXPECT_LE(switch_steps * 200, steps_checked) << label << "more than 0.5% of the steps sit at a force switch";
}

planner::Rollouts gpu_rollouts_with(const KernelShape& k, const std::vector<planner::AgentConfig>& agents,
                                    const char* scene_name) {
  const eval::Scene scene = eval::builtin_scene(scene_name);
  planner::PlannerSettings ps;
  ps.gpu.blocks_per_agent = k.blocks;
  ps.gpu.threads = k.threads;
  ps.gpu.walk_ranks = k.walk;
  ps.gpu.blocks_plan = k.plan;
  ps.gpu.list_slots = k.list_slots;
  auto gpu = std::make_unique<planner::Planner>(agents, ps, cuda.with_fast_math(k.fast));
  gpu->set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  planner::AgentState s;
  s.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f}), scene.start.translation);
  s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f});
  return gpu->plan(s, scene.goal).rollouts;
}

}  // namespace gmapp::exec::test_gpu
