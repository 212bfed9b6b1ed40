// gmapp/heuristics/goal.hpp — circular field with the goal current of the multi-agent framework:
//   ĉ = normalize(g − n̂ (n̂·g)),  g = p_goal − p;   f = k_f / d_O² · v̂ × (ĉ × v̂).
#pragma once

#include "gmapp/heuristics/common.hpp"

namespace gmapp::heuristics {

struct GoalCurrent {
  static constexpr const char* kName = "goal";
  static constexpr const char* kSummary = "circular field, current = goal direction tangent to the obstacle";
  static constexpr bool kUsesNeighbour = false;
  static constexpr bool kUsesSeed = false;
  static constexpr HeuristicParams kDefaults{1e-2f, 0.3f, 0.02f, 1e-5f, 0.0f, 0, 0.0f};

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>&, const PairGeometry<T>& g) {
    const Vec3<T> c_hat = soft_unit(tangential(a.g - a.p, g.n), a.g_norm);
    return with_repulsion(a, g, circular_field(a, g, c_hat));
  }
};

}  // namespace gmapp::heuristics
