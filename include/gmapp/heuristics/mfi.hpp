// gmapp/heuristics/mfi.hpp — Heuristic 2, the magnetic-field-inspired circular field (eqs. 2-3).
//
//   c = ḋ − n̂ (n̂·ḋ)                              (eq. 3, n̂ = d_O/‖d_O‖, towards the obstacle)
//   f = k_f / d_O · (ḋ/‖ḋ‖) × (c × ḋ)             (eq. 2)
// with ḋ the agent's velocity relative to the obstacle and d_O the clamped surface distance of
// Algorithm 1 (eq. 2 prints ‖d‖ − r_O; Algorithm 1 also subtracts r_a and clamps at ε). At zero
// relative velocity the force is zero.
#pragma once

#include "gmapp/heuristics/common.hpp"

namespace gmapp::heuristics {

struct Mfi {
  static constexpr const char* kName = "mfi";
  static constexpr const char* kSummary =
      "magnetic-field-inspired, eqs. (2)-(3): k_f/d_O * v^ x (c x v), c = tangential velocity";
  static constexpr bool kUsesNeighbour = false;
  static constexpr bool kUsesSeed = false;
  static constexpr HeuristicParams kDefaults{1e-2f, 0.3f, 0.02f, 1e-5f, 0.0f, 0};

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>&, const PairGeometry<T>& g) {
    const Vec3<T>& d_dot = a.v;
    const Vec3<T> c = tangential(d_dot, g.n);
    return with_repulsion(a, g, cross(a.v_hat, cross(c, d_dot)) * g.inv_d_o);
  }
};

}  // namespace gmapp::heuristics
