// What the rollout engine asks of a profiler (profiler.hpp makes one; cuda/rollout/profile.cu).
#pragma once

#include <string>
#include <vector>

#include "launch.cuh"
#include "profiler.hpp"

namespace gmapp::exec::detail {

/// What a profile's report names: the launches' shape and the agents.
struct ProfileContext {
  const std::vector<int>& plan;  ///< blocks an agent
  int threads = 0;
  int clusters[3] = {0, 0, 0};  ///< clusters of 16, 8 and 4 blocks resident at once
  float kernel_ms = 0.0f;  ///< the cycle's launches, by events
  int steps = 0;
  const std::vector<RolloutAgent>& agents;
};

class RolloutProfiler {
 public:
  virtual ~RolloutProfiler() = default;
  /// The kernels every launch of the engine runs instead of the library's.
  virtual const RolloutKernels& kernels(bool fast_math) const = 0;
  /// The probe argument of the next launches for n agents (its device memory sized and cleared
  /// on `stream`).
  virtual const void* begin(int agents, cudaStream_t stream) = 0;
  /// After the launches since begin() have completed: prints their profile.
  virtual void report(const ProfileContext& c, cudaStream_t stream) = 0;
};

}  // namespace gmapp::exec::detail
