// Private interface between the force engine and its CPU loops (not installed).
#pragma once

#include <cstddef>
#include <cstdint>

#include "gmapp/heuristics/list.hpp"

namespace gmapp::exec::detail {

/// A query in world frame, validated, ready for the loops.
struct PreparedQuery {
  float px, py, pz;  ///< position
  float vx, vy, vz;  ///< world-frame linear velocity
  float gx, gy, gz;  ///< goal position
  float k_f, r_d, r_a, eps, f_max, k_r;
  float reach;  ///< max(r_d, distance_cutoff): the surface distance min_clearance looks over
  std::uint32_t seed;
  HeuristicId heuristic;
};

/// The snapshot's padded SoA arrays.
struct WorldView {
  const float *x, *y, *z, *r;
  const float *nnx, *nny, *nnz;
  std::size_t n;
};

/// A partial reduction: sums in double, so that combining chunks adds no float error.
struct Partial {
  double fx = 0, fy = 0, fz = 0;
  float min_clearance;  ///< +inf when nothing was in range
  std::uint32_t count = 0;
};

/// Scalar reference loops over all spheres (cpu_scalar.cpp), in float or in double.
void reduce_scalar_float(const PreparedQuery& q, const WorldView& w, Partial& out);
void reduce_scalar_double(const PreparedQuery& q, const WorldView& w, Partial& out);

/// SIMD loops, one set per instruction set (simd_kernels.cpp compiled once per target).
/// runs: n_runs pairs [begin, end) of sorted sphere indices. Reads up to 15 floats past an end,
/// which the snapshot's padding provides.
struct SimdKernels {
  int lanes;
  /// Over runs of sorted spheres (the whole world in chunks, or the grid's runs): packs with no
  /// sphere in range are skipped by a cheap squared-distance pre-test.
  void (*reduce_runs)(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs,
                      std::size_t n_runs, Partial& out);
};

#define GMAPP_DECLARE_SIMD_TARGET(ns) \
  namespace ns {                      \
  const SimdKernels& kernels();       \
  }
GMAPP_DECLARE_SIMD_TARGET(sse2)
#if defined(GMAPP_HAVE_AVX2_TARGET)
GMAPP_DECLARE_SIMD_TARGET(avx2)
#endif
#if defined(GMAPP_HAVE_AVX512_TARGET)
GMAPP_DECLARE_SIMD_TARGET(avx512)
#endif
#undef GMAPP_DECLARE_SIMD_TARGET

}  // namespace gmapp::exec::detail
