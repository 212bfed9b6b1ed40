// src/exec/simd_ops.hpp — ScalarOps for std::experimental::simd packs, so the heuristic
// formulas (written for ScalarOps<T>) instantiate on SIMD packs. Included only by the library's
// SIMD translation units; public headers never include it.
#pragma once

#include <cstdint>
#include <experimental/simd>
#include <type_traits>

#include "gmapp/core/scalar_ops.hpp"

namespace gmapp {

template <class F, class Abi>
struct ScalarOps<std::experimental::simd<F, Abi>> {
  using value_type = std::experimental::simd<F, Abi>;
  using mask_type = typename value_type::mask_type;
  using int_type = std::experimental::rebind_simd_t<std::int32_t, value_type>;
  using uint_type = std::experimental::rebind_simd_t<std::uint32_t, value_type>;

  GMAPP_INLINE static value_type sqrt(const value_type& x) { return std::experimental::sqrt(x); }
  GMAPP_INLINE static value_type max(const value_type& a, const value_type& b) { return std::experimental::max(a, b); }
  GMAPP_INLINE static value_type min(const value_type& a, const value_type& b) { return std::experimental::min(a, b); }
  GMAPP_INLINE static value_type select(const mask_type& m, const value_type& a, const value_type& b) {
    value_type r = b;
    std::experimental::where(m, r) = a;
    return r;
  }
  GMAPP_INLINE static bool any(const mask_type& m) { return std::experimental::any_of(m); }
  /// ‖d‖ − (r_a + r) in F, with the lanes near contact (|clearance| < 1 mm, where F's rounding
  /// of ‖d‖ dominates) re-evaluated in double: ScalarOps<float>::clearance, lane by lane.
  GMAPP_INLINE static value_type clearance(const value_type& dx, const value_type& dy, const value_type& dz,
                                           const value_type& dist, const value_type& r_a, const value_type& r) {
    namespace stdx = std::experimental;
    value_type c = dist - (r_a + r);
    if constexpr (std::is_same_v<F, float>) {
      const mask_type near = stdx::abs(c) < value_type(kClearanceInDoubleBelow);
      if (stdx::any_of(near)) c = refine_clearance(dx, dy, dz, r_a, r, near, c);
    }
    return c;
  }
  // Cold path of clearance(): the near-contact lanes in double. Arguments by value, so that the hot
  // path keeps its packs in registers (a reference would make them live in memory).
  __attribute__((noinline, cold)) static value_type refine_clearance(value_type dx, value_type dy, value_type dz, value_type r_a,
                                                                     value_type r, mask_type near, value_type c) {
    namespace stdx = std::experimental;
    using D = stdx::rebind_simd_t<double, value_type>;
    const D x = stdx::static_simd_cast<D>(dx), y = stdx::static_simd_cast<D>(dy), z = stdx::static_simd_cast<D>(dz);
    const D exact = stdx::sqrt(x * x + y * y + z * z) - (stdx::static_simd_cast<D>(r_a) + stdx::static_simd_cast<D>(r));
    stdx::where(near, c) = stdx::static_simd_cast<value_type>(exact);
    return c;
  }
  GMAPP_INLINE static int count(const mask_type& m) { return std::experimental::popcount(m); }
  GMAPP_INLINE static uint_type quantize(const value_type& x) {
    const value_type c = std::experimental::max(std::experimental::min(x * value_type(F(1024)), value_type(F(1073741824.0))),
                                                value_type(F(-1073741824.0)));
    const value_type f = std::experimental::floor(c);  // as ScalarOps<float>::quantize
    return std::experimental::static_simd_cast<uint_type>(std::experimental::static_simd_cast<int_type>(f));
  }
  GMAPP_INLINE static value_type unit_from_bits(const uint_type& h) {
    const int_type i = std::experimental::static_simd_cast<int_type>(h >> 8);
    return std::experimental::static_simd_cast<value_type>(i) * value_type(F(1.0 / 8388608.0)) - value_type(F(1));
  }
};

}  // namespace gmapp
