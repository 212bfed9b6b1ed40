// gmapp/heuristics/obstacle.hpp — circular field with the nearest-obstacle current:
//   o = p_nn − p_O,  c₀ = n̂ (n̂·o) − o,  r = normalize(c₀ × n̂),  ĉ = normalize(n̂ × r),
// so the agent swirls around the obstacle on the side away from its nearest neighbour.
#pragma once

#include "gmapp/heuristics/common.hpp"

namespace gmapp::heuristics {

struct ObstacleCurrent {
  static constexpr const char* kName = "obstacle";
  static constexpr const char* kSummary = "circular field, current away from the obstacle's nearest neighbour";
  static constexpr bool kUsesNeighbour = true;
  static constexpr bool kUsesSeed = false;
  static constexpr HeuristicParams kDefaults{1e-2f, 0.3f, 0.02f, 1e-5f, 0.0f, 0, 0.0f};

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
    const Vec3<T> c0 = -tangential(s.nn, g.n);
    return with_repulsion(a, g, circular_field(a, g, current_from(c0, g.n, norm(s.nn))));
  }
  /// A far-field aggregate (has_aggregate_force): s.nn is the mean unit offset; the currents of
  /// members whose neighbours lie in other directions cancel, so the force scales with its norm.
  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> aggregate_force(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
    return force(a, s, g) * norm(s.nn);
  }
};

}  // namespace gmapp::heuristics
