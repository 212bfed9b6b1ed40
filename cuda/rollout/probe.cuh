// Probes of the rollout kernel's step loop: what a kernel instantiation records besides the
// rollouts. The loop calls a probe's hooks at fixed points; the library's probes (NoProbe, and
// LoopClock for the tuner) do nothing else, so the plain kernel is the loop alone. The phase
// profile and its ablations (cuda/rollout/profile.cu) are a probe of the tools'.
#pragma once

#include <cuda_runtime.h>

namespace gmapp::exec::detail {

/// The parts of a step a profile may leave out to time what they cost (the rollouts are then
/// wrong by design): RolloutProfiler's ablation mask, bit for bit.
enum class StepPart : unsigned {
  spheres = 1,  ///< the sphere work (list loop or grid walk)
  exchange = 2,  ///< the cluster exchange: each block integrates its own partial
  stores = 4,  ///< the per-step sample stores
  rebuilds = 8,  ///< list rebuilds after the first step
  step = 16,  ///< the integration: the state stays the start
};
/// The SM's cycle counter and the global nanosecond timer in device code (0 in the host pass,
/// which parses the probes' bodies too).
__device__ inline long long sm_clock() {
#if defined(__CUDA_ARCH__)
  return clock64();
#else
  return 0;
#endif
}
__device__ inline unsigned long long global_ns() {
#if defined(__CUDA_ARCH__)
  unsigned long long t;
  asm volatile("mov.u64 %0, %%globaltimer;" : "=l"(t));
  return t;
#else
  return 0;
#endif
}

/// Points of a step, in order.
enum class StepMark { begin, spheres, reduced, attractor, summed, end };

/// Records nothing: the production kernel.
struct NoProbe {
  struct Args {};
  __device__ explicit NoProbe(const Args&, int /*agent*/, bool /*leader*/) {}
  __device__ static constexpr bool keeps(StepPart) { return true; }
  __device__ void loop_begin() {}
  __device__ void mark(StepMark) {}
  __device__ void gather_begin() {}
  __device__ void gather_end() {}
  __device__ void sphere_work(bool /*walked*/, int /*iters*/) {}
  __device__ void loop_end() {}
  __device__ void tail_begin() {}
  __device__ void tail_end() {}
};

/// Each agent's step loop in SM cycles (its leader thread's clock), for the tuner, which orders
/// the agents by it.
struct LoopClock : NoProbe {
  struct Args {
    unsigned long long* loop_cycles = nullptr;  ///< one an agent, device memory
  };
  __device__ LoopClock(const Args& a, int agent, bool leader)
      : NoProbe(NoProbe::Args{}, agent, leader), out_(a.loop_cycles + agent), leader_(leader) {}
  __device__ void loop_begin() {
    if (leader_) c0_ = sm_clock();
  }
  __device__ void loop_end() {
    if (leader_) *out_ = static_cast<unsigned long long>(sm_clock() - c0_);
  }

 private:
  unsigned long long* out_;
  bool leader_;
  long long c0_ = 0;
};

}  // namespace gmapp::exec::detail
