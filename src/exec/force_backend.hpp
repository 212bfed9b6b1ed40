// Where a ForceEngine's reductions run (private): one implementation a family of backends, made
// by make_force_backend from the policy. The engine validates and prepares the queries, the
// backend sums every sphere's contribution of each, and the engine clips and checks the sums.
#pragma once

#include <cstddef>
#include <memory>

#include "gmapp/exec/policy.hpp"
#include "gmapp/world/far_field.hpp"
#include "gmapp/world/snapshot.hpp"
#include "kernels.hpp"

namespace gmapp::exec::detail {

class ForceBackend {
 public:
  virtual ~ForceBackend() = default;
  /// The world of the following reductions (a GPU backend uploads it unless it is the one on the
  /// device already, keyed on its id). Not null.
  virtual void set_world(const world::SnapshotPtr& snapshot) = 0;
  /// out[i]: query q[i]'s sums before the clip (in double), its minimum clearance and its count
  /// of contributing spheres, over the world last set.
  virtual void reduce(const PreparedQuery* q, std::size_t n, Partial* out) = 0;
};

/// The backend of `policy` (the CPU loops of `simd` for cpu_simd and cpu_grid). Throws
/// gmapp::Error where this build or machine cannot run it.
std::unique_ptr<ForceBackend> make_force_backend(const Policy& policy, SimdTarget simd);

/// cpu_scalar, cpu_scalar_double, cpu_simd or cpu_grid; threads: the worker pool's size (>= 1);
/// far: the grid backend's far field (theta 0: exact; validated by the caller).
std::unique_ptr<ForceBackend> make_cpu_forces(Backend backend, SimdTarget simd, int threads,
                                              const world::FarFieldOptions& far = {0.0f});
/// cuda_alg1, cuda_brute, cuda_grid or cuda (= cuda_grid); stream: the policy's, or null.
/// Defined only in builds with GMAPP_WITH_CUDA (cuda/forces.cu).
std::unique_ptr<ForceBackend> make_cuda_forces(Backend backend, CudaStream stream);

}  // namespace gmapp::exec::detail
