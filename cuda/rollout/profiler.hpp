// The tools' phase profile of the rollout kernel (cuda/rollout/profile.cu): built into the tools
// that use it (bench_cycle), never into the library. Plain C++: a tool compiled by the host
// compiler makes one and hands it to the planner through exec::RolloutOptions::profiler.
#pragma once

#include <memory>

#include "gmapp/exec/rollout_options.hpp"

namespace gmapp::exec::detail {

/// A profiler whose kernels time each phase of every step of every agent and print a line an
/// agent after each cycle (stderr). `ablate`: a mask of the parts of the step to leave out (1
/// spheres, 2 cluster exchange, 4 sample stores, 8 list rebuilds, 16 integration; StepPart): the
/// rollouts are then wrong by design, the timings say what the parts cost. An Error for a mask
/// above 31.
std::shared_ptr<RolloutProfiler> make_rollout_profiler(unsigned ablate = 0);

}  // namespace gmapp::exec::detail
