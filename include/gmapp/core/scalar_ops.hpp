// gmapp/core/scalar_ops.hpp — the arithmetic vocabulary every formula is written in.
//
// A heuristic is written once, templated on its scalar T. T is float or double (scalar CPU loops,
// CUDA kernels) or a SIMD pack (the CPU SIMD loop, whose specialisation of ScalarOps lives in
// src/exec/simd_ops.hpp and is never included by public headers). Branches are written as
// masks through ops::select so that one body serves all three backends.
#pragma once

#include <cmath>
#include <cstdint>

#include "gmapp/core/config.hpp"

namespace gmapp {

/// Traits giving T its mask type and the few functions formulas need. Specialised per scalar.
template <class T>
struct ScalarOps;

namespace detail {
template <class F>
struct ScalarOpsBase {
  using value_type = F;
  using mask_type = bool;
  using uint_type = std::uint32_t;
  GMAPP_HD GMAPP_INLINE static F select(bool m, F a, F b) { return m ? a : b; }
  GMAPP_HD GMAPP_INLINE static uint_type select_uint(bool m, uint_type a, uint_type b) { return m ? a : b; }
  GMAPP_HD GMAPP_INLINE static F max(F a, F b) { return a > b ? a : b; }
  GMAPP_HD GMAPP_INLINE static F min(F a, F b) { return a < b ? a : b; }
  GMAPP_HD GMAPP_INLINE static bool any(bool m) { return m; }
  GMAPP_HD GMAPP_INLINE static int count(bool m) { return m ? 1 : 0; }
  /// floor(x * 1024), clamped to ±2^30, as an unsigned bit pattern: a millimetre-scale identity of
  /// a position that is the same in float and double (x * 1024 and the clamp are exact in both).
  GMAPP_HD GMAPP_INLINE static uint_type quantize(F x) {
    const F q = max(min(x * F(1024), F(1073741824.0)), F(-1073741824.0));
#if defined(GMAPP_ON_DEVICE)
    return static_cast<uint_type>(static_cast<std::int32_t>(::floor(q)));
#else
    return static_cast<uint_type>(static_cast<std::int32_t>(std::floor(q)));
#endif
  }
  /// Maps 24 high bits of h to [-1, 1).
  GMAPP_HD GMAPP_INLINE static F unit_from_bits(uint_type h) {
    return F(static_cast<std::int32_t>(h >> 8)) * F(1.0 / 8388608.0) - F(1);
  }
};
}  // namespace detail

/// Below this |‖d‖ − (r_a + r)| (m) the float clearance is evaluated again in double: the one
/// threshold of ScalarOps<float>::clearance and of the SIMD loop's (src/exec/simd_ops.hpp).
constexpr float kClearanceInDoubleBelow = 1e-3f;

template <>
struct ScalarOps<float> : detail::ScalarOpsBase<float> {
#if defined(GMAPP_ON_DEVICE)
  GMAPP_HD GMAPP_INLINE static float sqrt(float x) { return ::sqrtf(x); }
#else
  GMAPP_INLINE static float sqrt(float x) { return std::sqrt(x); }
#endif
  /// ‖d‖ − (r_a + r), the signed surface distance, from dist = ‖d‖ in float. Near contact it is a
  /// small difference of large numbers, and float loses it (1 ulp of ‖d‖ is a 1e-4 relative error
  /// at 20 µm clearance, and the 1/d_O² fields amplify it), so where the float value is within 1 mm
  /// of contact it is evaluated again in double and rounded once. The SIMD loop's clearance
  /// (src/exec/simd_ops.hpp) is the same function, lane by lane (the same bits where ‖d‖
  /// is; the AVX2 and AVX-512 loops, built with FMA, may round ‖d‖ differently: test
  /// MinDistance.ScalarAndSimdLoopsAgree). Only pairs near contact take the double path: on the GPU
  /// its double square root and conversions are about a tenth of a listed sphere's instructions,
  /// and taking it for every pair costs 590 against 522 µs a cycle at 100k on the H100
  /// (docs/lab/2026-12-13-rollout-sessions.md).
  GMAPP_HD GMAPP_INLINE static float clearance(float dx, float dy, float dz, float dist, float r_a, float r) {
    const float c = dist - (r_a + r);
    if (!(c < kClearanceInDoubleBelow && c > -kClearanceInDoubleBelow)) return c;
    const double d2 = double(dx) * dx + double(dy) * dy + double(dz) * dz;
#if defined(GMAPP_ON_DEVICE)
    return static_cast<float>(::sqrt(d2) - (double(r_a) + double(r)));
#else
    return static_cast<float>(std::sqrt(d2) - (double(r_a) + double(r)));
#endif
  }
};

template <>
struct ScalarOps<double> : detail::ScalarOpsBase<double> {
#if defined(GMAPP_ON_DEVICE)
  GMAPP_HD GMAPP_INLINE static double sqrt(double x) { return ::sqrt(x); }
#else
  GMAPP_INLINE static double sqrt(double x) { return std::sqrt(x); }
#endif
  GMAPP_HD GMAPP_INLINE static double clearance(double, double, double, double dist, double r_a, double r) {
    return dist - (r_a + r);
  }
};

/// Scalar transcendental functions for host and device (float and double overloads of the C library).
namespace math {
#if defined(GMAPP_ON_DEVICE)
template <class T>
GMAPP_HD GMAPP_INLINE T sin(T a) {
  return ::sin(a);
}
template <class T>
GMAPP_HD GMAPP_INLINE T cos(T a) {
  return ::cos(a);
}
template <class T>
GMAPP_HD GMAPP_INLINE T atan2(T a, T b) {
  return ::atan2(a, b);
}
#else
template <class T>
GMAPP_INLINE T sin(T a) {
  return std::sin(a);
}
template <class T>
GMAPP_INLINE T cos(T a) {
  return std::cos(a);
}
template <class T>
GMAPP_INLINE T atan2(T a, T b) {
  return std::atan2(a, b);
}
#endif
}  // namespace math

/// Free-function spelling of ScalarOps, resolved when the formula is instantiated.
namespace ops {
template <class T>
GMAPP_HD GMAPP_INLINE T sqrt(const T& x) {
  return ScalarOps<T>::sqrt(x);
}
template <class T>
GMAPP_HD GMAPP_INLINE T max(const T& a, const T& b) {
  return ScalarOps<T>::max(a, b);
}
template <class T>
GMAPP_HD GMAPP_INLINE T min(const T& a, const T& b) {
  return ScalarOps<T>::min(a, b);
}
/// m ? a : b, lane by lane. Both a and b are evaluated; NaN in the unselected one is dropped.
template <class T>
GMAPP_HD GMAPP_INLINE T select(const typename ScalarOps<T>::mask_type& m, const T& a, const T& b) {
  return ScalarOps<T>::select(m, a, b);
}
template <class T>
GMAPP_HD GMAPP_INLINE bool any(const typename ScalarOps<T>::mask_type& m) {
  return ScalarOps<T>::any(m);
}
}  // namespace ops

}  // namespace gmapp
