// The library's rollout kernels as compiled with FMA contraction and nvcc's approximate float
// division and square root (CMakeLists.txt: -prec-div=false -prec-sqrt=false, at most 2 ulp), for
// exec::Policy::fast_math. Each heuristic's sphere term has up to four square roots and four
// divisions, whose IEEE forms are a reciprocal estimate, Newton steps and a slow-path call.
#include "kernels.cuh"

namespace gmapp::exec::detail {

const RolloutKernels& rollout_kernels_fast(bool timed) {
  static const RolloutKernels plain = KernelsOf<NoProbe>::table(), clocked = KernelsOf<LoopClock>::table();
  return timed ? clocked : plain;
}

}  // namespace gmapp::exec::detail
