// gmapp/exec/query.hpp — one agent's force query and its result.
#pragma once

#include <cstdint>
#include <limits>

#include "gmapp/heuristics/list.hpp"
#include "gmapp/math/motor.hpp"

namespace gmapp::exec {

/// One agent's query. Frames: pose maps the agent's body frame into the world frame; twist is
/// the body-frame velocity [ω; v] (the paper's ξ_{k+1} = ξ_k exp(δt v_k)); goal is a world pose.
struct AgentQuery {
  Motorf pose;
  Twist<float> twist;
  Motorf goal;
  HeuristicId heuristic = HeuristicId::apf;
  HeuristicParams params = heuristics::Apf::kDefaults;
  /// min_distance looks this far (surface distance, m) even where the heuristic's r_d is smaller,
  /// for the planner's obstacle-distance cost. 0 = r_d.
  float distance_cutoff = 0.0f;
};

/// One agent's answer.
struct ForceResult {
  /// Net repulsive wrench f_r in the world frame: the force part is the heuristic's sum (clipped to
  /// f_max when f_max > 0); the torque part is zero (the paper's repulsion is purely linear).
  Wrench<float> wrench;
  /// Smallest signed surface distance ‖p − p_O‖ − (r_a + r_O) over the spheres within
  /// max(r_d, distance_cutoff) (negative: penetration); +infinity when there is none.
  float min_distance = std::numeric_limits<float>::infinity();
  /// Number of spheres within the detection radius (those Algorithm 1 line 8 admits).
  std::uint32_t contributing = 0;
};

}  // namespace gmapp::exec
