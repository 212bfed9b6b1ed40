// Private interface between the force engine and its CPU loops (not installed).
#pragma once

#include <cstddef>
#include <cstdint>

#include "gmapp/core/config.hpp"
#include "gmapp/heuristics/list.hpp"
#include "gmapp/math/motor.hpp"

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

/// The per-agent fields of a prepared query: heuristic, parameters and the reach of the minimum
/// distance (max(r_d, distance_cutoff)). Host and device (the rollout kernel keeps them per agent).
GMAPP_HD inline void set_agent(PreparedQuery& p, HeuristicId h, const HeuristicParams& params, float distance_cutoff) {
  p.k_f = params.k_f;
  p.r_d = params.r_d;
  p.r_a = params.r_a;
  p.eps = params.eps;
  p.f_max = params.f_max;
  p.k_r = params.k_r;
  p.reach = params.r_d > distance_cutoff ? params.r_d : distance_cutoff;
  p.seed = params.seed;
  p.heuristic = h;
}
/// The per-step fields: position and world-frame linear velocity from a pose and its body twist.
GMAPP_HD inline void set_motion(PreparedQuery& p, const Motorf& pose, const Twist<float>& twist) {
  const Vec3<float> v = pose.rotate(twist.linear);
  p.px = pose.translation.x;
  p.py = pose.translation.y;
  p.pz = pose.translation.z;
  p.vx = v.x;
  p.vy = v.y;
  p.vz = v.z;
}

/// The agent as the formulas see it, from a prepared query.
template <class T>
GMAPP_HD GMAPP_INLINE AgentView<T> agent_view(const PreparedQuery& q) {
  return make_agent_view<T>(Vec3<float>(q.px, q.py, q.pz), Vec3<float>(q.vx, q.vy, q.vz), Vec3<float>(q.gx, q.gy, q.gz),
                            q.k_f, q.r_d, q.r_a, q.eps, q.seed, q.k_r);
}

/// One sphere of Algorithm 1's loop (lines 5-11): its contribution where it is within r_d (line 8),
/// and its clearance where it is within the query's reach. The scalar reference and the CUDA
/// kernels run exactly this; the SIMD loop runs its masked equivalent.
template <class H, class T>
GMAPP_HD GMAPP_INLINE void accumulate_sphere(const AgentView<T>& a, const T& reach, const SphereView<T>& s, Vec3<T>& f,
                                             T& min_c, std::uint32_t& count) {
  const PairGeometry<T> g = pair_geometry(a, s);
  if (g.active) {
    f += contribution<H>(a, s, g);
    ++count;
  }
  if (g.d_o <= reach && g.clearance < min_c) min_c = g.clearance;
}

/// The summed force clipped to f_max (> 0; 0 = no clip), in double: one definition for every backend.
GMAPP_HD GMAPP_INLINE void clip_force(double& fx, double& fy, double& fz, double f_max) {
  const double mag2 = fx * fx + fy * fy + fz * fz;
  if (f_max > 0.0 && mag2 > f_max * f_max && mag2 < 1.0e300) {
    const double s = f_max / ops::sqrt(mag2);
    fx *= s;
    fy *= s;
    fz *= s;
  }
}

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
