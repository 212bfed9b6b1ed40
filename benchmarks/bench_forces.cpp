// CPU force engine: one query and a batch of 11 against wall worlds of 1k to 1M spheres, for each
// backend; prints ns per query, sphere-pairs per second and the ratios between backends.
//
//   ./build/benchmarks/bench_forces                       # all
//   ./build/benchmarks/bench_forces --benchmark_filter=100000
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "wall_world.hpp"

namespace {

using namespace gmapp;

struct Key {
  std::string backend;
  std::size_t n;
  std::size_t batch;
  bool operator<(const Key& o) const { return std::tie(backend, n, batch) < std::tie(o.backend, o.n, o.batch); }
};
std::map<Key, double> g_ns_per_query;  // filled by the reporter
std::map<std::string, Key> g_names;

struct World {
  world::SnapshotPtr snap;
  std::vector<exec::AgentQuery> queries;  // rotated through, so no query sits in cache
};
const World& world_of(std::size_t n, HeuristicId h) {
  static std::map<std::pair<std::size_t, int>, std::unique_ptr<World>> cache;
  auto& slot = cache[{n, static_cast<int>(h)}];
  if (!slot) {
    const bench::WallWorld w = bench::wall_world(n);
    slot = std::make_unique<World>();
    slot->snap = world::make_snapshot(w.world);
    slot->queries = bench::wall_queries(w, h, 256, 17);
  }
  return *slot;
}

void run(benchmark::State& state, exec::Policy policy, std::size_t n, std::size_t batch, HeuristicId h) {
  const World& w = world_of(n, h);
  exec::ForceEngine engine(policy);
  engine.set_world(w.snap);
  std::vector<exec::ForceResult> out(batch);
  std::size_t at = 0, contributing = 0;
  for (auto _ : state) {
    if (at + batch > w.queries.size()) at = 0;
    engine.reduce(w.queries.data() + at, batch, out.data());
    contributing += out[0].contributing;
    benchmark::DoNotOptimize(out.data());
    at += batch;
  }
  const double q = static_cast<double>(state.iterations()) * static_cast<double>(batch);
  state.counters["ns_per_query"] = benchmark::Counter(q * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["spheres_per_s"] = benchmark::Counter(q * static_cast<double>(w.snap->size()), benchmark::Counter::kIsRate);
  state.counters["contributing"] = static_cast<double>(contributing) / static_cast<double>(state.iterations());
  state.SetLabel(policy.backend == exec::Backend::cpu_simd || policy.backend == exec::Backend::cpu_grid
                     ? exec::to_string(engine.simd_target())
                     : "");
}

class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const auto it = g_names.find(r.run_name.function_name);
      if (it == g_names.end() || r.iterations == 0) continue;
      const auto c = r.counters.find("ns_per_query");
      if (c != r.counters.end()) g_ns_per_query[it->second] = c->second.value;
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const std::size_t sizes[] = {1000, 10000, 100000, 1000000};
  const std::pair<const char*, exec::Policy> backends[] = {
      {"scalar", exec::cpu_scalar}, {"simd", exec::cpu_simd}, {"grid", exec::cpu_grid}};
  for (std::size_t n : sizes)
    for (std::size_t batch : {std::size_t(1), std::size_t(11)})
      for (const auto& [name, policy] : backends) {
        const std::string bname = std::string("apf/") + name + "/" + std::to_string(n) + "/batch" + std::to_string(batch);
        g_names[bname] = Key{name, n, batch};
        benchmark::RegisterBenchmark(bname.c_str(), [policy = policy, n, batch](benchmark::State& s) {
          run(s, policy, n, batch, HeuristicId::apf);
        })->Unit(benchmark::kMicrosecond);
      }
  RatioReporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  benchmark::Shutdown();

  std::printf("\nAPF, wall worlds (r_O = 0.02 m lattice, 4 layers), r_d = 0.3 m; ns per query and ratios in this run\n");
  std::printf("%9s %6s %12s %12s %12s %10s %10s %10s\n", "spheres", "batch", "scalar", "simd", "grid", "simd/scal", "grid/simd",
              "grid/scal");
  for (std::size_t n : sizes)
    for (std::size_t batch : {std::size_t(1), std::size_t(11)}) {
      auto get = [&](const char* b) {
        const auto it = g_ns_per_query.find(Key{b, n, batch});
        return it == g_ns_per_query.end() ? 0.0 : it->second;
      };
      const double s = get("scalar"), v = get("simd"), g = get("grid");
      if (s == 0 && v == 0 && g == 0) continue;
      auto ratio = [](double a, double b) { return (a > 0 && b > 0) ? a / b : 0.0; };
      std::printf("%9zu %6zu %12.0f %12.0f %12.0f %9.1fx %9.1fx %9.1fx\n", n, batch, s, v, g, ratio(s, v), ratio(v, g),
                  ratio(s, g));
    }
  return 0;
}
