// Pipeline's state behind its pimpl: the settings, the CPU stages' buffers (kept between runs: no
// allocation once warm), the self-filter grid, the persistence history and, for device cuda, the
// CUDA pipeline. Private to the library.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <vector>

#include "cuda_perception.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "parallel.hpp"
#include "point_stages.hpp"
#include "self_grid.hpp"
#include "voxelize.hpp"

namespace gmapp::perception {

struct Pipeline::Impl {
  explicit Impl(const PipelineSettings& s);

  void run_cpu(const std::vector<SensorFrame>& frames, PipelineResult& res);
  void run_cuda(const std::vector<SensorFrame>& frames, PipelineResult& res);
  // The CPU stages after the per-point ones (point_stages.hpp), each on its own buffers.
  void voxelize(PipelineCounts& c);
  void filter(PipelineCounts& c);
  void spheres(PipelineResult& res);

  PipelineSettings settings;
  std::unique_ptr<detail::CudaPerception> cuda;
  std::unique_ptr<exec::detail::WorkerPool> pool;  ///< threads > 1
  detail::Threads threads;
  world::SphereWorld robot;
  detail::SelfFilterGrid self_grid;
  detail::PointStages points;
  detail::RadixVoxelizer radix;
  detail::VoxelGrouping grouping;  ///< set (benchmarks, tests): used instead of radix
  detail::Occupied occupied;  ///< the voxelize stage's voxels
  std::deque<std::vector<std::uint64_t>> history;  ///< occupied voxel keys of the last frames (sorted)
  std::vector<std::uint64_t> out_keys;  ///< the spheres' keys (sorted)
  const char* voxel_path = "";
};

namespace detail {
struct PipelineAccess {
  static Pipeline::Impl& impl(Pipeline& p) { return *p.impl_; }
  static const Pipeline::Impl& impl(const Pipeline& p) { return *p.impl_; }
};
}  // namespace detail

}  // namespace gmapp::perception
