// The library's rollout kernels as compiled with IEEE division and square root and without FMA
// contraction (CMakeLists.txt: --fmad=false), so that they round like the host code and their
// rollouts agree with the CPU planner's bit for bit step by step.
#include "kernels.cuh"

namespace gmapp::exec::detail {

const RolloutKernels& rollout_kernels_ieee(bool timed) {
  static const RolloutKernels plain = KernelsOf<NoProbe>::table(), clocked = KernelsOf<LoopClock>::table();
  return timed ? clocked : plain;
}

const RolloutKernels& rollout_kernels(bool fast_math, bool timed) {
  return fast_math ? rollout_kernels_fast(timed) : rollout_kernels_ieee(timed);
}

}  // namespace gmapp::exec::detail
