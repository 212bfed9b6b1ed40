// One planning cycle (N_a agents × N_k steps, MULTI's heuristics) on every path this build has:
// the CPU grid planner, Algorithm 1 as published (cuda_alg1: one kernel and stream per heuristic
// type, a host round trip per step), the warp-shuffle brute force and the grid kernel (also a
// round trip per step), and the whole-rollout kernel (exec::cuda: one launch per cycle). Wall
// worlds of N_O ∈ {1k, 10k, 100k, 1M} spheres; the agents start 0.5 m in front of the first wall.
//
//   ./build/benchmarks/bench_cycle                       # everything (CUDA paths need a GPU)
//   ./build/benchmarks/bench_cycle --benchmark_filter=/11x200
// The GPU rollouts' launch options come from GMAPP_CUDA_* variables (src/cli/rollout_env.hpp).
// After the tables, the physical floor of an 11 x 200 cycle (GMAPP_BENCH_NO_FLOOR=1 leaves it out).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <iterator>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include "gmapp/planner/planner.hpp"
#include "rollout_env.hpp"
#include "wall_world.hpp"

namespace {
using namespace gmapp;

using Key = std::tuple<std::string, std::size_t, int, int>;  // path, N_O, N_a, N_k
std::map<Key, double> g_ms;
std::map<std::string, Key> g_names;
std::map<Key, std::string> g_tuning;  // what exec::Policy::tune chose, a line a benchmark

// n: wall worlds; kFar + n: the same neighbourhood for every n (bench::far_world).
constexpr std::size_t kFar = std::size_t{1} << 40;
const world::SnapshotPtr& world_of(std::size_t n) {
  static std::map<std::size_t, world::SnapshotPtr> cache;
  auto& s = cache[n];
  if (!s) s = world::make_snapshot(n >= kFar ? bench::far_world(n - kFar).world : bench::wall_world(n).world);
  return s;
}

void cycle(benchmark::State& state, const std::string& path, exec::Policy policy, std::size_t n, int agents, int steps) {
  const auto ens = planner::multi_ensemble(agents);
  planner::PlannerSettings ps;
  ps.steps = steps;
  std::unique_ptr<planner::Planner> p;
  try {
    if (policy.backend == exec::Backend::cuda) ps.gpu = tools::rollout_options_from_env(policy);  // scripts/gpu-check's variables
    p = std::make_unique<planner::Planner>(ens, ps, policy);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  p->set_world(world_of(n));
  planner::AgentState s;
  s.pose = Motorf::from_translation({0.0f, -0.5f, 0.0f});
  s.twist = Twist<float>({}, {0.0f, 0.3f, 0.0f});
  const Motorf goal = Motorf::from_translation({0.0f, 2.5f, 0.0f});
  p->plan(s, goal);  // warm-up: uploads, first launch (and, with Policy::tune, the tuning)
  if (!p->tuning().empty()) g_tuning[Key{path, n, agents, steps}] = p->tuning();
  for (auto _ : state) {
    p->reset();
    benchmark::DoNotOptimize(p->plan(s, goal).best);
  }
  state.counters["spheres"] = static_cast<double>(world_of(n)->size());
  state.counters["us_per_step"] = benchmark::Counter(static_cast<double>(state.iterations()) * steps * 1e-6,
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// The median ms of a path's run, 0 where it did not run.
double ms_of(const char* path, std::size_t n, int na, int nk) {
  const auto it = g_ms.find(Key{path, n, na, nk});
  return it == g_ms.end() ? 0.0 : it->second;
}

class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const auto it = g_names.find(r.run_name.function_name);
      if (it == g_names.end() || r.iterations == 0 || r.run_type != Run::RT_Iteration) continue;
      g_ms[it->second] = r.GetAdjustedRealTime() * 1e-3 / 1.0;  // reported in µs -> ms
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

// The physical floor of one cycle of 11 agents x 200 steps in each wall world, from the CPU
// planner's own rollouts (the same start, goal and agents as the benchmark): the sphere-agent pairs
// every exact path must evaluate (spheres whose surface is within the agent's reach,
// max(r_d, r_obs), of its surface at each sample), the bytes that come back, and the dependent steps.
void print_floor(const std::size_t* sizes, std::size_t count) {
  constexpr int kAgents = 11, kSteps = 200;
  auto ens = planner::multi_ensemble();
  ens.resize(kAgents);
  planner::PlannerSettings ps;
  ps.steps = kSteps;
  std::printf("\nPhysical floor of one 11x200 cycle (pairs counted along the CPU planner's rollouts)\n");
  std::printf("%8s %12s %14s %14s %16s %12s\n", "spheres", "pairs", "pairs/sample", "max/sample", "list bytes (MB)", "back (KB)");
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t n = sizes[i];
    planner::Planner p(ens, ps, exec::cpu_grid);
    p.set_world(world_of(n));
    planner::AgentState s;
    s.pose = Motorf::from_translation({0.0f, -0.5f, 0.0f});
    s.twist = Twist<float>({}, {0.0f, 0.3f, 0.0f});
    const planner::Rollouts r = p.plan(s, Motorf::from_translation({0.0f, 2.5f, 0.0f})).rollouts;
    const world::GridIndex& grid = world_of(n)->grid();
    double pairs = 0, most = 0;
    for (int a = 0; a < r.agents; ++a) {
      const HeuristicParams& h = ens[static_cast<std::size_t>(a)].params;
      const float reach = std::max(h.r_d, ps.cost.r_obs);
      for (int k = 0; k < r.steps; ++k) {
        const double c = static_cast<double>(grid.query(r.pose(a, k).translation, reach + h.r_a).size());
        pairs += c;
        most = std::max(most, c);
      }
    }
    const double samples = static_cast<double>(r.agents) * r.steps;
    const double back = samples * (sizeof(Motorf) + sizeof(Twist<float>) + sizeof(float)) / 1024.0;
    std::printf("%8zu %12.0f %14.1f %14.0f %16.1f %12.1f\n", n, pairs, pairs / samples, most, pairs * 2 * sizeof(float) * 4 / 1e6,
                back);
  }
  std::printf(
      "(list bytes: a float4 sphere and a float4 term a pair, read from shared memory; back: the poses,\n"
      " twists and clearances the host gets once a cycle; %d steps depend on each other, so the\n"
      " latency of one step, times %d, bounds the cycle from below as well: docs/benchmarks.md)\n",
      kSteps, kSteps);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const std::size_t sizes[] = {1000, 10000, 100000, 1000000};
  const int agent_counts[] = {1, 2, 11};
  const int step_counts[] = {50, 100, 200};
  const std::pair<const char*, exec::Policy> paths[] = {{"cpu_grid", exec::cpu_grid},
                                                        {"cuda_alg1", exec::cuda_alg1},
                                                        {"cuda_brute", exec::cuda_brute},
                                                        {"cuda_grid", exec::cuda_grid},
                                                        {"cuda_rollout", exec::cuda},
                                                        {"cuda_rollout_fast", exec::cuda.with_fast_math()},
                                                        {"cuda_rollout_tuned", exec::cuda.with_tuning()},
                                                        {"cuda_rollout_fast_tuned", exec::cuda.with_fast_math().with_tuning()}};
  for (std::size_t n : sizes)
    for (int na : agent_counts)
      for (int nk : step_counts)
        for (const auto& [name, policy] : paths) {
          if (exec::is_cuda(policy.backend) && !exec::cuda_available()) continue;
          const std::string b = std::string(name) + "/" + std::to_string(n) + "/" + std::to_string(na) + "x" + std::to_string(nk);
          g_names[b] = Key{name, n, na, nk};
          benchmark::RegisterBenchmark(b.c_str(), [name = std::string(name), policy = policy, n, na,
                                                   nk](benchmark::State& s) { cycle(s, name, policy, n, na, nk); })
              ->Unit(benchmark::kMicrosecond)
              ->UseRealTime();
        }
  // Larger ensembles (multi_ensemble(N), docs/planner.md): N × 200 at 100k and 1M spheres, for the
  // CPU grid and the rollout kernel.
  for (std::size_t n : {std::size_t{100000}, std::size_t{1000000}})
    for (int na : {32, 64, 128, 256})
      for (const auto& [name, policy] : paths) {
        const std::string nm(name);
        if (nm != "cpu_grid" && nm != "cuda_rollout" && nm != "cuda_rollout_tuned") continue;
        if (exec::is_cuda(policy.backend) && !exec::cuda_available()) continue;
        const std::string b = nm + "/" + std::to_string(n) + "/" + std::to_string(na) + "x200";
        g_names[b] = Key{name, n, na, 200};
        benchmark::RegisterBenchmark(
            b.c_str(), [name = nm, policy = policy, n, na](benchmark::State& s) { cycle(s, name, policy, n, na, 200); })
            ->Unit(benchmark::kMicrosecond)
            ->UseRealTime();
      }
  // The same neighbourhood with N_O growing elsewhere, 11 × 200, for the CPU grid and the rollout kernel.
  for (std::size_t n : sizes)
    for (const auto& [name, policy] : paths) {
      if (std::string(name) != "cpu_grid" && std::string(name).rfind("cuda_rollout", 0) != 0) continue;
      if (exec::is_cuda(policy.backend) && !exec::cuda_available()) continue;
      const std::string b = std::string(name) + "/far" + std::to_string(n) + "/11x200";
      g_names[b] = Key{name, kFar + n, 11, 200};
      benchmark::RegisterBenchmark(b.c_str(), [name = std::string(name), policy = policy,
                                               n](benchmark::State& s) { cycle(s, name, policy, kFar + n, 11, 200); })
          ->Unit(benchmark::kMicrosecond)
          ->UseRealTime();
    }
  TableReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  benchmark::Shutdown();

  std::printf("\nPlanning cycle, ms (median of the run's iterations), MULTI heuristics, wall worlds; ratios in this run\n");
  std::printf(
      "(fast: the rollout kernel with exec::Policy::fast_math; tuned, tuned_f: the same with exec::Policy::tune,\n"
      " the plan chosen at the warm-up cycle, printed below; best: the fastest of the four)\n");
  std::printf("%8s %7s %10s %10s %10s %10s %10s %10s %10s %10s %10s %10s\n", "spheres", "NaxNk", "cpu_grid", "alg1", "brute",
              "grid", "rollout", "fast", "tuned", "tuned_f", "alg1/best", "cpu/best");
  for (std::size_t n : sizes)
    for (int na : agent_counts)
      for (int nk : step_counts) {
        const auto get = [&](const char* p) { return ms_of(p, n, na, nk); };
        const double c = get("cpu_grid"), a = get("cuda_alg1"), b = get("cuda_brute"), g = get("cuda_grid"),
                     r = get("cuda_rollout"), f = get("cuda_rollout_fast"), t = get("cuda_rollout_tuned"),
                     tf = get("cuda_rollout_fast_tuned");
        if (c == 0 && a == 0 && r == 0 && f == 0 && t == 0 && tf == 0) continue;
        double best = 0;
        for (double x : {r, f, t, tf})
          if (x > 0 && (best == 0 || x < best)) best = x;
        auto ratio = [](double x, double y) { return (x > 0 && y > 0) ? x / y : 0.0; };
        std::printf("%8zu %3dx%-3d %10.3f %10.3f %10.3f %10.3f %10.3f %10.3f %10.3f %10.3f %9.1fx %9.1fx\n", n, na, nk, c, a, b,
                    g, r, f, t, tf, ratio(a, best), ratio(c, best));
      }
  std::printf("\nSame neighbourhood (one small wall near the agents, the other spheres >= 5 m away), 11x200, ms\n");
  std::printf("%8s %10s %10s %10s %10s %10s\n", "spheres", "cpu_grid", "rollout", "fast", "tuned", "tuned_f");
  for (std::size_t n : sizes) {
    const auto get = [&](const char* p) { return ms_of(p, kFar + n, 11, 200); };
    const double c = get("cpu_grid"), r = get("cuda_rollout"), f = get("cuda_rollout_fast"), t = get("cuda_rollout_tuned"),
                 tf = get("cuda_rollout_fast_tuned");
    if (c == 0 && r == 0 && f == 0 && t == 0 && tf == 0) continue;
    std::printf("%8zu %10.3f %10.3f %10.3f %10.3f %10.3f\n", n, c, r, f, t, tf);
  }
  if (!g_tuning.empty()) std::printf("\nWhat the tuned paths chose (exec::Policy::tune, at each benchmark's warm-up cycle)\n");
  for (const auto& [key, line] : g_tuning) {
    const auto& [path, n, na, nk] = key;
    std::printf("%-24s %8zu%s %3dx%-3d %s\n", path.c_str(), n >= kFar ? n - kFar : n, n >= kFar ? " far" : "    ", na, nk,
                line.c_str());
  }
  if (std::getenv("GMAPP_BENCH_NO_FLOOR") == nullptr) print_floor(sizes, std::size(sizes));
  return 0;
}
