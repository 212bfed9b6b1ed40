// gmapp/heuristics/goal_obstacle.hpp — circular field with the goal-obstacle current:
//   c = normalize(g − n̂(n̂·g)) + normalize(n̂(n̂·o) − o),  then r = normalize(c × n̂),
//   ĉ = normalize(n̂ × r), as the obstacle heuristic does.
#pragma once

#include "gmapp/heuristics/common.hpp"

namespace gmapp::heuristics {

struct GoalObstacleCurrent {
  static constexpr const char* kName = "goal_obstacle";
  static constexpr const char* kSummary = "circular field, current = unit goal current + unit obstacle current";
  static constexpr bool kUsesNeighbour = true;
  static constexpr bool kUsesSeed = false;
  static constexpr HeuristicParams kDefaults{1e-2f, 0.3f, 0.02f, 1e-5f, 0.0f, 0, 0.0f};

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
    const Vec3<T> goal_c = soft_unit(tangential(a.g - a.p, g.n), a.g_norm);
    const Vec3<T> obst_c = soft_unit(-tangential(s.nn, g.n), norm(s.nn));
    return with_repulsion(a, g, circular_field(a, g, current_from(goal_c + obst_c, g.n, T(2))));
  }
  /// A far-field aggregate (has_aggregate_force): s.nn is the mean unit offset, whose norm scales
  /// the obstacle current (the members' obstacle currents cancel where their neighbours disagree;
  /// their goal currents agree).
  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> aggregate_force(const AgentView<T>& a, const SphereView<T>& s, const PairGeometry<T>& g) {
    const T k = norm(s.nn);
    const Vec3<T> goal_c = soft_unit(tangential(a.g - a.p, g.n), a.g_norm);
    const Vec3<T> obst_c = soft_unit(-tangential(s.nn, g.n), k) * k;
    return with_repulsion(a, g, circular_field(a, g, current_from(goal_c + obst_c, g.n, T(2))));
  }
};

}  // namespace gmapp::heuristics
