// The CUDA perception pipeline behind perception::Pipeline (device cuda): the interface between
// pipeline.cpp and cuda/perception.cu. Private to the library.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "gmapp/perception/pipeline.hpp"
#include "stages.hpp"

namespace gmapp::perception::detail {

/// One sensor's input as the device sees it: a cloud (x, y, z) or a depth image (row-major raw).
struct CudaFrame {
  const float *x = nullptr, *y = nullptr, *z = nullptr;
  const std::uint16_t* depth = nullptr;
  std::uint32_t n = 0, width = 0;  ///< points (pixels); image width (depth frames)
  stages::Camera camera{};
  stages::Transform transform{};
};

class CudaPerception {
 public:
  virtual ~CudaPerception() = default;
  /// The self-filter grid (host pointers; copied to the device); cells: number of grid cells.
  virtual void set_self_grid(const stages::SelfGrid& g, std::size_t cells, std::size_t ids, std::size_t spheres) = 0;
  virtual void clear_self_grid() = 0;
  /// One fused frame: counts, timings and world into out, the spheres' keys (sorted) into keys.
  virtual void run(const std::vector<CudaFrame>& frames, const PipelineSettings& s, PipelineResult& out,
                   std::vector<std::uint64_t>& keys) = 0;
  /// Forgets the persistence history.
  virtual void reset() = 0;
};

/// Throws gmapp::Error when no GPU is usable.
std::unique_ptr<CudaPerception> make_cuda_perception();

}  // namespace gmapp::perception::detail
