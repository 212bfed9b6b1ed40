// The rollout kernel compiled with FMA contraction (nvcc's default), for GMAPP_CUDA_FMA=1: the
// same source as cuda/rollout.cu, which is compiled without it (--fmad=false, so that the
// integration rounds like the host code). Measured side by side by scripts/gpu-check exchange; the
// rollouts are checked against the CPU planner's under it there too.
#define GMAPP_ROLLOUT_FMA 1
#include "rollout.cu"
