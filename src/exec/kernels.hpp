// Private interface between the force engine and its CPU loops (not installed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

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
  float cutoff;  ///< distance_cutoff as given (0: none)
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
  p.cutoff = distance_cutoff;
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
  return make_agent_view<T>(Vec3<float>(q.px, q.py, q.pz), Vec3<float>(q.vx, q.vy, q.vz), Vec3<float>(q.gx, q.gy, q.gz), q.k_f,
                            q.r_d, q.r_a, q.eps, q.seed, q.k_r);
}

/// Below this surface distance d_O (m) the float backends evaluate a sphere's contribution in
/// double. The fields scale as 1/d_O² (1e10 at the ε clamp, inside an obstacle) and the circular
/// fields' currents are differences of unit vectors that can cancel (the goal and obstacle currents
/// of goal_obstacle, a current along v̂): float's rounding of those unit vectors (~1e-7), times
/// k_f/d_O², is then far above the exact contribution (measured: 29 N against 6e-8 N for an agent
/// 0.3 mm inside a sphere, where the parity bound 1e-5·Σ‖f_i‖ was 1e-3 N). At 2 cm that rounding is
/// at most ~1e-6·k_f/d_O² = 2.5e-3·k_f N; closer spheres are few, so the double path is rare.
constexpr float kDoubleBelow = 0.02f;

/// One sphere's contribution evaluated in double from the float inputs (as the cpu_scalar_double
/// oracle evaluates it), rounded once to float. Out of line: it is the rare path. Its arguments
/// are values, not references: a reference to the caller's agent view or sphere takes their
/// address, and the GPU kernels then kept them in local memory on every sphere of the hot loop,
/// also where this path is never taken (the PTX of cuda/rollout.cu: 7 local stores a sphere, and
/// local loads of the agent's position in the circular fields' pair geometry).
template <class H>
GMAPP_HD GMAPP_NOINLINE Vec3<float> contribution_in_double(Vec3<float> p, Vec3<float> v, Vec3<float> goal, HeuristicParams k,
                                                           SphereView<float> s) {
  const AgentView<double> a =
      make_agent_view<double>(Vec3<double>::cast(p), Vec3<double>::cast(v), Vec3<double>::cast(goal), double(k.k_f),
                              double(k.r_d), double(k.r_a), double(k.eps), k.seed, double(k.k_r));
  SphereView<double> sd;
  sd.c = Vec3<double>::cast(s.c);
  sd.r = double(s.r);
  sd.nn = Vec3<double>::cast(s.nn);
  const Vec3<double> f = contribution<H>(a, sd, pair_geometry(a, sd));
  return Vec3<float>(static_cast<float>(f.x), static_cast<float>(f.y), static_cast<float>(f.z));
}

/// The agent's parameters back from a float view (for contribution_in_double).
GMAPP_HD GMAPP_INLINE HeuristicParams params_of(const AgentView<float>& a) {
  HeuristicParams k;
  k.k_f = a.k_f;
  k.r_d = a.r_d;
  k.r_a = a.r_a;
  k.eps = a.eps;
  k.k_r = a.k_r;
  k.seed = a.seed;
  return k;
}

/// One sphere of Algorithm 1's loop (lines 5-11): its contribution where it is within r_d (line 8),
/// and its clearance where it is within the query's reach. The scalar reference and the CUDA
/// kernels run exactly this; the SIMD loop runs its masked equivalent. In float, a sphere nearer
/// than kDoubleBelow is evaluated in double.
/// contribution_of(g) gives the sphere's contribution from its pair geometry (contribution<H>, or
/// H::force_with with a sphere term computed ahead: the rollout kernel's list).
template <class H, class T, class Contribution>
GMAPP_HD GMAPP_INLINE void accumulate_sphere_with(const AgentView<T>& a, const T& reach, const SphereView<T>& s, Vec3<T>& f,
                                                  T& min_c, std::uint32_t& count, const Contribution& contribution_of) {
  const PairGeometry<T> g = pair_geometry(a, s);
  if (g.active) {
    if constexpr (std::is_same_v<T, float>) {
      if (g.d_o < kDoubleBelow)
        f += contribution_in_double<H>(a.p, a.v, a.g, params_of(a), s);
      else
        f += contribution_of(g);
    } else {
      f += contribution_of(g);
    }
    ++count;
  }
  if (g.d_o <= reach && g.clearance < min_c) min_c = g.clearance;
}
template <class H, class T>
GMAPP_HD GMAPP_INLINE void accumulate_sphere(const AgentView<T>& a, const T& reach, const SphereView<T>& s, Vec3<T>& f, T& min_c,
                                             std::uint32_t& count) {
  accumulate_sphere_with<H>(a, reach, s, f, min_c, count, [&](const PairGeometry<T>& g) { return contribution<H>(a, s, g); });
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

/// True where clip_force cannot scale the float sum (fx, fy, fz): no clip (f_max <= 0), or a
/// magnitude certainly below f_max. The float square differs from the double one by a few ulp
/// (~1e-6 relative) plus, where squares underflow or are flushed to zero, ~1e-38 absolute: far
/// inside the 2 % margin of f_max² ≥ 1e-30, so skipping clip_force there leaves the same bits
/// (float -> double -> float is exact). An overflowed or NaN square is never "certainly below",
/// nor is anything against f_max outside [1e-15, 1e18] (beyond, f_max² or the sum's square in
/// double may leave float's range): the double path decides those. For the GPU rollout's step
/// chain, where the double conversions and products cost ~100 cycles.
GMAPP_HD GMAPP_INLINE bool clip_cannot_scale(float fx, float fy, float fz, float f_max) {
  return !(f_max > 0.0f) || (f_max >= 1e-15f && f_max <= 1e18f && fx * fx + fy * fy + fz * fz < 0.98f * (f_max * f_max));
}

/// contribution_in_double for a sphere of the sorted arrays, for the SIMD loops (compiled once, in
/// cpu_scalar.cpp: the SIMD targets' files must not instantiate shared inline code).
Vec3<float> sphere_in_double(const PreparedQuery& q, const WorldView& w, std::size_t i);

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
  void (*reduce_runs)(const PreparedQuery& q, const WorldView& w, const std::uint32_t* runs, std::size_t n_runs, Partial& out);
  /// Over w's first n entries (n a multiple of lanes), each standing for weight[i] spheres: the
  /// far field's aggregates (world/far_field.hpp). Each adds weight × its contribution and its
  /// weight to the count where within r_d; none changes the minimum clearance (the caller bounds it).
  void (*reduce_weighted)(const PreparedQuery& q, const WorldView& w, const float* weight, std::size_t n, Partial& out);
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
