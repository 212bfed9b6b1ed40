// The synchronisation floor of one rollout step, without the physics: what the GPU rollout
// kernel's skeleton (cuda/rollout/) costs when no sphere is visited and nothing is integrated.
// 384 threads a block (the kernel's default), 200 dependent steps, cycles a step of the slowest
// block (clock64 around the loop), the best of five launches.
//
//   ./build-gpu/benchmarks/bench_step_sync
//
// Levels (each adds to the one before): V0 two block barriers; V1 each thread's float4 to shared
// memory, warp 0 sums the block's twelve (by the kernel's pairwise tree), the next state handed
// over behind the second barrier;
// V2 warp 0's four warp reductions; V3 a clip-and-translate-like chain (a double square, three
// rotations, a square root); V4 an agent view in every thread (a rsqrt, a sqrt, a division).
// With clusters, the exchange between the blocks of an agent after V2: every block's warp 0 pushes
// its partial to every block (st.async completing on a transaction barrier, as the kernel does;
// the expectation's arrival here is relaxed and comes first), waits (three ways), and sums them;
// or an LL exchange (each float tagged with its step in one 8-byte word, remote plain stores,
// polled). As many clusters as fit at once, up to 11 (the benchmark's agents). The measured
// numbers are in docs/benchmarks.md ("Synchronisation floor of a rollout step"); their V1 row
// comes from a probe that summed the twelve serially, where this file sums by the pairwise tree.
#include <cooperative_groups.h>
#include <cuda/ptx>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "tree_sum.cuh"

namespace {

namespace cg = cooperative_groups;
constexpr int kThreads = 384, kWarps = kThreads / 32, kSteps = 200, kMaxRanks = 16;

#define SYNC_CHECK(x)                                                                \
  do {                                                                               \
    const cudaError_t e_ = (x);                                                      \
    if (e_ != cudaSuccess) {                                                         \
      std::fprintf(stderr, "bench_step_sync: %s: %s\n", #x, cudaGetErrorString(e_)); \
      std::exit(1);                                                                  \
    }                                                                                \
  } while (0)

/// How the blocks of a cluster exchange their partials.
enum Exchange { kNone, kTryWaitCluster, kTryWaitCta, kTestWaitCta, kTagged };

struct Shared {
  float4 part[kThreads];
  float4 next;
  float4 inbox[2][kMaxRanks];
  std::uint64_t full[2];
  unsigned long long tagged[2][kMaxRanks][4];
};

__device__ float warp_sum(float v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xffffffffu, v, o);
  return v;
}
__device__ float warp_min(float v) {
  for (int o = 16; o > 0; o >>= 1) v = fminf(v, __shfl_xor_sync(0xffffffffu, v, o));
  return v;
}

template <int V, Exchange X>
__global__ void __launch_bounds__(kThreads, 1) step_loop(unsigned long long* cycles, float seed) {
  __shared__ Shared sh;
  const int lane = static_cast<int>(threadIdx.x & 31u), warp = static_cast<int>(threadIdx.x >> 5);
  unsigned rank = 0, n = 1;
  cg::cluster_group cl = cg::this_cluster();
  for (int i = static_cast<int>(threadIdx.x); i < 2 * kMaxRanks * 4; i += kThreads) (&sh.tagged[0][0][0])[i] = 0ull;
  if constexpr (X != kNone) {
    rank = cl.block_rank();
    n = cl.num_blocks();
    if (threadIdx.x == 0) {
      cuda::ptx::mbarrier_init(&sh.full[0], 1);
      cuda::ptx::mbarrier_init(&sh.full[1], 1);
      cuda::ptx::fence_mbarrier_init(cuda::ptx::sem_release, cuda::ptx::scope_cluster);
    }
    cl.sync();
  }
  float4 s = make_float4(seed + threadIdx.x * 1e-6f, 0.0f, 0.0f, 1.0f);
  const long long t0 = clock64();
  for (int k = 0; k < kSteps; ++k) {
    const float4 t = make_float4(s.x * 1.0001f, s.y + 1e-7f, s.z, s.w);
    if constexpr (V == 0) {
      __syncthreads();
      if (warp == 0) s.x += 1e-7f;
      __syncthreads();
      continue;
    }
    sh.part[threadIdx.x] = t;
    __syncthreads();
    if (warp == 0) {
      float4 u[kWarps];
#pragma unroll
      for (int w = 0; w < kWarps; ++w) u[w] = sh.part[w * 32 + lane];
      float4 b = gmapp::exec::detail::tree_sum(u);
      if constexpr (V >= 2) b = make_float4(warp_sum(b.x), warp_sum(b.y), warp_sum(b.z), warp_min(b.w));
      if constexpr (X == kTagged) {
        const unsigned long long tag = static_cast<unsigned long long>(k + 1) << 32;
        if (static_cast<unsigned>(lane) < n) {
          unsigned long long* dst = cl.map_shared_rank(&sh.tagged[k & 1][rank][0], static_cast<unsigned>(lane));
          asm volatile("st.relaxed.cluster.shared::cluster.v2.u64 [%0], {%1, %2};" ::"l"(dst), "l"(tag | __float_as_uint(b.x)),
                       "l"(tag | __float_as_uint(b.y))
                       : "memory");
          asm volatile("st.relaxed.cluster.shared::cluster.v2.u64 [%0], {%1, %2};" ::"l"(dst + 2),
                       "l"(tag | __float_as_uint(b.z)), "l"(tag | __float_as_uint(b.w))
                       : "memory");
        }
        float4 a = make_float4(0.0f, 0.0f, 0.0f, 1e30f);
        for (unsigned r = 0; r < n; ++r) {
          const unsigned long long* src = &sh.tagged[k & 1][r][0];
          unsigned long long w0, w1, w2, w3;
          do {
            asm volatile("ld.volatile.shared.v2.u64 {%0, %1}, [%2];" : "=l"(w0), "=l"(w1) : "l"(src) : "memory");
            asm volatile("ld.volatile.shared.v2.u64 {%0, %1}, [%2];" : "=l"(w2), "=l"(w3) : "l"(src + 2) : "memory");
          } while ((w0 >> 32) != (tag >> 32) || (w1 >> 32) != (tag >> 32) || (w2 >> 32) != (tag >> 32) ||
                   (w3 >> 32) != (tag >> 32));
          a.x += __uint_as_float(static_cast<unsigned>(w0));
          a.y += __uint_as_float(static_cast<unsigned>(w1));
          a.z += __uint_as_float(static_cast<unsigned>(w2));
          a.w = fminf(a.w, __uint_as_float(static_cast<unsigned>(w3)));
        }
        b = a;
      } else if constexpr (X != kNone) {
        if (lane == 0)
          (void)cuda::ptx::mbarrier_arrive_expect_tx(cuda::ptx::sem_relaxed, cuda::ptx::scope_cta, cuda::ptx::space_shared,
                                                     &sh.full[k & 1], n * static_cast<unsigned>(sizeof(float4)));
        if (static_cast<unsigned>(lane) < n) {
          const float v[4] = {b.x, b.y, b.z, b.w};
          cuda::ptx::st_async(reinterpret_cast<float*>(cl.map_shared_rank(&sh.inbox[k & 1][rank], static_cast<unsigned>(lane))),
                              v, cl.map_shared_rank(&sh.full[k & 1], static_cast<unsigned>(lane)));
        }
        const unsigned parity = static_cast<unsigned>(k >> 1) & 1u;
        if constexpr (X == kTryWaitCluster) {
          while (
              !cuda::ptx::mbarrier_try_wait_parity(cuda::ptx::sem_acquire, cuda::ptx::scope_cluster, &sh.full[k & 1], parity)) {
          }
        } else if constexpr (X == kTryWaitCta) {
          while (!cuda::ptx::mbarrier_try_wait_parity(cuda::ptx::sem_acquire, cuda::ptx::scope_cta, &sh.full[k & 1], parity)) {
          }
        } else {
          while (!cuda::ptx::mbarrier_test_wait_parity(cuda::ptx::sem_acquire, cuda::ptx::scope_cta, &sh.full[k & 1], parity)) {
          }
        }
        float4 a = make_float4(0.0f, 0.0f, 0.0f, 1e30f);
        for (unsigned r = 0; r < n; ++r) {
          const float4 u = sh.inbox[k & 1][r];
          a.x += u.x;
          a.y += u.y;
          a.z += u.z;
          a.w = fminf(a.w, u.w);
        }
        b = a;
      }
      if constexpr (V >= 3) {
        double fx = b.x, fy = b.y, fz = b.z;
        const double m2 = fx * fx + fy * fy + fz * fz;
        if (m2 > 1e6) {
          const double q = 1e3 / sqrt(m2);
          fx *= q;
          fy *= q;
          fz *= q;
        }
        float x = static_cast<float>(fx), y = static_cast<float>(fy), z = static_cast<float>(fz);
        for (int i = 0; i < 3; ++i) {
          const float nx = 0.9f * x - 0.1f * y + 0.2f * z, ny = 0.1f * x + 0.9f * y - 0.3f * z,
                      nz = 0.3f * x + 0.2f * y + 0.9f * z;
          x = nx;
          y = ny;
          z = nz;
        }
        const float l = sqrtf(x * x + y * y + z * z);
        if (l > 2.0f) {
          x *= 2.0f / l;
          y *= 2.0f / l;
          z *= 2.0f / l;
        }
        b = make_float4(x, y, z, b.w);
      }
      if (lane == 0) sh.next = make_float4(s.x + b.x * 1e-9f, s.y + b.y * 1e-9f, s.z + b.z * 1e-9f, b.w);
    }
    __syncthreads();
    s = sh.next;
    if constexpr (V >= 4) {
      const float l = rsqrtf(s.x * s.x + s.y * s.y + s.z * s.z + 1e-12f);
      s.x *= l;
      s.y /= sqrtf(s.y * s.y + 1.0f);
    }
  }
  const long long t1 = clock64();
  if constexpr (X != kNone) cl.sync();  // no block leaves while another may still push to it
  if (threadIdx.x == 0) cycles[blockIdx.x] = static_cast<unsigned long long>(t1 - t0) + (s.x == 12345.0f ? 1u : 0u);
}

template <int V, Exchange X>
void run(const char* what, int size, int sms) {
  // As many clusters (or single blocks) as can run at once, up to the benchmark's 11 agents.
  int clusters = std::min(11, sms / size);
  cudaLaunchConfig_t cfg = {};
  cfg.blockDim = dim3(kThreads);
  cudaLaunchAttribute attr[1];
  attr[0].id = cudaLaunchAttributeClusterDimension;
  attr[0].val.clusterDim.x = static_cast<unsigned>(size);
  attr[0].val.clusterDim.y = 1;
  attr[0].val.clusterDim.z = 1;
  cfg.attrs = attr;
  cfg.numAttrs = X == kNone ? 0 : 1;
  if (X != kNone && size > 8)
    SYNC_CHECK(cudaFuncSetAttribute(step_loop<V, X>, cudaFuncAttributeNonPortableClusterSizeAllowed, 1));
  if (X != kNone) {
    int fit = 0;
    cfg.gridDim = dim3(static_cast<unsigned>(size));
    SYNC_CHECK(cudaOccupancyMaxActiveClusters(&fit, step_loop<V, X>, &cfg));
    clusters = std::min(clusters, fit);
  }
  if (clusters < 1) {
    std::printf("%-58s clusters of %2d blocks do not fit\n", what, size);
    return;
  }
  const int blocks = clusters * size;
  cfg.gridDim = dim3(static_cast<unsigned>(blocks));
  unsigned long long* d = nullptr;
  SYNC_CHECK(cudaMalloc(&d, sizeof(unsigned long long) * blocks));
  std::vector<unsigned long long> h(static_cast<std::size_t>(blocks));
  cudaEvent_t e0, e1;
  SYNC_CHECK(cudaEventCreate(&e0));
  SYNC_CHECK(cudaEventCreate(&e1));
  unsigned long long best = ~0ull;
  float best_ms = 1e30f;
  for (int rep = 0; rep < 5; ++rep) {
    SYNC_CHECK(cudaEventRecord(e0));
    SYNC_CHECK(cudaLaunchKernelEx(&cfg, step_loop<V, X>, d, 1.0f));
    SYNC_CHECK(cudaEventRecord(e1));
    SYNC_CHECK(cudaEventSynchronize(e1));
    float ms = 0.0f;
    SYNC_CHECK(cudaEventElapsedTime(&ms, e0, e1));
    SYNC_CHECK(cudaMemcpy(h.data(), d, sizeof(unsigned long long) * blocks, cudaMemcpyDeviceToHost));
    unsigned long long slowest = 0;
    for (int i = 0; i < blocks; ++i) slowest = h[i] > slowest ? h[i] : slowest;
    best = slowest < best ? slowest : best;
    best_ms = ms < best_ms ? ms : best_ms;
  }
  std::printf("%-58s %2d x %2d blocks: %7.1f cycles a step, launch %7.1f us\n", what, clusters, size, double(best) / kSteps,
              double(best_ms) * 1e3);
  SYNC_CHECK(cudaEventDestroy(e0));
  SYNC_CHECK(cudaEventDestroy(e1));
  SYNC_CHECK(cudaFree(d));
}

}  // namespace

int main() {
  int devices = 0;
  if (cudaGetDeviceCount(&devices) != cudaSuccess || devices == 0) {
    std::fprintf(stderr, "bench_step_sync: no CUDA device (this benchmark runs on a GPU machine only)\n");
    return 1;
  }
  cudaDeviceProp prop{};
  SYNC_CHECK(cudaGetDeviceProperties(&prop, 0));
  if (prop.major < 9) {
    std::fprintf(stderr, "bench_step_sync: needs sm_90 or later (clusters, st.async); device 0 is sm_%d%d\n", prop.major,
                 prop.minor);
    return 1;
  }
  std::printf("%s, %d SMs; %d threads a block, %d steps\n", prop.name, prop.multiProcessorCount, kThreads, kSteps);
  const int sms = prop.multiProcessorCount;
  run<0, kNone>("V0 two block barriers", 1, sms);
  run<1, kNone>("V1 + shares to shared memory, warp 0 sums 12, hand-over", 1, sms);
  run<2, kNone>("V2 + warp 0's four warp reductions", 1, sms);
  run<3, kNone>("V3 + a clip-and-translate-like chain", 1, sms);
  run<4, kNone>("V4 + an agent view in every thread", 1, sms);
  for (int c : {2, 4, 8, 16}) {
    run<2, kTryWaitCluster>("V2 + exchange, try_wait acquire.cluster", c, sms);
    run<2, kTryWaitCta>("V2 + exchange, try_wait acquire.cta (the kernel's)", c, sms);
    run<2, kTestWaitCta>("V2 + exchange, test_wait spin acquire.cta", c, sms);
    run<2, kTagged>("V2 + LL exchange (tagged words, polled)", c, sms);
    run<4, kTryWaitCluster>("V4 + exchange, try_wait acquire.cluster", c, sms);
    run<4, kTryWaitCta>("V4 + exchange, try_wait acquire.cta (the kernel's)", c, sms);
  }
  return 0;
}
