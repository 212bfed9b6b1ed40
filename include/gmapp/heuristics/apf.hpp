// gmapp/heuristics/apf.hpp — Heuristic 1, the artificial potential field (paper eq. 1).
//
// Reading of eq. 1 (docs/heuristics.md): the magnitudes use the clamped surface distance d_O, the
// same quantity Algorithm 1 tests against r_d, so the force is Khatib's gradient
//   f = k_f (1/d_O − 1/r_d) (1/d_O²) d̂,   d̂ = (p − p_O)/‖p − p_O‖,
// repulsive for every d_O < r_d and continuous (zero) at the cutoff. Read literally with the centre
// distance ‖d‖, the bracket turns negative (attractive) just inside the cutoff.
#pragma once

#include "gmapp/heuristics/common.hpp"

namespace gmapp::heuristics {

struct Apf {
  static constexpr const char* kName = "apf";
  static constexpr const char* kSummary = "artificial potential field, eq. (1): k_f (1/d_O - 1/r_d) / d_O^2 along p - p_O";
  static constexpr bool kUsesNeighbour = false;
  static constexpr bool kUsesSeed = false;
  static constexpr HeuristicParams kDefaults{1e-3f, 0.3f, 0.02f, 1e-5f, 0.0f, 0};

  template <class T>
  GMAPP_HD GMAPP_INLINE static Vec3<T> force(const AgentView<T>& a, const SphereView<T>&, const PairGeometry<T>& g) {
    return apf_term(a, g) * a.k_f;
  }
};

}  // namespace gmapp::heuristics
