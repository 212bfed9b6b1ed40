// The device mirror of a world snapshot (double-buffered, async upload).
#include "common.cuh"

namespace gmapp::exec::detail {

DeviceWorld::DeviceWorld() {
  GMAPP_CUDA(cudaStreamCreateWithFlags(&upload_, cudaStreamNonBlocking));
  GMAPP_CUDA(cudaEventCreateWithFlags(&done_, cudaEventDisableTiming));
}

DeviceWorld::~DeviceWorld() {
  if (upload_) cudaStreamSynchronize(upload_);
  if (done_) cudaEventDestroy(done_);
  if (upload_) cudaStreamDestroy(upload_);
}

void DeviceWorld::set(const world::SnapshotPtr& snap, cudaStream_t compute) {
  if (!snap) throw Error("CUDA world: the snapshot is null");
  if (snap_ && snap_->id() == snap->id()) return;
  dev_.reset();
  const world::GridIndex& g = snap->grid();
  const std::size_t n = g.size();
  if (n > 0xFFFFFFF0u) throw Error("CUDA world: more than 2^32 spheres");
  const std::size_t cells = g.cell_start().size();
  // The staging buffers are reused: the previous upload must have left them.
  GMAPP_CUDA(cudaStreamSynchronize(upload_));
  stage_s_.reserve(n + 1);
  stage_cells_.reserve(cells + 1);
  const float *x = g.x(), *y = g.y(), *z = g.z(), *r = g.r();
  for (std::size_t i = 0; i < n; ++i) stage_s_.p[i] = make_float4(x[i], y[i], z[i], r[i]);
  std::copy(g.cell_start().begin(), g.cell_start().end(), stage_cells_.p);
  if (snap->has_neighbours()) {
    stage_nn_.reserve(n + 1);
    for (std::size_t i = 0; i < n; ++i) stage_nn_.p[i] = make_float4(snap->nn_x()[i], snap->nn_y()[i], snap->nn_z()[i], 0.0f);
  }
  // Work already queued on `compute` may still read the current slot: fill the other one, after it.
  const int next = 1 - cur_;
  Slot& s = slots_[next];
  GMAPP_CUDA(cudaEventRecord(done_, compute));
  GMAPP_CUDA(cudaStreamWaitEvent(upload_, done_, 0));
  s.s.reserve(n + 1);
  s.cells.reserve(cells + 1);
  if (n) GMAPP_CUDA(cudaMemcpyAsync(s.s.p, stage_s_.p, n * sizeof(float4), cudaMemcpyHostToDevice, upload_));
  if (cells)
    GMAPP_CUDA(cudaMemcpyAsync(s.cells.p, stage_cells_.p, cells * sizeof(std::uint32_t), cudaMemcpyHostToDevice, upload_));
  s.view = DeviceWorldView{};
  if (snap->has_neighbours()) {
    s.nn.reserve(n + 1);
    if (n) GMAPP_CUDA(cudaMemcpyAsync(s.nn.p, stage_nn_.p, n * sizeof(float4), cudaMemcpyHostToDevice, upload_));
    s.view.nn = s.nn.p;
  }
  s.view.s = s.s.p;
  s.view.n = static_cast<std::uint32_t>(n);
  s.view.max_radius = g.max_radius();
  s.view.grid = g.view();
  s.view.grid.cell_start = s.cells.p;
  GMAPP_CUDA(cudaEventRecord(done_, upload_));
  GMAPP_CUDA(cudaStreamWaitEvent(compute, done_, 0));
  cur_ = next;
  snap_ = snap;
}

void DeviceWorld::set(const world::DeviceSnapshotPtr& snap, cudaStream_t compute) {
  if (!snap) throw Error("CUDA world: the device snapshot is null");
  if (dev_ && dev_->id() == snap->id()) return;
  GMAPP_CUDA(cudaStreamWaitEvent(compute, world::detail::DeviceSnapshotAccess::impl(*snap).ready, 0));
  dev_ = snap;
  snap_.reset();
}

}  // namespace gmapp::exec::detail
