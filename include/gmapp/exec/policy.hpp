// gmapp/exec/policy.hpp — where a force reduction runs is a value; what exists is a build option.
//
//   ForceEngine engine(exec::cpu_simd);            // SIMD brute force over all spheres
//   ForceEngine engine(exec::cpu_grid);            // SIMD over the cells within the cutoff
//   ForceEngine engine(exec::cuda.on(stream));     // the CUDA backend (needs GMAPP_WITH_CUDA)
#pragma once

#include <string>
#include <vector>

// The CUDA runtime's stream object: cudaStream_t is CUstream_st*. Declared here so that this header
// needs no CUDA header and a caller's cudaStream_t passes as it is.
struct CUstream_st;

namespace gmapp::exec {

/// A CUDA stream (the type of cudaStream_t); null: the engine's own.
using CudaStream = ::CUstream_st*;

enum class Backend {
  cpu_scalar,  ///< Algorithm 1 semantics over all spheres, one at a time, in float: the oracle
  cpu_scalar_double,  ///< the same loop evaluated in double: the reference the tests compare against
  cpu_simd,  ///< SIMD over all spheres (best instruction set chosen at run time)
  cpu_grid,  ///< SIMD over the grid cells within the cutoff: the same answer, less work
  cuda,  ///< the fastest CUDA path: grid kernel for force queries, whole-rollout kernel in the planner
  cuda_alg1,  ///< Algorithm 1 as published: one sphere a thread, one kernel and stream per heuristic
  cuda_brute,  ///< all spheres, all agents in one launch, warp-shuffle reductions
  cuda_grid,  ///< one launch over the grid cells within each agent's cutoff
};

/// True for the CUDA backends.
constexpr bool is_cuda(Backend b) {
  return b == Backend::cuda || b == Backend::cuda_alg1 || b == Backend::cuda_brute || b == Backend::cuda_grid;
}

/// SIMD instruction sets the CPU loops are compiled for. `best` picks the widest the CPU supports.
enum class SimdTarget { best, sse2, avx2, avx512 };

struct Policy {
  Backend backend = Backend::cpu_simd;
  SimdTarget simd = SimdTarget::best;
  int threads = 0;  ///< CPU threads for batches; 0 = all hardware threads
  CudaStream stream = nullptr;  ///< the CUDA backends' stream (null: the engine's own)
  /// Backend::cuda in the planner: the whole-rollout kernel as compiled with FMA contraction and
  /// approximate float division and square root (at most 2 ulp) instead of IEEE rounding like the
  /// host code. Faster (docs/benchmarks.md); its rollouts agree with the CPU planner's within the
  /// same bounds (tests/gpu), not bit for bit step by step. Force queries, the CPU backends and the
  /// Panda planner (which queries the force engine each step) do not read it.
  bool fast_math = false;
  /// Backend::cuda in the planner: at the first planning cycle (or Planner::tune, ahead of it), time the rollouts under other
  /// plans of blocks an agent, other Verlet skins and lists gathered ahead (a greedy search from the automatic plan,
  /// tens of milliseconds) and keep the fastest for the planner's life (Planner::tuning() says
  /// what was chosen). The results are those of the chosen plan, deterministic from then on; which
  /// plan wins depends on the timings, so two processes may choose differently and their sums may
  /// differ in the last bits. Off by default. The planner's exec::RolloutOptions
  /// (PlannerSettings::gpu) may fix the blocks, the skins and the leads; the tuning leaves those.
  bool tune = false;
  /// cpu_grid only: the far field of dense worlds (world/far_field.hpp, docs/world.md). With
  /// far_theta > 0, groups of spheres whose surfaces all lie beyond max(far_exact,
  /// AgentQuery::distance_cutoff) and within r_d, and that look small from the agent (extent ≤
  /// far_theta × distance), act through one aggregate sphere: much less work where r_d holds many
  /// spheres, at a force error that falls with far_theta (docs/benchmarks.md). 0: the exact sum.
  float far_theta = 0.0f;
  /// The far field's leaf cell edge, m; 0: five times the world's median sphere radius.
  float far_cell = 0.0f;
  float far_exact = 0.1f;  ///< surface distance within which spheres are always summed exactly, m
  /// Edge of the cells over which a far-field query's interaction list is shared, m: a list is
  /// chosen for every point of its cell, so queries in one cell sum alike (world/far_field.hpp).
  /// 0: the leaf cell's edge.
  float far_list_cell = 0.0f;

  /// The same policy on a given CUDA stream.
  Policy on(CudaStream cuda_stream) const {
    Policy p = *this;
    p.stream = cuda_stream;
    return p;
  }
  Policy with_threads(int n) const {
    Policy p = *this;
    p.threads = n;
    return p;
  }
  Policy with_fast_math(bool on = true) const {
    Policy p = *this;
    p.fast_math = on;
    return p;
  }
  Policy with_tuning(bool on = true) const {
    Policy p = *this;
    p.tune = on;
    return p;
  }
  /// The same policy with the far field (far_theta = theta; 0 turns it off).
  Policy with_far_field(float theta, float cell = 0.0f, float exact = 0.1f, float list_cell = 0.0f) const {
    Policy p = *this;
    p.far_theta = theta;
    p.far_cell = cell;
    p.far_exact = exact;
    p.far_list_cell = list_cell;
    return p;
  }
  Policy with_simd(SimdTarget t) const {
    Policy p = *this;
    p.simd = t;
    return p;
  }
};

inline constexpr Policy cpu_scalar{Backend::cpu_scalar};
inline constexpr Policy cpu_scalar_double{Backend::cpu_scalar_double};
inline constexpr Policy cpu_simd{Backend::cpu_simd};
inline constexpr Policy cpu_grid{Backend::cpu_grid};
inline constexpr Policy cuda{Backend::cuda};
inline constexpr Policy cuda_alg1{Backend::cuda_alg1};
inline constexpr Policy cuda_brute{Backend::cuda_brute};
inline constexpr Policy cuda_grid{Backend::cuda_grid};

const char* to_string(Backend b);
const char* to_string(SimdTarget t);
/// "scalar", "scalar_double", "simd", "grid", "cuda", "cuda_alg1", "cuda_brute", "cuda_grid"; throws gmapp::Error listing the valid names.
Backend backend_from_name(const std::string& name);

/// Instruction sets this binary was built for and this CPU runs, narrowest first.
std::vector<SimdTarget> simd_targets_available();
/// The target `best` resolves to on this CPU: the widest it runs (Policy::with_simd names another).
SimdTarget simd_target_resolved(SimdTarget requested);
/// Lanes of a float pack for a target.
int simd_lanes(SimdTarget t);

/// True when the library was built with CUDA and a CUDA device is present.
bool cuda_available();
/// Why cuda_available() is false (empty when it is true).
std::string cuda_unavailable_reason();

}  // namespace gmapp::exec
