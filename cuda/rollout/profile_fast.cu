// The phase profile's kernels as compiled with fast math, beside the library's kernels_fast.cu.
#include "kernels.cuh"
#include "phase_profile.cuh"

namespace gmapp::exec::detail {

const RolloutKernels& profile_kernels_fast() {
  static const RolloutKernels k = KernelsOf<PhaseProfile>::table();
  return k;
}

}  // namespace gmapp::exec::detail
