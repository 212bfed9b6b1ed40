// The perception pipeline's kernels (cuda/perception.cu launches them): the point kernel that
// back-projects, transforms, drops invalid points, crops, self-filters and computes each surviving
// point's voxel key; the dense count or the compact keys for CUB's radix sort; min_points,
// persistence and the sphere centres. The per-point arithmetic is src/perception/stages.hpp, shared
// with the CPU pipeline. Private to cuda/perception.cu, its one includer (compiled there without
// FMA contraction).
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "gmapp/perception/pipeline.hpp"
#include "stages.hpp"

namespace gmapp::perception::detail::kernels {

constexpr int kMaxFrames = 16;
constexpr int kThreads = 256;
constexpr std::uint64_t kDenseMaxCells = std::uint64_t{1} << 25;  // 128 MB of counts

struct DevFrame {
  const float *x, *y, *z;
  const std::uint16_t* depth;
  std::uint32_t n, width;
  stages::Camera camera;
  stages::Transform transform;
};

// Counters the point kernel accumulates.
enum Counter { kInvalid = 0, kCropped = 1, kSelf = 2, kValid = 3, kCounters = 4 };

struct PointArgs {
  DevFrame f[kMaxFrames];
  stages::Crop crop;
  stages::SelfGrid self;  ///< device pointers; used when has_self
  int has_self;
  float voxel;
  std::uint64_t* keys;  ///< out: one voxel key a surviving point (voxel_key order)
  unsigned long long* counters;  ///< kCounters
  int* box;  ///< lo x, y, z (atomicMin), hi x, y, z (atomicMax)
};

__device__ __forceinline__ std::uint64_t full_key(std::int32_t ix, std::int32_t iy, std::int32_t iz) {
  const auto u = [](std::int32_t i) { return static_cast<std::uint64_t>(i + kVoxelIndexBias); };
  return (u(ix) << (2 * kVoxelKeyBits)) | (u(iy) << kVoxelKeyBits) | u(iz);
}
__device__ __forceinline__ std::int32_t key_axis(std::uint64_t key, int shift) {
  return static_cast<std::int32_t>((key >> shift) & ((std::uint64_t{1} << kVoxelKeyBits) - 1)) - kVoxelIndexBias;
}

// blockIdx.y = frame. Each pass of the block takes kThreads consecutive points; the survivors of a
// pass are appended with one global atomic a block.
__global__ void __launch_bounds__(kThreads) points_kernel(PointArgs A) {
  __shared__ unsigned warp_count[kThreads / 32], warp_offset[kThreads / 32];
  __shared__ unsigned long long block_base;
  __shared__ unsigned long long counts[kCounters];
  __shared__ int box[6];
  if (threadIdx.x < kCounters) counts[threadIdx.x] = 0;
  if (threadIdx.x < 6) box[threadIdx.x] = threadIdx.x < 3 ? 0x7fffffff : -0x7fffffff - 1;
  __syncthreads();
  const DevFrame& F = A.f[blockIdx.y];
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5;
  unsigned long long invalid = 0, cropped = 0, self = 0;
  std::int32_t lo[3] = {0x7fffffff, 0x7fffffff, 0x7fffffff}, hi[3] = {-0x7fffffff - 1, -0x7fffffff - 1, -0x7fffffff - 1};
  for (std::uint32_t base = blockIdx.x * kThreads; base < F.n; base += gridDim.x * kThreads) {
    const std::uint32_t i = base + threadIdx.x;
    bool valid = false;
    std::uint64_t key = 0;
    if (i < F.n) {
      float x, y, z;
      bool measured = true;
      if (F.depth) {
        const std::uint16_t raw = F.depth[i];
        measured = raw != 0;
        if (measured) stages::back_project(F.camera, raw, i % F.width, i / F.width, x, y, z);
      } else {
        x = F.x[i];
        y = F.y[i];
        z = F.z[i];
      }
      float X = 0, Y = 0, Z = 0;
      if (measured) stages::apply(F.transform, x, y, z, X, Y, Z);
      if (!measured || !stages::finite3(X, Y, Z)) {
        ++invalid;
      } else if (!stages::in_crop(A.crop, X, Y, Z)) {
        ++cropped;
      } else if (A.has_self && stages::inside_robot(A.self, X, Y, Z)) {
        ++self;
      } else {
        const std::int32_t ix = stages::voxel_floor(X / A.voxel), iy = stages::voxel_floor(Y / A.voxel),
                           iz = stages::voxel_floor(Z / A.voxel);
        if (stages::index_in_range(ix) && stages::index_in_range(iy) && stages::index_in_range(iz)) {
          valid = true;
          key = full_key(ix, iy, iz);
          lo[0] = min(lo[0], ix);
          lo[1] = min(lo[1], iy);
          lo[2] = min(lo[2], iz);
          hi[0] = max(hi[0], ix);
          hi[1] = max(hi[1], iy);
          hi[2] = max(hi[2], iz);
        } else {
          ++cropped;  // beyond the key's index range: counted as cropped, as on the CPU
        }
      }
    }
    const unsigned mask = __ballot_sync(0xffffffffu, valid);
    if (lane == 0) warp_count[warp] = __popc(mask);
    __syncthreads();
    if (threadIdx.x == 0) {
      unsigned sum = 0;
      for (int w = 0; w < kThreads / 32; ++w) {
        warp_offset[w] = sum;
        sum += warp_count[w];
      }
      block_base = sum ? atomicAdd(&A.counters[kValid], static_cast<unsigned long long>(sum)) : 0ull;
    }
    __syncthreads();
    if (valid) A.keys[block_base + warp_offset[warp] + __popc(mask & ((1u << lane) - 1u))] = key;
    __syncthreads();  // warp_count, warp_offset and block_base are reused
  }
  for (int a = 0; a < 3; ++a) {
    atomicMin(&box[a], lo[a]);
    atomicMax(&box[3 + a], hi[a]);
  }
  atomicAdd(&counts[kInvalid], invalid);
  atomicAdd(&counts[kCropped], cropped);
  atomicAdd(&counts[kSelf], self);
  __syncthreads();
  if (threadIdx.x < 3) {
    if (counts[threadIdx.x]) atomicAdd(&A.counters[threadIdx.x], counts[threadIdx.x]);
    atomicMin(&A.box[threadIdx.x], box[threadIdx.x]);
    atomicMax(&A.box[3 + threadIdx.x], box[3 + threadIdx.x]);
  }
}

// The index box of the surviving points and the compact, order-preserving cell number within it.
struct Box {
  std::int32_t lo[3];
  std::uint64_t ny, nz;
};
__device__ __forceinline__ std::uint64_t compact(const Box& b, std::uint64_t key) {
  return (static_cast<std::uint64_t>(key_axis(key, 2 * kVoxelKeyBits) - b.lo[0]) * b.ny +
          static_cast<std::uint64_t>(key_axis(key, kVoxelKeyBits) - b.lo[1])) *
             b.nz +
         static_cast<std::uint64_t>(key_axis(key, 0) - b.lo[2]);
}
__device__ __forceinline__ std::uint64_t expand(const Box& b, std::uint64_t c) {
  const std::uint64_t z = c % b.nz, yx = c / b.nz, y = yx % b.ny, x = yx / b.ny;
  return full_key(static_cast<std::int32_t>(x) + b.lo[0], static_cast<std::int32_t>(y) + b.lo[1],
                  static_cast<std::int32_t>(z) + b.lo[2]);
}

__global__ void count_dense(const std::uint64_t* keys, std::uint32_t n, Box b, std::uint32_t* counts) {
  for (std::uint32_t i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x)
    atomicAdd(&counts[compact(b, keys[i])], 1u);
}

__global__ void compact_keys(const std::uint64_t* keys, std::uint32_t n, Box b, std::uint64_t* out) {
  for (std::uint32_t i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) out[i] = compact(b, keys[i]);
}

// Voxel statistics: [0] occupied voxels, [1] of them below min_points.
// flags[j] = 1 where entry j is a voxel with at least min_points points. Dense: entry j is cell j
// with counts[j] points; runs: entry j < *n_runs is run j with counts[j] points.
__global__ void classify(const std::uint32_t* counts, std::uint64_t n, const int* n_runs, std::uint32_t min_points,
                         std::uint32_t* flags, unsigned long long* stats) {
  __shared__ unsigned long long s[2];
  if (threadIdx.x < 2) s[threadIdx.x] = 0;
  __syncthreads();
  const std::uint64_t m = n_runs ? static_cast<std::uint64_t>(*n_runs) : n;
  unsigned long long occ = 0, below = 0;
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n;
       j += std::uint64_t(gridDim.x) * blockDim.x) {
    const std::uint32_t c = j < m ? counts[j] : 0u;
    const bool keep = c >= min_points && c > 0;
    occ += c > 0;
    below += c > 0 && !keep;
    flags[j] = keep;
  }
  atomicAdd(&s[0], occ);
  atomicAdd(&s[1], below);
  __syncthreads();
  if (threadIdx.x < 2 && s[threadIdx.x]) atomicAdd(&stats[threadIdx.x], s[threadIdx.x]);
}

// Scatters the flagged entries to their exclusive-scan positions as full voxel keys (ascending), and
// the number of them to *count. Dense: entry j is cell j; runs: entry j holds compact key uniq[j].
__global__ void scatter_keys(const std::uint32_t* flags, const std::uint32_t* pos, std::uint64_t n, const std::uint64_t* uniq,
                             Box b, std::uint64_t* out, std::uint32_t* count) {
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n;
       j += std::uint64_t(gridDim.x) * blockDim.x) {
    if (flags[j]) out[pos[j]] = expand(b, uniq ? uniq[j] : j);
    if (j == n - 1) *count = pos[j] + flags[j];
  }
}

// Persistence: flags[j] = 1 where cur[j] is in every one of the history's sorted key lists.
struct History {
  const std::uint64_t* keys[64];
  std::uint32_t size[64];
  int frames;
};
__global__ void persistent(const std::uint64_t* cur, const std::uint32_t* n_cur, std::uint64_t bound, const History* h,
                           std::uint32_t* flags) {
  const std::uint32_t n = *n_cur;
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < bound;
       j += std::uint64_t(gridDim.x) * blockDim.x) {
    bool keep = j < n;
    if (keep) {
      const std::uint64_t k = cur[j];
      for (int f = 0; f < h->frames && keep; ++f) {
        std::uint32_t lo = 0, hi = h->size[f];  // first element >= k
        const std::uint64_t* a = h->keys[f];
        while (lo < hi) {
          const std::uint32_t mid = (lo + hi) >> 1;
          if (a[mid] < k)
            lo = mid + 1;
          else
            hi = mid;
        }
        keep = lo < h->size[f] && a[lo] == k;
      }
    }
    flags[j] = keep;
  }
}
__global__ void scatter_flagged(const std::uint32_t* flags, const std::uint32_t* pos, std::uint64_t n, const std::uint64_t* in,
                                std::uint64_t* out, std::uint32_t* count) {
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n;
       j += std::uint64_t(gridDim.x) * blockDim.x) {
    if (flags[j]) out[pos[j]] = in[j];
    if (j == n - 1) *count = pos[j] + flags[j];
  }
}

__global__ void spheres_kernel(const std::uint64_t* keys, const std::uint32_t* n_keys, std::uint64_t bound, double voxel,
                               float4* out) {
  const std::uint32_t n = *n_keys;
  const float r = static_cast<float>(voxel) * 0.5f;
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < bound && j < n;
       j += std::uint64_t(gridDim.x) * blockDim.x) {
    const std::uint64_t k = keys[j];
    out[j] = make_float4(stages::voxel_centre(key_axis(k, 2 * kVoxelKeyBits), voxel),
                         stages::voxel_centre(key_axis(k, kVoxelKeyBits), voxel), stages::voxel_centre(key_axis(k, 0), voxel), r);
  }
}

}  // namespace gmapp::perception::detail::kernels
