// A fixed pairwise tree over float4 partials (forces summed, clearances min'd), shared by the
// rollout kernel (cuda/rollout.cu) and the step-synchronisation benchmark
// (benchmarks/bench_step_sync.cu), which measures the kernel's own reduction.
#pragma once

namespace gmapp::exec::detail {

/// v[0] += v[1] + ... + v[N - 1] (forces summed, clearances min'd) by a fixed pairwise tree in
/// registers: level o adds v[r + o] into v[r]; the levels at or above `live` are left out (their
/// slots hold zeros). The order is fixed, so every block that sums the same values gets the same bits.
template <int N>
__device__ __forceinline__ float4 tree_sum(float4 (&v)[N], unsigned live = N) {
#pragma unroll
  for (int o = 1; o < N; o <<= 1) {
    if (static_cast<unsigned>(o) < live) {
#pragma unroll
      for (int r = 0; r + o < N; r += 2 * o) {
        v[r].x += v[r + o].x;
        v[r].y += v[r + o].y;
        v[r].z += v[r + o].z;
        v[r].w = fminf(v[r].w, v[r + o].w);
      }
    }
  }
  return v[0];
}

}  // namespace gmapp::exec::detail
