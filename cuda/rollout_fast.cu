// The rollout kernel compiled with FMA contraction and nvcc's approximate float division and
// square root (-prec-div=false -prec-sqrt=false, at most 2 ulp), for GMAPP_CUDA_FAST=1: the same
// source as cuda/rollout.cu, which is compiled with IEEE division and square root and without
// contraction, so that it rounds like the host code. Each heuristic's sphere term has up to four
// square roots and four divisions, whose IEEE forms are a reciprocal estimate, Newton steps and a
// slow-path call. Measured side by side and tested against the CPU planner by
// `scripts/gpu-check variants`.
#define GMAPP_ROLLOUT_FAST 1
#include "rollout.cu"
