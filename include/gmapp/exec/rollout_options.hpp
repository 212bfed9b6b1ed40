// gmapp/exec/rollout_options.hpp — how the GPU whole-rollout engine shapes its launches.
//
//   planner::PlannerSettings ps;
//   ps.gpu.threads = 512;                 // threads a block
//   ps.gpu.blocks_per_agent = 8;          // every agent a cluster of 8 blocks (0: planned from the device)
//   planner::Planner p(agents, ps, exec::cuda);
//
// Read only where the planner runs its rollouts on the GPU (exec::cuda with the point mass). The
// defaults are the measured best (docs/benchmarks.md); every field exists for tuning, tests and
// benchmarks. The library reads no environment variable: tools that want to set these from the
// environment (benchmarks, scripts/gpu-check) do so themselves.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

namespace gmapp::exec {

namespace detail {
class RolloutProfiler;  // the tools' phase profile (cuda/rollout/profile.cu, not part of the library)
}

struct RolloutOptions {
  /// Threads a block: 256, 384 or 512 (one block an SM: 255, 168 and 128 registers a thread).
  int threads = 384;
  /// Every agent's Verlet-list skin, m, in [0, 1] (0: walk the grid every step). Unset: 0.2 m, and
  /// exec::Policy::tune may change it an agent; set: fixed (the tuning leaves skins and leads).
  std::optional<float> skin;
  /// How far ahead of every agent along its velocity its list is gathered, in skins, in [0, 1].
  /// Unset: 0, and the tuning may change it an agent; set: fixed.
  std::optional<float> lead;
  /// Blocks (a thread-block cluster where > 1) of every agent: 0 plans them from the device and the
  /// agents' reach; 1, 2, 4, 8 or 16 fixes them (the tuning then leaves the blocks).
  int blocks_per_agent = 0;
  /// One count an agent (1, 2, 4, 8 or 16), fixing the plan; empty: blocks_per_agent decides.
  /// Excludes blocks_per_agent > 0.
  std::vector<int> blocks_plan;
  /// Spheres a block's Verlet list holds (and as many neighbour offsets or sphere terms beside
  /// them; a heuristic with neither lists twice as many): 0 takes the most the device's shared
  /// memory a block allows (6784 on an H100); else in [512, 65536], rounded down to a multiple of
  /// 128, and an error where the device has not the memory for it.
  int list_slots = 0;
  /// Tests: the cluster ranks (bit r, ranks 0-15) that walk the grid every step beside the
  /// others' lists, as a block whose list overflowed does.
  unsigned walk_ranks = 0;
  /// Tests: false never registers the caller's arrays with the driver, so the kernels write the
  /// engine's own pinned outputs and each cycle copies them (the path taken where the driver
  /// refuses to register them).
  bool register_outputs = true;
  /// Benchmarks: print, when the engine goes, the mean host time of each cycle's phases (stderr).
  bool host_times = false;
  /// Tools only: every launch is the profile kernel of this profiler (phase cycles, ablations),
  /// which prints a line an agent after each cycle. Null in the library's own use.
  std::shared_ptr<detail::RolloutProfiler> profiler;
  /// Tests: fault injection. While the counter is above zero, each run of the rollout engine (CPU
  /// and GPU, whatever the policy) takes one from it and fails with gmapp::Error after its work: the
  /// GPU engine raises cudaErrorLaunchFailure through its CUDA error check once the launch has
  /// completed, so the error path and the recovery after it are the real ones. A test sets the
  /// counter while a planner runs ("a GPU error mid-run") and the next runs succeed again. Null in
  /// the library's own use.
  std::shared_ptr<std::atomic<int>> inject_failures;
};

/// Throws gmapp::Error naming the field and the valid values. `agents`: the ensemble's size, which
/// blocks_plan must match (0: not checked).
void validate(const RolloutOptions& o, std::size_t agents = 0);

namespace detail {
/// RolloutOptions::inject_failures: true (and one taken) when this run is to fail.
bool take_injected_failure(const RolloutOptions& o);
}  // namespace detail

}  // namespace gmapp::exec
