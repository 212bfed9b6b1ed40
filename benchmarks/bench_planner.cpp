// Planning cycle on the CPU: N_a agents × N_k steps (one batched force query per step), costs and
// selection, on built-in scenes at t = 0, with the point mass or the Panda; one Panda arm step.
//
//   ./build/benchmarks/bench_planner
#include <benchmark/benchmark.h>

#include "gmapp/eval/scene.hpp"
#include "gmapp/planner/planner.hpp"

namespace {
using namespace gmapp;

void cycle(benchmark::State& state, const char* scene_name, int agents, int steps, bool panda = false) {
  const eval::Scene scene = eval::builtin_scene(scene_name);
  const world::SnapshotPtr snap = world::make_snapshot(eval::sample_scene(scene, 0.0f));
  auto ens = planner::multi_ensemble();
  ens.resize(static_cast<std::size_t>(agents));
  planner::PlannerSettings ps;
  ps.steps = steps;
  if (panda) ps.robot = planner::RobotModel::panda_at(scene.robot_base);
  planner::Planner p(ens, ps, exec::cpu_grid);
  p.set_world(snap);
  planner::RobotState s;
  s.agent.pose = scene.start;
  s.joints.q = scene.q_start;  // the Panda scenes' start is base · FK(q_start)
  for (auto _ : state) {
    p.reset();
    const planner::PlanResult& r = p.plan(s, scene.goal);
    benchmark::DoNotOptimize(r.best);
  }
  state.counters["spheres"] = static_cast<double>(snap->size());
  state.counters["us_per_step"] = benchmark::Counter(static_cast<double>(state.iterations()) * steps * 1e-6,
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// One arm step of an agent (twist update, damped least squares with limits, FK), free space.
void panda_step(benchmark::State& state) {
  const eval::Scene scene = eval::builtin_scene("bookshelf");
  const planner::AgentConfig a = planner::multi_ensemble()[3];
  const robot::PandaArm arm;
  robot::PandaState j;
  planner::AgentState s;
  s.pose = arm.pose(j.q);
  for (auto _ : state) {
    s = planner::step_panda(a, s, j, arm, scene.goal, Wrench<float>(), 0.02f);
    benchmark::DoNotOptimize(s.pose.translation.x);
  }
}

}  // namespace

BENCHMARK_CAPTURE(cycle, complex_11x200, "complex", 11, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, complex_12x200, "complex", 12, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, complex_11x100, "complex", 11, 100)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, complex_11x50, "complex", 11, 50)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, complex_2x200, "complex", 2, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, trap_12x200, "trap", 12, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, passage_12x200, "passage", 12, 200)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, bookshelf_12x200_pointmass, "bookshelf", 12, 200, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, bookshelf_12x200_panda, "bookshelf", 12, 200, true)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, tabletop_12x200_pointmass, "tabletop", 12, 200, false)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(cycle, tabletop_12x200_panda, "tabletop", 12, 200, true)->Unit(benchmark::kMillisecond);
BENCHMARK(panda_step)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
