// Shared by the CUDA translation units: error checks, the device mirror of a world snapshot, and
// the per-block force reductions every kernel is built from. The formulas come from the heuristic
// headers (one source for CPU and GPU); this file only decides which spheres a thread visits.
#pragma once

#include <cub/block/block_scan.cuh>
#include <cuda_runtime.h>

#include <cstdint>
#include <cstring>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/list.hpp"
#include "gmapp/world/device_snapshot.hpp"
#include "gmapp/world/grid_view.hpp"
#include "gmapp/world/snapshot.hpp"
#include "kernels.hpp"

namespace gmapp::exec::detail {

inline void cuda_check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) throw Error(std::string("CUDA: ") + what + ": " + cudaGetErrorString(e));
}
#define GMAPP_CUDA(call) ::gmapp::exec::detail::cuda_check((call), #call)
#define GMAPP_CUDA_LAUNCHED(what) ::gmapp::exec::detail::cuda_check(cudaGetLastError(), what)

/// Device pointers of a world snapshot.
struct DeviceWorldView {
  const float4* s = nullptr;  ///< (x, y, z, r) of the sorted spheres
  const float4* nn = nullptr;  ///< nearest-neighbour offsets (w unused); null without neighbours
  std::uint32_t n = 0;
  float max_radius = 0.0f;
  world::GridView grid;  ///< cell_start is a device pointer
};

/// Where a Buffer's memory lives.
struct DeviceMemory {
  static cudaError_t alloc(void** p, std::size_t n) { return cudaMalloc(p, n); }
  static void release(void* p) { cudaFree(p); }
};
struct PinnedMemory {
  static cudaError_t alloc(void** p, std::size_t n) { return cudaMallocHost(p, n); }
  static void release(void* p) { cudaFreeHost(p); }
};

/// A buffer that only grows (no allocation once it is large enough).
template <class T, class Memory>
struct Buffer {
  T* p = nullptr;
  std::size_t cap = 0;
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  void reserve(std::size_t n) {
    if (n <= cap) return;
    if (p) Memory::release(p);
    p = nullptr;
    cap = 0;
    void* q = nullptr;
    GMAPP_CUDA(Memory::alloc(&q, n * sizeof(T)));
    p = static_cast<T*>(q);
    cap = n;
  }
  ~Buffer() {
    if (p) Memory::release(p);
  }
};
template <class T>
using DeviceBuffer = Buffer<T, DeviceMemory>;
template <class T>
using PinnedBuffer = Buffer<T, PinnedMemory>;

}  // namespace gmapp::exec::detail

namespace gmapp::world {
/// A device snapshot's buffers (grow only: a refilled snapshot allocates nothing once sized) and
/// the scratch of its build. A pooled snapshot (the CUDA perception pipeline's) is refilled only
/// when nobody else holds it; every reader (the rollouts) synchronises its stream before it
/// returns, so a snapshot nobody holds has no queued reader either.
struct DeviceSnapshot::Impl {
  exec::detail::DeviceBuffer<float4> s, nn;
  exec::detail::DeviceBuffer<std::uint32_t> cells, order;
  exec::detail::DeviceWorldView view;
  GridShape shape;
  float max_radius = 0.0f;
  std::uint32_t n = 0;
  bool has_nn = false;
  std::uint64_t id = 0;
  cudaEvent_t ready = nullptr;  ///< recorded after the build, on the stream that built it
  cudaStream_t own_stream = nullptr;  ///< make_device_snapshot's stream (null when built on a caller's)
  // build scratch
  exec::detail::DeviceBuffer<std::uint64_t> keys, keys_alt;
  exec::detail::DeviceBuffer<std::uint32_t> idx, order_alt, fine_order, fine_cells;
  exec::detail::DeviceBuffer<float4> fine_s;
  exec::detail::DeviceBuffer<unsigned char> temp;
  exec::detail::DeviceBuffer<int> bounds;
  exec::detail::PinnedBuffer<int> bounds_h;

  Impl();
  ~Impl();
  /// Builds from n device spheres (x, y, z, r) on stream st; records `ready`. Synchronises st once
  /// (the grid's size, from the spheres' bounds, decides the allocations).
  void build(const float4* in, std::uint32_t n, const SnapshotOptions& opt, cudaStream_t st);

 private:
  void sort_into_grid(const float4* in, std::uint32_t n, const GridShape& g, float4* out, std::uint32_t* order,
                      std::uint32_t* cells, cudaStream_t st);
};

namespace detail {
/// The CUDA files' access to a snapshot's device buffers (DeviceSnapshot befriends it; the public
/// header does not show the buffers).
struct DeviceSnapshotAccess {
  static DeviceSnapshot::Impl& impl(DeviceSnapshot& s) { return *s.impl_; }
  static const DeviceSnapshot::Impl& impl(const DeviceSnapshot& s) { return *s.impl_; }
};
}  // namespace detail
}  // namespace gmapp::world

namespace gmapp::exec::detail {

/// The world on the device, double-buffered: a new snapshot is staged in pinned memory and copied
/// asynchronously on the upload stream into the slot not in use; work on the compute stream waits
/// for that copy through an event. Buffers grow, never shrink: no allocation once sized.
class DeviceWorld {
 public:
  DeviceWorld();
  ~DeviceWorld();
  DeviceWorld(const DeviceWorld&) = delete;
  DeviceWorld& operator=(const DeviceWorld&) = delete;
  /// Uploads snap unless it is already current; `compute` then waits for the copy.
  void set(const world::SnapshotPtr& snap, cudaStream_t compute);
  /// A world already on the device: no copy; `compute` waits for its build.
  void set(const world::DeviceSnapshotPtr& snap, cudaStream_t compute);
  const DeviceWorldView& view() const { return dev_ ? world::detail::DeviceSnapshotAccess::impl(*dev_).view : slots_[cur_].view; }
  bool has_world() const { return snap_ != nullptr || dev_ != nullptr; }
  const world::SnapshotPtr& snapshot() const { return snap_; }

 private:
  struct Slot {
    DeviceBuffer<float4> s, nn;
    DeviceBuffer<std::uint32_t> cells;
    DeviceWorldView view;
  };
  Slot slots_[2];
  int cur_ = 0;
  PinnedBuffer<float4> stage_s_, stage_nn_;
  PinnedBuffer<std::uint32_t> stage_cells_;
  cudaStream_t upload_ = nullptr;
  cudaEvent_t done_ = nullptr;
  world::SnapshotPtr snap_;
  world::DeviceSnapshotPtr dev_;
};

constexpr float kInf = __builtin_huge_valf();

// ---- ordered-float atomics (min clearance) --------------------------------------------------------
__device__ __forceinline__ int float_to_ordered(float f) {
  const int i = __float_as_int(f);
  return i >= 0 ? i : i ^ 0x7FFFFFFF;
}
__host__ __device__ inline float ordered_to_float(int o) {
#if defined(__CUDA_ARCH__)
  return __int_as_float(o >= 0 ? o : o ^ 0x7FFFFFFF);
#else
  const int i = o >= 0 ? o : o ^ 0x7FFFFFFF;
  float f;
  std::memcpy(&f, &i, sizeof f);
  return f;
#endif
}
constexpr int kOrderedInf = 0x7F800000;  // float_to_ordered(+inf)

/// A per-query result accumulated with atomics across blocks.
struct DevicePartial {
  double fx, fy, fz;
  int min_c;  ///< ordered float
  unsigned count;
};

/// What one thread accumulates.
struct ThreadSum {
  Vec3<float> f;
  float min_c = kInf;
  std::uint32_t count = 0;
};

/// A sphere given as float4 (x, y, z, r), without its neighbour offset.
__device__ __forceinline__ SphereView<float> sphere_of(const float4& c) {
  SphereView<float> s;
  s.c = Vec3<float>(c.x, c.y, c.z);
  s.r = c.w;
  return s;
}

/// One sphere given as float4 (x, y, z, r) and its neighbour offset.
template <class H>
__device__ __forceinline__ void visit_sphere4(const AgentView<float>& a, float reach, const float4& c, const float4& d,
                                              ThreadSum& t) {
  SphereView<float> s = sphere_of(c);
  if constexpr (H::kUsesNeighbour) s.nn = Vec3<float>(d.x, d.y, d.z);
  float m = t.min_c;
  accumulate_sphere<H>(a, reach, s, t.f, m, t.count);
  t.min_c = m;
}

/// What the rollout kernel's list keeps beside a sphere: its neighbour offset, or, for a heuristic
/// with a sphere term (has_sphere_term), that term, computed once when the list is gathered.
template <class H>
__device__ __forceinline__ float4 list_extra(const AgentView<float>& a, const DeviceWorldView& w, std::uint32_t i,
                                             const float4& c) {
  static_assert(!(H::kUsesNeighbour && has_sphere_term<H>::value), "the list has one extra slot a sphere");
  if constexpr (has_sphere_term<H>::value) {
    const Vec3<float> v = H::sphere_term(a, sphere_of(c));
    return make_float4(v.x, v.y, v.z, 0.0f);
  } else if constexpr (H::kUsesNeighbour) {
    return __ldg(&w.nn[i]);
  } else {
    return make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  }
}
template <class H>
constexpr bool kListExtra = H::kUsesNeighbour || has_sphere_term<H>::value;

/// True where sphere c is certainly farther than `reach` (>= r_d) from the agent's surface, so that
/// its exact evaluation (accumulate_sphere) adds nothing and leaves the clearance alone: a
/// conservative test on the squared centre distance in float, with the slack of the SIMD loop's
/// pre-filter (1e-4 of the square: far above float's rounding of either side, also with
/// contraction). It spares such a sphere the double-precision clearance, the division and the
/// heuristic. Where the test is false the sphere takes the exact path, so the sums are the same
/// bits as without it.
__device__ __forceinline__ bool beyond_reach(const AgentView<float>& a, float reach, const float4& c) {
  const float dx = a.p.x - c.x, dy = a.p.y - c.y, dz = a.p.z - c.z;
  const float lim = reach + a.r_a + c.w;
  return dx * dx + dy * dy + dz * dz > lim * lim * (1.0f + 1e-4f);
}

/// A sphere of the rollout kernel's list, with its list_extra. A Verlet list holds every sphere
/// of whole grid rows within the reach, the skin and the largest radius of where it was gathered:
/// many are beyond the reach at any one step (beyond_reach; at 100k spheres, counted along the CPU
/// rollouts with a 0.1 m skin, 2.8–6.4k of the reach-1 m agents' 5.5–9.7k, docs/benchmarks.md).
template <class H>
__device__ __forceinline__ void visit_listed_sphere(const AgentView<float>& a, float reach, const float4& c, const float4& d,
                                                    ThreadSum& t) {
  if (beyond_reach(a, reach, c)) return;
  if constexpr (has_sphere_term<H>::value) {
    const SphereView<float> s = sphere_of(c);
    const Vec3<float> term(d.x, d.y, d.z);
    float m = t.min_c;
    accumulate_sphere_with<H>(a, reach, s, t.f, m, t.count,
                              [&](const PairGeometry<float>& g) { return H::force_with(a, g, term); });
    t.min_c = m;
  } else {
    visit_sphere4<H>(a, reach, c, d, t);
  }
}

template <class H>
__device__ __forceinline__ void visit_sphere(const AgentView<float>& a, float reach, const DeviceWorldView& w, std::uint32_t i,
                                             ThreadSum& t) {
  const float4 c = __ldg(&w.s[i]);
  float4 d = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if constexpr (H::kUsesNeighbour) d = __ldg(&w.nn[i]);
  visit_sphere4<H>(a, reach, c, d, t);
}

__device__ __forceinline__ float warp_sum(float v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xffffffffu, v, o);
  return v;
}
__device__ __forceinline__ float warp_min(float v) {
  for (int o = 16; o > 0; o >>= 1) v = fminf(v, __shfl_xor_sync(0xffffffffu, v, o));
  return v;
}
__device__ __forceinline__ unsigned warp_sum_u(unsigned v) {
  for (int o = 16; o > 0; o >>= 1) v += __shfl_xor_sync(0xffffffffu, v, o);
  return v;
}

/// Block-wide reduction of the threads' sums by warp shuffles; the result is valid in thread 0.
/// scratch: 5 · (blockDim.x / 32) floats of shared memory. Ends with a __syncthreads.
__device__ __forceinline__ ThreadSum block_reduce(ThreadSum t, float* scratch) {
  const int lane = threadIdx.x & 31, warp = threadIdx.x >> 5, nw = blockDim.x >> 5;
  const float fx = warp_sum(t.f.x), fy = warp_sum(t.f.y), fz = warp_sum(t.f.z), mc = warp_min(t.min_c);
  const unsigned cnt = warp_sum_u(t.count);
  if (lane == 0) {
    scratch[warp] = fx;
    scratch[nw + warp] = fy;
    scratch[2 * nw + warp] = fz;
    scratch[3 * nw + warp] = mc;
    reinterpret_cast<unsigned*>(scratch)[4 * nw + warp] = cnt;
  }
  __syncthreads();
  ThreadSum r;
  if (warp == 0) {
    const bool in = lane < nw;
    const float a = warp_sum(in ? scratch[lane] : 0.0f), b = warp_sum(in ? scratch[nw + lane] : 0.0f),
                c = warp_sum(in ? scratch[2 * nw + lane] : 0.0f), m = warp_min(in ? scratch[3 * nw + lane] : kInf);
    const unsigned k = warp_sum_u(in ? reinterpret_cast<unsigned*>(scratch)[4 * nw + lane] : 0u);
    r.f = Vec3<float>(a, b, c);
    r.min_c = m;
    r.count = k;
  }
  __syncthreads();
  return r;
}

/// Shared memory of the grid walk: row offsets and run starts of one tile of rows.
template <int kThreads>
struct GridTile {
  using Scan = cub::BlockScan<std::uint32_t, kThreads>;
  typename Scan::TempStorage scan;
  std::uint32_t offset[kThreads + 1];  ///< exclusive prefix of the run lengths; offset[kThreads] = total
  std::uint32_t begin[kThreads];
};

/// The query box of the grid walks and gathers. Out of line, like grid_tile_scan, so that every
/// caller runs one compiled copy: a cluster's blocks may mix walks and gathers over one box
/// (grid_walk), whose partition must then agree to the bit, also in the build with contraction
/// (cuda/rollout_fast.cu), where two inlined copies could round a product differently.
/// The centre is a value (as in grid_tile_scan and grid_gather): a reference into the caller's
/// registers would take its address and keep it in local memory (contribution_in_double).
static __device__ __noinline__ world::GridQueryBox grid_box(const DeviceWorldView& w, Vec3<float> centre, float radius) {
  return world::grid_query_box(w.grid, centre, radius);
}

/// Lays out one tile of grid rows (rows base .. base + kThreads − 1 of the query box): each thread
/// finds one row's run of spheres, a block scan puts the runs end to end. Returns the tile's total
/// number of spheres (the same in every thread); ends with a __syncthreads. Out of line (grid_box).
template <int kThreads>
__device__ __noinline__ std::uint32_t grid_tile_scan(const DeviceWorldView& w, world::GridQueryBox box, Vec3<float> p, int base,
                                                     int rows, GridTile<kThreads>& tile) {
  const int tid = threadIdx.x;
  std::uint32_t b = 0, e = 0;
  if (base + tid < rows) world::grid_row_run(w.grid, box, p, base + tid, &b, &e);
  std::uint32_t excl, sum;
  typename GridTile<kThreads>::Scan(tile.scan).ExclusiveSum(e - b, excl, sum);
  tile.offset[tid] = excl;
  tile.begin[tid] = b;
  if (tid == 0) tile.offset[kThreads] = sum;
  __syncthreads();
  return tile.offset[kThreads];
}

/// The sphere index of element k (< the tile's total) of a scanned tile of n_rows rows: the row
/// holding it is the last whose offset is <= k.
/// A fixed number of steps (binary lifting, no data-dependent loop), so that two searches of one
/// thread can overlap (grid_gather): the largest lo < n_rows with offset[lo] <= k (offset[0] = 0).
template <int kThreads>
__device__ __forceinline__ std::uint32_t grid_tile_sphere(const GridTile<kThreads>& tile, int n_rows, std::uint32_t k) {
  constexpr int kTop = kThreads > 256 ? 256 : kThreads > 128 ? 128 : 64;  // steps kTop..1 reach 2·kTop − 1 >= kThreads − 1
  static_assert(2 * kTop - 1 >= kThreads - 1, "the search must reach every row of a tile");
  int lo = 0;
#pragma unroll
  for (int step = kTop; step > 0; step >>= 1) {
    const int mid = lo + step;
    if (mid < n_rows && tile.offset[mid] <= k) lo = mid;
  }
  return tile.begin[lo] + (k - tile.offset[lo]);
}

/// How a tile's spheres are dealt to the blocks of a cluster: in chunks of 32 consecutive ones
/// (a warp's worth, which the sorted order keeps close together in space, so a warp's lanes tend to
/// agree on whether their spheres are within reach), the chunks round-robin over the ranks and,
/// within a block, over its warps. Element k of a tile goes to rank (k / 32) mod n_ranks. Thread
/// tid of block `rank` takes elements tile_first + m · n_ranks · kThreads, m = 0, 1, ...
/// Dealt in chunks of kThreads (rank k / kThreads mod n_ranks), a block would get rows next to
/// each other, so the blocks whose rows cross the agent's reach would have the work and the others
/// would wait; dealt in warp-sized chunks every block samples the whole box (measured together with
/// three other changes: 613 → 592 µs a cycle at 100k, docs/lab/2026-12-13-rollout-sessions.md).
constexpr unsigned kChunk = 32;
template <int kThreads>
__device__ __forceinline__ std::uint32_t tile_first(unsigned rank, unsigned n_ranks) {
  const unsigned warp = threadIdx.x / kChunk, lane = threadIdx.x % kChunk;
  return (warp * n_ranks + rank) * kChunk + lane;
}

/// The block's share of one query over the grid runs within `radius` of `centre` (centre
/// distance; the agent at a.p must be within radius − reach − r_a − max_radius of it): rows are
/// taken a tile of kThreads at a time (grid_tile_scan), and the spheres are dealt to the ranks'
/// threads as tile_first says. The partition is a function of (centre, radius) alone: a block walking with
/// the centre and radius another block gathered its list with (grid_gather) takes the same spheres
/// that block's partition gives it, so blocks of one cluster may mix the two.
template <class H, int kThreads>
__device__ void grid_walk(const AgentView<float>& a, float reach, const Vec3<float>& centre, float radius,
                          const DeviceWorldView& w, GridTile<kThreads>& tile, unsigned rank, unsigned n_ranks, ThreadSum& t) {
  const world::GridQueryBox box = grid_box(w, centre, radius);
  const int rows = w.n == 0 ? 0 : box.rows();
  for (int base = 0; base < rows; base += kThreads) {
    const std::uint32_t total = grid_tile_scan<kThreads>(w, box, centre, base, rows, tile);
    const int n_rows = rows - base < kThreads ? rows - base : kThreads;
#pragma unroll 2
    for (std::uint32_t k = tile_first<kThreads>(rank, n_ranks); k < total; k += n_ranks * kThreads)
      visit_sphere<H>(a, reach, w, grid_tile_sphere<kThreads>(tile, n_rows, k), t);
    __syncthreads();  // the tile is reused
  }
}

/// A padding entry of a gathered list: beyond every cutoff, radius 0.
constexpr float kListFar = 1.0e18f;

/// Gathers the block's share of the spheres within `radius` of p (the same partition of the runs as
/// grid_walk: element k goes to rank (k / kChunk) mod n_ranks, tile_first) into shared memory, thread-major:
/// thread tid's j-th sphere at list[j·kThreads + tid], padded with far spheres. Returns the number of
/// entries a thread has (uniform in the block), or -1 when more than cap_iters would be needed.
/// extra_list, where not null, gets extra(i, sphere) beside each sphere (list_extra). Out of line:
/// it runs on the steps that rebuild the list only, and inlined it took registers from the step's
/// loop (`-Xptxas -v`, 512-thread rollouts: spill stores of goal 68 → 40 bytes, obstacle 56 → 28,
/// goal_obstacle 64 → 28, fixed 4 → 0). grid_walk stays inline: out of line it made them grow.
template <int kThreads, class Extra>
__device__ __noinline__ int grid_gather(Vec3<float> p, float radius, const DeviceWorldView& w, GridTile<kThreads>& tile,
                                        unsigned rank, unsigned n_ranks, float4* list, float4* extra_list, int cap_iters,
                                        const Extra& extra) {
  const world::GridQueryBox box = grid_box(w, p, radius);
  const int rows = w.n == 0 ? 0 : box.rows();
  const int tid = threadIdx.x;
  int iters = 0;
  // The rank's first element is rank · kChunk (warp 0, lane 0): the block takes tile_iters
  // entries a thread where that one is below the total (tile_first).
  const std::uint32_t stride = n_ranks * kThreads, first = rank * kChunk, mine = tile_first<kThreads>(rank, n_ranks);
  for (int base = 0; base < rows; base += kThreads) {
    const std::uint32_t total = grid_tile_scan<kThreads>(w, box, p, base, rows, tile);
    const int n_rows = rows - base < kThreads ? rows - base : kThreads;
    const int tile_iters = total > first ? static_cast<int>((total - first + stride - 1) / stride) : 0;
    if (iters + tile_iters > cap_iters) {
      __syncthreads();
      return -1;
    }
    // Two entries a trip, each stage of both before the next (row search, sphere load, extra,
    // stores): their latencies overlap. The list stores come last: the compiler cannot move the
    // next entry's tile reads above them (both are shared memory).
    for (int m = 0; m < tile_iters; m += 2) {
      const bool two = m + 1 < tile_iters;
      const std::uint32_t k0 = mine + static_cast<std::uint32_t>(m) * stride, k1 = k0 + stride;
      const bool in0 = k0 < total, in1 = two && k1 < total;
      const std::uint32_t i0 = in0 ? grid_tile_sphere<kThreads>(tile, n_rows, k0) : 0u;
      const std::uint32_t i1 = in1 ? grid_tile_sphere<kThreads>(tile, n_rows, k1) : 0u;
      const float4 far = make_float4(kListFar, kListFar, kListFar, 0.0f), zero = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
      const float4 c0 = in0 ? __ldg(&w.s[i0]) : far, c1 = in1 ? __ldg(&w.s[i1]) : far;
      float4 d0 = zero, d1 = zero;
      if (extra_list) {
        if (in0) d0 = extra(i0, c0);
        if (in1) d1 = extra(i1, c1);
      }
      list[(iters + m) * kThreads + tid] = c0;
      if (extra_list) extra_list[(iters + m) * kThreads + tid] = d0;
      if (two) {
        list[(iters + m + 1) * kThreads + tid] = c1;
        if (extra_list) extra_list[(iters + m + 1) * kThreads + tid] = d1;
      }
    }
    iters += tile_iters;
    __syncthreads();  // the tile is reused
  }
  return iters;
}

/// Calls f(H{}) for the heuristic of a query (block-uniform in every kernel: one agent a block).
template <class F>
__device__ __forceinline__ void with_heuristic(HeuristicId id, F&& f) {
  visit_heuristic_device(id, f);
}

}  // namespace gmapp::exec::detail
