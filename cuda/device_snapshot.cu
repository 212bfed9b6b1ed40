// A world snapshot built on the GPU from spheres already there (the CUDA perception pipeline's
// output): the same grid sort, cell list and nearest-neighbour offsets as WorldSnapshot, by the
// same functions (grid_shape on the host from the device's bounds; grid_cell_of and
// grid_nearest_other in the kernels), so the arrays equal the host snapshot's bit for bit.
// Compiled without FMA contraction, like the host code whose distances it must reproduce.
#include <cub/device/device_radix_sort.cuh>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "common.cuh"
#include "gmapp/exec/policy.hpp"
#include "gmapp/world/device_snapshot.hpp"

namespace gmapp::world {

using exec::detail::DeviceWorldView;

namespace {

constexpr int kThreads = 256;
unsigned blocks_for(std::size_t n) { return static_cast<unsigned>(std::max<std::size_t>(1, (n + kThreads - 1) / kThreads)); }

// Bounds as order-preserving ints: lo x, y, z, hi x, y, z, max r.
__global__ void init_bounds(int* b) {
  for (int a = 0; a < 3; ++a) {
    b[a] = 0x7FFFFFFF;
    b[3 + a] = static_cast<int>(0x80000000u);
  }
  b[6] = 0;
}

__global__ void bounds_kernel(const float4* s, std::uint32_t n, int* b) {
  int lo[3] = {0x7FFFFFFF, 0x7FFFFFFF, 0x7FFFFFFF}, hi[3] = {int(0x80000000u), int(0x80000000u), int(0x80000000u)}, rm = 0;
  for (std::uint32_t i = blockIdx.x * blockDim.x + threadIdx.x; i < n; i += gridDim.x * blockDim.x) {
    const float4 c = s[i];
    const int o[3] = {exec::detail::float_to_ordered(c.x), exec::detail::float_to_ordered(c.y),
                      exec::detail::float_to_ordered(c.z)};
    for (int a = 0; a < 3; ++a) {
      lo[a] = min(lo[a], o[a]);
      hi[a] = max(hi[a], o[a]);
    }
    rm = max(rm, exec::detail::float_to_ordered(c.w));
  }
  for (int off = 16; off > 0; off >>= 1) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = min(lo[a], __shfl_xor_sync(0xffffffffu, lo[a], off));
      hi[a] = max(hi[a], __shfl_xor_sync(0xffffffffu, hi[a], off));
    }
    rm = max(rm, __shfl_xor_sync(0xffffffffu, rm, off));
  }
  if ((threadIdx.x & 31u) == 0) {
    for (int a = 0; a < 3; ++a) {
      atomicMin(&b[a], lo[a]);
      atomicMax(&b[3 + a], hi[a]);
    }
    atomicMax(&b[6], rm);
  }
}

/// x as an unsigned key with the float order (-0 folded onto +0: the host's sort compares floats).
__device__ __forceinline__ std::uint32_t ordered_key(float x) {
  const std::uint32_t u = __float_as_uint(x + 0.0f);
  return (u & 0x80000000u) ? ~u : (u | 0x80000000u);
}

// (cell << 32 | x) per sphere; the radix sort is stable, so equal keys keep the source order, as
// the host's counting sort and its (x, index) sort within a cell do.
__global__ void cell_keys(const float4* s, std::uint32_t n, GridShape g, std::uint64_t* keys, std::uint32_t* idx) {
  const std::uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
  if (i >= n) return;
  const float4 c = s[i];
  const std::uint32_t cell =
      (static_cast<std::uint32_t>(grid_cell_of(c.z, g.oz, g.cell, g.nz)) * static_cast<std::uint32_t>(g.ny) +
       static_cast<std::uint32_t>(grid_cell_of(c.y, g.oy, g.cell, g.ny))) *
          static_cast<std::uint32_t>(g.nx) +
      static_cast<std::uint32_t>(grid_cell_of(c.x, g.ox, g.cell, g.nx));
  keys[i] = (static_cast<std::uint64_t>(cell) << 32) | ordered_key(c.x);
  idx[i] = i;
}

// cell_start[c] = the first sorted sphere whose cell is >= c, for c in [0, cells].
__global__ void cell_starts(const std::uint64_t* keys, std::uint32_t n, std::uint32_t cells, std::uint32_t* start) {
  const std::uint32_t c = blockIdx.x * blockDim.x + threadIdx.x;
  if (c > cells) return;
  std::uint32_t lo = 0, hi = n;
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (static_cast<std::uint32_t>(keys[mid] >> 32) < c)
      lo = mid + 1;
    else
      hi = mid;
  }
  start[c] = lo;
}

__global__ void gather(const float4* in, const std::uint32_t* order, std::uint32_t n, float4* out) {
  const std::uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k < n) out[k] = in[order[k]];
}

// The nearest other centre of every sphere of the fine grid, written to its coarse-order slot.
__global__ void nearest(GridView fine, const float4* fs, const std::uint32_t* back, std::uint32_t n, float4* nn) {
  const std::uint32_t k = blockIdx.x * blockDim.x + threadIdx.x;
  if (k >= n) return;
  const auto pos = [fs](std::uint32_t j, double* out) {
    const float4 c = fs[j];
    out[0] = c.x;
    out[1] = c.y;
    out[2] = c.z;
  };
  const std::uint32_t j = grid_nearest_other(fine, pos, k);
  float4 o = make_float4(0.0f, 0.0f, 0.0f, 0.0f);
  if (j != k) {
    const float4 a = fs[k], b = fs[j];
    o = make_float4(b.x - a.x, b.y - a.y, b.z - a.z, 0.0f);
  }
  nn[back[k]] = o;
}

std::size_t cell_count(const GridShape& s) {
  return static_cast<std::size_t>(s.nx) * static_cast<std::size_t>(s.ny) * static_cast<std::size_t>(s.nz);
}

}  // namespace

// Sorts `in` (n spheres) into the grid of shape g: sorted spheres into out, the source index of
// each into order, the cell list into cells.
void DeviceSnapshot::Impl::sort_into_grid(const float4* in, std::uint32_t n, const GridShape& g, float4* out,
                                          std::uint32_t* order, std::uint32_t* cells, cudaStream_t st) {
  keys.reserve(n);
  keys_alt.reserve(n);
  idx.reserve(n);
  order_alt.reserve(n);
  cell_keys<<<blocks_for(n), kThreads, 0, st>>>(in, n, g, keys.p, idx.p);
  GMAPP_CUDA_LAUNCHED("device snapshot cell_keys");
  const std::size_t nc = cell_count(g);
  int bits = 32;
  while (bits < 64 && (std::uint64_t(1) << (bits - 32)) <= nc) ++bits;
  std::size_t tb = 0;
  GMAPP_CUDA(
      cub::DeviceRadixSort::SortPairs(nullptr, tb, keys.p, keys_alt.p, idx.p, order_alt.p, static_cast<int>(n), 0, bits, st));
  if (tb > temp.cap) GMAPP_CUDA(cudaStreamSynchronize(st));  // an earlier sort may still use the old scratch
  temp.reserve(tb);
  GMAPP_CUDA(
      cub::DeviceRadixSort::SortPairs(temp.p, tb, keys.p, keys_alt.p, idx.p, order_alt.p, static_cast<int>(n), 0, bits, st));
  cell_starts<<<blocks_for(nc + 1), kThreads, 0, st>>>(keys_alt.p, n, static_cast<std::uint32_t>(nc), cells);
  GMAPP_CUDA_LAUNCHED("device snapshot cell_starts");
  gather<<<blocks_for(n), kThreads, 0, st>>>(in, order_alt.p, n, out);
  GMAPP_CUDA_LAUNCHED("device snapshot gather");
  GMAPP_CUDA(cudaMemcpyAsync(order, order_alt.p, n * sizeof(std::uint32_t), cudaMemcpyDeviceToDevice, st));
}

namespace {
void check_options(const SnapshotOptions& opt, std::size_t n) {
  if (!std::isfinite(opt.cell_size) || !(opt.cell_size > 0.0f))
    throw Error("grid cell size must be finite and > 0, got " + std::to_string(opt.cell_size));
  if (n >= (std::size_t(1) << 31)) throw Error("device snapshot: too many spheres (" + std::to_string(n) + ")");
}
}  // namespace

void DeviceSnapshot::Impl::build(const float4* in, std::uint32_t n, const SnapshotOptions& opt, cudaStream_t st) {
  check_options(opt, n);
  this->n = n;
  has_nn = opt.nearest_neighbours;
  id = new_snapshot_id();
  s.reserve(std::max<std::uint32_t>(n, 1));
  order.reserve(std::max<std::uint32_t>(n, 1));
  nn.reserve(std::max<std::uint32_t>(n, 1));
  if (n == 0) {  // as GridIndex: one cell, the requested edge, origin 0
    shape = GridShape{};
    shape.cell = opt.cell_size;
    max_radius = 0.0f;
    cells.reserve(2);
    GMAPP_CUDA(cudaMemsetAsync(cells.p, 0, 2 * sizeof(std::uint32_t), st));
  } else {
    bounds.reserve(8);
    bounds_h.reserve(8);
    init_bounds<<<1, 1, 0, st>>>(bounds.p);
    GMAPP_CUDA_LAUNCHED("device snapshot init_bounds");
    bounds_kernel<<<std::min(blocks_for(n), 1024u), kThreads, 0, st>>>(in, n, bounds.p);
    GMAPP_CUDA_LAUNCHED("device snapshot bounds");
    GMAPP_CUDA(cudaMemcpyAsync(bounds_h.p, bounds.p, 7 * sizeof(int), cudaMemcpyDeviceToHost, st));
    GMAPP_CUDA(cudaStreamSynchronize(st));  // the grid's size decides the allocations
    float lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = exec::detail::ordered_to_float(bounds_h.p[a]);
      hi[a] = exec::detail::ordered_to_float(bounds_h.p[3 + a]);
    }
    max_radius = exec::detail::ordered_to_float(bounds_h.p[6]);
    shape = grid_shape(lo, hi, n, opt.cell_size);
    cells.reserve(cell_count(shape) + 1);
    sort_into_grid(in, n, shape, s.p, order.p, cells.p, st);
    GMAPP_CUDA(cudaMemsetAsync(nn.p, 0, n * sizeof(float4), st));
    if (has_nn && n > 1) {
      // As WorldSnapshot: a finer grid (cells about a sphere diameter) over the sorted spheres.
      const GridShape fine = grid_shape(lo, hi, n, std::max(2.02f * max_radius, 1e-3f));
      fine_s.reserve(n);
      fine_order.reserve(n);
      fine_cells.reserve(cell_count(fine) + 1);
      sort_into_grid(s.p, n, fine, fine_s.p, fine_order.p, fine_cells.p, st);
      nearest<<<blocks_for(n), kThreads, 0, st>>>(grid_view(fine, fine_cells.p), fine_s.p, fine_order.p, n, nn.p);
      GMAPP_CUDA_LAUNCHED("device snapshot nearest");
    }
  }
  view = DeviceWorldView{};
  view.s = s.p;
  view.nn = has_nn ? nn.p : nullptr;
  view.n = n;
  view.max_radius = max_radius;
  view.grid = grid_view(shape, cells.p);
  GMAPP_CUDA(cudaEventRecord(ready, st));
}

DeviceSnapshot::Impl::Impl() { GMAPP_CUDA(cudaEventCreateWithFlags(&ready, cudaEventDisableTiming)); }
DeviceSnapshot::Impl::~Impl() {
  if (ready) {
    cudaEventSynchronize(ready);
    cudaEventDestroy(ready);
  }
  if (own_stream) cudaStreamDestroy(own_stream);
}

DeviceSnapshot::DeviceSnapshot(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DeviceSnapshot::~DeviceSnapshot() = default;
std::size_t DeviceSnapshot::size() const { return impl_->n; }
bool DeviceSnapshot::has_neighbours() const { return impl_->has_nn; }
std::uint64_t DeviceSnapshot::id() const { return impl_->id; }

DeviceSnapshotCopy DeviceSnapshot::download() const {
  const Impl& d = *impl_;
  GMAPP_CUDA(cudaEventSynchronize(d.ready));
  DeviceSnapshotCopy c;
  c.shape = d.shape;
  c.max_radius = d.max_radius;
  std::vector<float4> s(d.n), nn(d.n);
  c.original_index.resize(d.n);
  c.cell_start.resize(cell_count(d.shape) + 1);
  if (d.n) {
    GMAPP_CUDA(cudaMemcpy(s.data(), d.s.p, d.n * sizeof(float4), cudaMemcpyDeviceToHost));
    GMAPP_CUDA(cudaMemcpy(nn.data(), d.nn.p, d.n * sizeof(float4), cudaMemcpyDeviceToHost));
    GMAPP_CUDA(cudaMemcpy(c.original_index.data(), d.order.p, d.n * sizeof(std::uint32_t), cudaMemcpyDeviceToHost));
  }
  GMAPP_CUDA(cudaMemcpy(c.cell_start.data(), d.cells.p, c.cell_start.size() * sizeof(std::uint32_t), cudaMemcpyDeviceToHost));
  for (const float4& q : s) {
    c.x.push_back(q.x);
    c.y.push_back(q.y);
    c.z.push_back(q.z);
    c.r.push_back(q.w);
  }
  for (const float4& q : nn) {
    c.nn_x.push_back(q.x);
    c.nn_y.push_back(q.y);
    c.nn_z.push_back(q.z);
  }
  return c;
}

DeviceSnapshotPtr make_device_snapshot(const SphereWorld& w, const SnapshotOptions& opt) {
  if (!exec::cuda_available()) throw Error("device snapshot: " + exec::cuda_unavailable_reason());
  const std::size_t n = w.size();
  check_options(opt, n);  // before anything is queued
  auto impl = std::make_unique<DeviceSnapshot::Impl>();
  GMAPP_CUDA(cudaStreamCreateWithFlags(&impl->own_stream, cudaStreamNonBlocking));
  exec::detail::PinnedBuffer<float4> stage;
  exec::detail::DeviceBuffer<float4> raw;
  stage.reserve(std::max<std::size_t>(n, 1));
  raw.reserve(std::max<std::size_t>(n, 1));
  for (std::size_t i = 0; i < n; ++i) stage.p[i] = make_float4(w.x()[i], w.y()[i], w.z()[i], w.r()[i]);
  if (n) GMAPP_CUDA(cudaMemcpyAsync(raw.p, stage.p, n * sizeof(float4), cudaMemcpyHostToDevice, impl->own_stream));
  impl->build(raw.p, static_cast<std::uint32_t>(n), opt, impl->own_stream);
  GMAPP_CUDA(cudaStreamSynchronize(impl->own_stream));  // before the staging buffers go
  return std::make_shared<const DeviceSnapshot>(std::move(impl));
}

}  // namespace gmapp::world
