// The perception pipeline on the GPU (perception::Pipeline with device cuda): depth images or clouds
// are uploaded once; one kernel back-projects, transforms, drops invalid points, crops, self-filters
// and computes each point's voxel key; the voxels are then counted in a dense grid over the
// points' index box (or radix-sorted and run-length encoded where that box is too large), filtered
// by min_points and persistence and turned into spheres, all on the device; only the counts and the
// resulting spheres come back. The per-point arithmetic is src/perception/stages.hpp, shared with
// the CPU pipeline; this file is compiled without FMA contraction, as the host code is, so both
// give the same voxels bit for bit.
#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_run_length_encode.cuh>
#include <cub/device/device_scan.cuh>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "common.cuh"
#include "cuda_perception.hpp"

namespace gmapp::perception::detail {

namespace {

using exec::detail::DeviceBuffer;
using exec::detail::PinnedBuffer;
using exec::detail::cuda_check;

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
  std::uint64_t* keys;               ///< out: one voxel key a surviving point (voxel_key order)
  unsigned long long* counters;      ///< kCounters
  int* box;                          ///< lo x, y, z (atomicMin), hi x, y, z (atomicMax)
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
          static_cast<std::uint64_t>(key_axis(key, kVoxelKeyBits) - b.lo[1])) * b.nz +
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
  for (std::uint32_t i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x)
    out[i] = compact(b, keys[i]);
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
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n; j += std::uint64_t(gridDim.x) * blockDim.x) {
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
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n; j += std::uint64_t(gridDim.x) * blockDim.x) {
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
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < bound; j += std::uint64_t(gridDim.x) * blockDim.x) {
    bool keep = j < n;
    if (keep) {
      const std::uint64_t k = cur[j];
      for (int f = 0; f < h->frames && keep; ++f) {
        std::uint32_t lo = 0, hi = h->size[f];  // first element >= k
        const std::uint64_t* a = h->keys[f];
        while (lo < hi) {
          const std::uint32_t mid = (lo + hi) >> 1;
          if (a[mid] < k) lo = mid + 1; else hi = mid;
        }
        keep = lo < h->size[f] && a[lo] == k;
      }
    }
    flags[j] = keep;
  }
}
__global__ void scatter_flagged(const std::uint32_t* flags, const std::uint32_t* pos, std::uint64_t n, const std::uint64_t* in,
                                std::uint64_t* out, std::uint32_t* count) {
  for (std::uint64_t j = blockIdx.x * std::uint64_t(blockDim.x) + threadIdx.x; j < n; j += std::uint64_t(gridDim.x) * blockDim.x) {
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

using Clock = std::chrono::steady_clock;

class Perception final : public CudaPerception {
 public:
  Perception() {
    GMAPP_CUDA(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    for (auto& e : ev_) GMAPP_CUDA(cudaEventCreate(&e));
    int dev = 0;
    GMAPP_CUDA(cudaGetDevice(&dev));
    GMAPP_CUDA(cudaDeviceGetAttribute(&sms_, cudaDevAttrMultiProcessorCount, dev));
    counters_d_.reserve(kCounters + 2);
    box_d_.reserve(6);
    small_h_.reserve(16);
    counts_out_d_.reserve(2);
    history_d_.reserve(1);
  }
  ~Perception() override {
    cudaStreamSynchronize(stream_);
    for (auto& e : ev_) cudaEventDestroy(e);
    cudaStreamDestroy(stream_);
  }

  void set_self_grid(const stages::SelfGrid& g, std::size_t cells, std::size_t ids, std::size_t spheres) override {
    self_ = g;
    upload(self_start_, g.start, cells + 1);
    upload(self_ids_, g.ids, std::max<std::size_t>(ids, 1));
    upload(self_sx_, g.sx, spheres);
    upload(self_sy_, g.sy, spheres);
    upload(self_sz_, g.sz, spheres);
    upload(self_r2_, g.r2, spheres);
    self_.start = self_start_.p;
    self_.ids = self_ids_.p;
    self_.sx = self_sx_.p;
    self_.sy = self_sy_.p;
    self_.sz = self_sz_.p;
    self_.r2 = self_r2_.p;
    has_self_ = true;
  }
  void clear_self_grid() override { has_self_ = false; }
  void reset() override { history_.clear(); }

  void run(const std::vector<CudaFrame>& frames, const PipelineSettings& s, PipelineResult& out,
           std::vector<std::uint64_t>& keys_out) override {
    if (s.persistence > 65)
      throw Error("perception (cuda): persistence over more than 65 frames is not supported on the GPU (got " +
                  std::to_string(s.persistence) + ")");
    if (frames.size() > static_cast<std::size_t>(kMaxFrames))
      throw Error("perception (cuda): at most " + std::to_string(kMaxFrames) + " sensors a fused frame (got " +
                  std::to_string(frames.size()) + ")");
    PipelineCounts& c = out.counts;
    PipelineTimings& tm = out.timings;
    // --- upload: the host arrays through pinned staging -----------------------------------------
    const auto t0 = Clock::now();
    std::size_t bytes = 0, points = 0;
    for (const CudaFrame& f : frames) {
      bytes += f.depth ? f.n * sizeof(std::uint16_t) : 3 * f.n * sizeof(float);
      points += f.n;
    }
    if (points >= (std::size_t{1} << 32)) throw Error("perception (cuda): more than 2^32 points in one fused frame");
    c.points_in = points;
    const std::size_t slots = bytes / 16 + frames.size() + 1;  // each frame starts 16-byte aligned
    stage_h_.reserve(slots);
    input_d_.reserve(slots);
    keys_d_.reserve(std::max<std::size_t>(points, 1));
    PointArgs A{};
    char* hp = reinterpret_cast<char*>(stage_h_.p);
    char* dp = reinterpret_cast<char*>(input_d_.p);
    std::size_t off = 0;
    std::uint32_t max_n = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const CudaFrame& f = frames[i];
      DevFrame& d = A.f[i];
      d.n = f.n;
      d.width = f.width;
      d.camera = f.camera;
      d.transform = f.transform;
      max_n = std::max(max_n, f.n);
      if (f.depth) {
        std::memcpy(hp + off, f.depth, f.n * sizeof(std::uint16_t));
        d.depth = reinterpret_cast<const std::uint16_t*>(dp + off);
        off += f.n * sizeof(std::uint16_t);
      } else {
        const float* src[3] = {f.x, f.y, f.z};
        const float** dst[3] = {&d.x, &d.y, &d.z};
        for (int a = 0; a < 3; ++a) {
          std::memcpy(hp + off, src[a], f.n * sizeof(float));
          *dst[a] = reinterpret_cast<const float*>(dp + off);
          off += f.n * sizeof(float);
        }
      }
      off = (off + 15) & ~std::size_t{15};
    }
    const double staging_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    GMAPP_CUDA(cudaEventRecord(ev_[0], stream_));
    if (off) GMAPP_CUDA(cudaMemcpyAsync(dp, hp, off, cudaMemcpyHostToDevice, stream_));
    A.crop = {s.crop[0], s.crop[1], s.crop[2], s.crop[3], s.crop[4], s.crop[5]};
    A.has_self = has_self_ ? 1 : 0;
    if (has_self_) A.self = self_;
    A.voxel = s.voxel;
    A.keys = keys_d_.p;
    A.counters = counters_d_.p;
    A.box = box_d_.p;
    GMAPP_CUDA(cudaMemsetAsync(counters_d_.p, 0, (kCounters + 2) * sizeof(unsigned long long), stream_));
    const int box_init[6] = {0x7fffffff, 0x7fffffff, 0x7fffffff, -0x7fffffff - 1, -0x7fffffff - 1, -0x7fffffff - 1};
    std::memcpy(small_h_.p + 8, box_init, sizeof box_init);
    GMAPP_CUDA(cudaMemcpyAsync(box_d_.p, small_h_.p + 8, sizeof box_init, cudaMemcpyHostToDevice, stream_));
    if (!frames.empty() && max_n > 0) {
      const unsigned bx = std::max(1u, std::min((max_n + kThreads * 4 - 1) / (kThreads * 4), static_cast<unsigned>(sms_) * 8));
      points_kernel<<<dim3(bx, static_cast<unsigned>(frames.size())), kThreads, 0, stream_>>>(A);
      GMAPP_CUDA_LAUNCHED("perception points_kernel");
    }
    GMAPP_CUDA(cudaEventRecord(ev_[1], stream_));
    // The survivors' count and index box decide how to count the voxels.
    unsigned long long* ch = reinterpret_cast<unsigned long long*>(small_h_.p);
    GMAPP_CUDA(cudaMemcpyAsync(ch, counters_d_.p, kCounters * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
    GMAPP_CUDA(cudaMemcpyAsync(small_h_.p + 8, box_d_.p, 6 * sizeof(int), cudaMemcpyDeviceToHost, stream_));
    GMAPP_CUDA(cudaStreamSynchronize(stream_));
    c.invalid = ch[kInvalid];
    c.cropped = ch[kCropped];
    c.self_filtered = ch[kSelf];
    const auto n = static_cast<std::uint32_t>(ch[kValid]);
    int hbox[6];
    std::memcpy(hbox, small_h_.p + 8, sizeof hbox);

    // --- voxelize -------------------------------------------------------------------------------
    const std::size_t need = static_cast<std::size_t>(s.persistence) - 1;
    std::uint32_t n_cur = 0, n_out = 0;
    std::uint64_t voxels = 0, below = 0;
    float ms[4] = {0, 0, 0, 0};
    if (n > 0) {
      Box b{};
      for (int a = 0; a < 3; ++a) b.lo[a] = hbox[a];
      const std::uint64_t nx = static_cast<std::uint64_t>(hbox[3] - hbox[0]) + 1;
      b.ny = static_cast<std::uint64_t>(hbox[4] - hbox[1]) + 1;
      b.nz = static_cast<std::uint64_t>(hbox[5] - hbox[2]) + 1;
      const std::uint64_t cells = nx * b.ny * b.nz;  // < 2^63: 21 bits an axis
      const bool dense = cells <= kDenseMaxCells && cells <= 64 * std::uint64_t{n} + (std::uint64_t{1} << 20);
      const unsigned grid = static_cast<unsigned>(sms_) * 8;
      std::uint64_t entries;  // dense: cells; sort: n (runs <= n)
      const int* n_runs = nullptr;
      const std::uint64_t* uniq = nullptr;
      if (dense) {
        entries = cells;
        counts_d_.reserve(cells);
        GMAPP_CUDA(cudaMemsetAsync(counts_d_.p, 0, cells * sizeof(std::uint32_t), stream_));
        count_dense<<<grid, kThreads, 0, stream_>>>(keys_d_.p, n, b, counts_d_.p);
        GMAPP_CUDA_LAUNCHED("perception count_dense");
      } else {
        entries = n;
        int bits = 0;
        while (bits < 64 && (std::uint64_t{1} << bits) < cells) ++bits;
        ckeys_d_.reserve(n);
        sorted_d_.reserve(n);
        uniq_d_.reserve(n);
        counts_d_.reserve(n);
        runs_d_.reserve(1);
        compact_keys<<<grid, kThreads, 0, stream_>>>(keys_d_.p, n, b, ckeys_d_.p);
        GMAPP_CUDA_LAUNCHED("perception compact_keys");
        std::size_t tb = 0;
        GMAPP_CUDA(cub::DeviceRadixSort::SortKeys(nullptr, tb, ckeys_d_.p, sorted_d_.p, static_cast<int>(n), 0, bits, stream_));
        temp_d_.reserve(tb);
        GMAPP_CUDA(cub::DeviceRadixSort::SortKeys(temp_d_.p, tb, ckeys_d_.p, sorted_d_.p, static_cast<int>(n), 0, bits, stream_));
        tb = 0;
        GMAPP_CUDA(cub::DeviceRunLengthEncode::Encode(nullptr, tb, sorted_d_.p, uniq_d_.p, counts_d_.p, runs_d_.p,
                                                      static_cast<int>(n), stream_));
        temp_d_.reserve(tb);
        GMAPP_CUDA(cub::DeviceRunLengthEncode::Encode(temp_d_.p, tb, sorted_d_.p, uniq_d_.p, counts_d_.p, runs_d_.p,
                                                      static_cast<int>(n), stream_));
        n_runs = runs_d_.p;
        uniq = uniq_d_.p;
      }
      GMAPP_CUDA(cudaEventRecord(ev_[2], stream_));
      // --- filter: min_points, then persistence ------------------------------------------------
      flags_d_.reserve(entries);
      pos_d_.reserve(entries);
      cur_d_.reserve(entries);
      unsigned long long* stats = counters_d_.p + kCounters;
      classify<<<grid, kThreads, 0, stream_>>>(counts_d_.p, entries, n_runs, static_cast<std::uint32_t>(s.min_points), flags_d_.p, stats);
      GMAPP_CUDA_LAUNCHED("perception classify");
      scan(flags_d_.p, pos_d_.p, entries);
      scatter_keys<<<grid, kThreads, 0, stream_>>>(flags_d_.p, pos_d_.p, entries, uniq, b, cur_d_.p, counts_out_d_.p);
      GMAPP_CUDA_LAUNCHED("perception scatter_keys");
      const std::uint64_t* out_keys = cur_d_.p;
      const std::uint32_t* n_out_d = counts_out_d_.p;
      bool none = false;
      if (need > 0 && history_.size() < need) {
        none = true;  // too few earlier frames: nothing is persistent yet
      } else if (need > 0) {
        hist_h_.reserve(1);
        History& h = *hist_h_.p;
        h.frames = static_cast<int>(std::min<std::size_t>(history_.size(), 64));
        for (int f = 0; f < h.frames; ++f) {
          h.keys[f] = history_[static_cast<std::size_t>(f)]->keys.p;
          h.size[f] = history_[static_cast<std::size_t>(f)]->n;
        }
        GMAPP_CUDA(cudaMemcpyAsync(history_d_.p, hist_h_.p, sizeof(History), cudaMemcpyHostToDevice, stream_));
        flags2_d_.reserve(entries);
        pos2_d_.reserve(entries);
        out_d_.reserve(entries);
        persistent<<<grid, kThreads, 0, stream_>>>(cur_d_.p, counts_out_d_.p, entries, history_d_.p, flags2_d_.p);
        GMAPP_CUDA_LAUNCHED("perception persistent");
        scan(flags2_d_.p, pos2_d_.p, entries);
        scatter_flagged<<<grid, kThreads, 0, stream_>>>(flags2_d_.p, pos2_d_.p, entries, cur_d_.p, out_d_.p, counts_out_d_.p + 1);
        GMAPP_CUDA_LAUNCHED("perception scatter_flagged");
        out_keys = out_d_.p;
        n_out_d = counts_out_d_.p + 1;
      }
      GMAPP_CUDA(cudaEventRecord(ev_[3], stream_));
      // --- spheres (stay on the device; a copy comes back for the host world) -------------------
      spheres_d_.reserve(entries);
      if (!none) {
        spheres_kernel<<<grid, kThreads, 0, stream_>>>(out_keys, n_out_d, entries, s.voxel, spheres_d_.p);
        GMAPP_CUDA_LAUNCHED("perception spheres");
      }
      GMAPP_CUDA(cudaMemcpyAsync(ch, stats, 2 * sizeof(unsigned long long), cudaMemcpyDeviceToHost, stream_));
      GMAPP_CUDA(cudaMemcpyAsync(small_h_.p + 8, counts_out_d_.p, 2 * sizeof(std::uint32_t), cudaMemcpyDeviceToHost, stream_));
      GMAPP_CUDA(cudaStreamSynchronize(stream_));
      voxels = ch[0];
      below = ch[1];
      std::uint32_t nn[2];
      std::memcpy(nn, small_h_.p + 8, sizeof nn);
      n_cur = nn[0];
      n_out = none ? 0u : (need > 0 ? nn[1] : nn[0]);
      keys_h_.reserve(std::max<std::uint32_t>(n_out, 1));
      spheres_h_.reserve(std::max<std::uint32_t>(n_out, 1));
      if (n_out && s.host_world) {
        GMAPP_CUDA(cudaMemcpyAsync(keys_h_.p, out_keys, n_out * sizeof(std::uint64_t), cudaMemcpyDeviceToHost, stream_));
        GMAPP_CUDA(cudaMemcpyAsync(spheres_h_.p, spheres_d_.p, n_out * sizeof(float4), cudaMemcpyDeviceToHost, stream_));
      }
      if (need > 0) {  // this frame's voxels with enough points join the history
        auto slot = history_.size() >= need && !history_.empty() ? std::move(history_.front()) : std::make_unique<Slot>();
        if (history_.size() >= need && !history_.empty()) history_.pop_front();
        slot->keys.reserve(std::max<std::uint32_t>(n_cur, 1));
        if (n_cur) GMAPP_CUDA(cudaMemcpyAsync(slot->keys.p, cur_d_.p, n_cur * sizeof(std::uint64_t), cudaMemcpyDeviceToDevice, stream_));
        slot->n = n_cur;
        history_.push_back(std::move(slot));
      }
      GMAPP_CUDA(cudaEventRecord(ev_[4], stream_));
      GMAPP_CUDA(cudaStreamSynchronize(stream_));
      GMAPP_CUDA(cudaEventElapsedTime(&ms[0], ev_[0], ev_[1]));
      GMAPP_CUDA(cudaEventElapsedTime(&ms[1], ev_[1], ev_[2]));
      GMAPP_CUDA(cudaEventElapsedTime(&ms[2], ev_[2], ev_[3]));
      GMAPP_CUDA(cudaEventElapsedTime(&ms[3], ev_[3], ev_[4]));
    } else {
      GMAPP_CUDA(cudaEventElapsedTime(&ms[0], ev_[0], ev_[1]));
      if (need > 0) {  // an empty frame: nothing persists through it
        auto slot = history_.size() >= need && !history_.empty() ? std::move(history_.front()) : std::make_unique<Slot>();
        if (history_.size() >= need && !history_.empty()) history_.pop_front();
        slot->n = 0;
        history_.push_back(std::move(slot));
      }
    }
    c.voxels = voxels;
    c.below_min_points = below;
    c.not_persistent = n_cur - n_out;
    c.spheres = n_out;
    tm.transform = staging_ms + ms[0];
    tm.crop = 0;
    tm.self_filter = 0;
    tm.voxelize = ms[1];
    tm.filter = ms[2];
    tm.spheres = ms[3];
    // --- the planner's world, built where the spheres are -----------------------------------------
    tm.device_world = 0;
    if (s.device_world) {
      const auto tw = Clock::now();
      world::DeviceSnapshot& d = device_snapshot_for(out);
      world::SnapshotOptions opt;
      opt.cell_size = s.device_cell;
      d.impl().build(spheres_d_.p, n_out, opt, stream_);
      GMAPP_CUDA(cudaStreamSynchronize(stream_));
      tm.device_world = std::chrono::duration<double, std::milli>(Clock::now() - tw).count();
    }
    if (!s.host_world) {
      out.world = world::SphereWorld{};
      keys_out.clear();
      return;
    }
    // The result's own arrays, reused when the caller passes the same result again (as the CPU
    // pipeline does: no fresh memory to fault in once warm).
    std::vector<float> sx, sy, sz, sr;
    out.world.release(sx, sy, sz, sr);
    sx.resize(n_out);
    sy.resize(n_out);
    sz.resize(n_out);
    sr.resize(n_out);
    for (std::uint32_t j = 0; j < n_out; ++j) {
      const float4 q = spheres_h_.p[j];
      sx[j] = q.x;
      sy[j] = q.y;
      sz[j] = q.z;
      sr[j] = q.w;
    }
    out.world = world::SphereWorld(std::move(sx), std::move(sy), std::move(sz), std::move(sr));
    keys_out.assign(keys_h_.p, keys_h_.p + n_out);
  }

 private:
  template <class T>
  void upload(DeviceBuffer<T>& d, const T* h, std::size_t n) {
    d.reserve(std::max<std::size_t>(n, 1));
    if (n) GMAPP_CUDA(cudaMemcpy(d.p, h, n * sizeof(T), cudaMemcpyHostToDevice));
  }
  void scan(const std::uint32_t* in, std::uint32_t* out, std::uint64_t n) {
    std::size_t tb = 0;
    GMAPP_CUDA(cub::DeviceScan::ExclusiveSum(nullptr, tb, in, out, static_cast<std::int64_t>(n), stream_));
    temp_d_.reserve(tb);
    GMAPP_CUDA(cub::DeviceScan::ExclusiveSum(temp_d_.p, tb, in, out, static_cast<std::int64_t>(n), stream_));
  }

  // A device snapshot nobody but this pipeline (and the result being refilled) holds, else a new
  // one: the planner may still hold the previous frame's, and a pooled one is refilled in place.
  world::DeviceSnapshot& device_snapshot_for(PipelineResult& out) {
    for (auto& e : pool_) {
      const long users = e.use_count() - (out.device_world.get() == e.get() ? 1 : 0);
      if (users == 1) {
        out.device_world = e;
        return *e;
      }
    }
    auto e = std::make_shared<world::DeviceSnapshot>(std::make_unique<world::DeviceSnapshot::Impl>());
    if (pool_.size() < 4) pool_.push_back(e);
    out.device_world = e;
    return *e;
  }

  std::vector<std::shared_ptr<world::DeviceSnapshot>> pool_;
  struct Slot {
    DeviceBuffer<std::uint64_t> keys;
    std::uint32_t n = 0;
  };
  cudaStream_t stream_ = nullptr;
  cudaEvent_t ev_[5] = {};
  int sms_ = 1;
  stages::SelfGrid self_{};
  bool has_self_ = false;
  DeviceBuffer<std::uint32_t> self_start_, self_ids_;
  DeviceBuffer<float> self_sx_, self_sy_, self_sz_, self_r2_;
  PinnedBuffer<float4> stage_h_;
  DeviceBuffer<float4> input_d_;
  DeviceBuffer<std::uint64_t> keys_d_, ckeys_d_, sorted_d_, uniq_d_, cur_d_, out_d_;
  DeviceBuffer<std::uint32_t> counts_d_, flags_d_, pos_d_, flags2_d_, pos2_d_, counts_out_d_;
  DeviceBuffer<int> runs_d_, box_d_;
  DeviceBuffer<unsigned long long> counters_d_;
  DeviceBuffer<unsigned char> temp_d_;
  DeviceBuffer<float4> spheres_d_;
  DeviceBuffer<History> history_d_;
  PinnedBuffer<History> hist_h_;
  PinnedBuffer<unsigned long long> small_h_;
  PinnedBuffer<std::uint64_t> keys_h_;
  PinnedBuffer<float4> spheres_h_;
  std::deque<std::unique_ptr<Slot>> history_;
};

}  // namespace

std::unique_ptr<CudaPerception> make_cuda_perception() { return std::make_unique<Perception>(); }

}  // namespace gmapp::perception::detail
