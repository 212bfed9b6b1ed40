// gmapp/heuristics/fixed.hpp — circular field with one seeded current per agent (a deviation from
// the paper's set, docs/heuristics.md "fixed"):
//   r = ĝ × u,  ĉ = soft_unit(n̂ × r),
// u the agent's unit vector drawn from its seed alone (obstacle_random_vector at the origin), the
// same for every obstacle. The random heuristic draws a vector per obstacle; over a large flat wall
// those average out and the agent meets the wall head-on. With one u the currents of all spheres
// agree (in front of a wall normal to ĝ, ĉ ≈ −(u − ĝ(ĝ·u))), so the agent keeps one rotation
// direction and slides along the wall instead.
#pragma once

#include "gmapp/heuristics/common.hpp"
#include "gmapp/heuristics/random.hpp"

namespace gmapp::heuristics {

struct FixedCurrent {
  static constexpr const char* kName = "fixed";
  static constexpr const char* kSummary = "circular field, one seeded current per agent (the same for every obstacle)";
  static constexpr bool kUsesNeighbour = false;
  static constexpr bool kUsesSeed = true;
  static constexpr HeuristicParams kDefaults{1e-2f, 0.3f, 0.02f, 1e-5f, 0.0f, 0, 0.0f};

  /// The agent's vector u (unit; zero only for a degenerate hash).
  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> agent_vector(const typename ScalarOps<T>::uint_type& seed) {
    return obstacle_random_vector(Vec3<T>(T(0), T(0), T(0)), seed);
  }

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>&, const PairGeometry<T>& g) {
    const Vec3<T> r = cross(a.g_hat, agent_vector<T>(a.seed));
    return with_repulsion(a, g, circular_field(a, g, soft_unit(cross(g.n, r), T(1))));
  }
};

}  // namespace gmapp::heuristics
