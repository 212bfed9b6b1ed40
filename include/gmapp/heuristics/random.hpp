// gmapp/heuristics/random.hpp — circular field with a random current:
//   r = ĝ × r_i,  ĉ = normalize(n̂ × r),
// r_i a unit vector drawn per obstacle from an integer hash of (seed, the obstacle centre quantised
// to 1/1024 m). The hash is exact in float, double, SIMD and CUDA, so r_i is the same on every
// backend and stable for an obstacle that does not move, across world snapshots.
#pragma once

#include "gmapp/heuristics/common.hpp"

namespace gmapp::heuristics {

namespace detail {
template <class U>
GMAPP_HD GMAPP_INLINE U hash_mix(U h) {
  h ^= h >> 16;
  h *= 0x7feb352du;
  h ^= h >> 15;
  h *= 0x846ca68bu;
  h ^= h >> 16;
  return h;
}
}  // namespace detail

/// The seeded per-obstacle random vector r_i (uniform in [−1,1]³, normalised; zero if degenerate).
template <class T>
GMAPP_HD GMAPP_INLINE Vec3<T> obstacle_random_vector(const Vec3<T>& c, const typename ScalarOps<T>::uint_type& seed) {
  using Ops = ScalarOps<T>;
  using U = typename Ops::uint_type;
  U h = detail::hash_mix<U>(Ops::quantize(c.x) ^ seed);
  h = detail::hash_mix<U>(h ^ Ops::quantize(c.y));
  h = detail::hash_mix<U>(h ^ Ops::quantize(c.z));
  const Vec3<T> r(Ops::unit_from_bits(detail::hash_mix<U>(h ^ U(0x68e31da4u))),
                  Ops::unit_from_bits(detail::hash_mix<U>(h ^ U(0xb5297a4du))),
                  Ops::unit_from_bits(detail::hash_mix<U>(h ^ U(0x1b56c4e9u))));
  return normalize_or_zero(r, T(1e-6f));
}

struct RandomCurrent {
  static constexpr const char* kName = "random";
  static constexpr const char* kSummary = "circular field, current from a seeded random vector per obstacle";
  static constexpr bool kUsesNeighbour = false;
  static constexpr bool kUsesSeed = true;
  static constexpr HeuristicParams kDefaults{1e-2f, 0.3f, 0.02f, 1e-5f, 0.0f, 0, 0.0f};
  /// r_i depends on the sphere and the seed only (kSphereTerm, heuristics/common.hpp).
  static constexpr bool kSphereTerm = true;

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> sphere_term(const AgentView<T>& a, const SphereView<T>& s) {
    return obstacle_random_vector(s.c, a.seed);
  }
  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force_with(const AgentView<T>& a, const PairGeometry<T>& g, const Vec3<T>& r_i) {
    const Vec3<T> r = cross(a.g_hat, r_i);
    return with_repulsion(a, g, circular_field(a, g, soft_unit(cross(g.n, r), T(1))));
  }
  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
    return force_with(a, g, sphere_term(a, s));
  }
  /// A far-field aggregate (has_aggregate_force): s.nn is the mean of the members' vectors r_i
  /// (for this agent's seed); the members' currents add as their vectors do.
  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> aggregate_force(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
    const T k = norm(s.nn);
    return force_with(a, g, s.nn * (T(1) / ops::max(k, tiny<T>()))) * k;
  }
};

}  // namespace gmapp::heuristics
