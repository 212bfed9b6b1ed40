// gmapp/planner/agent.hpp — a virtual agent of the multi-agent planner and its point-mass dynamics
// on Spin(3)⋉R³ (paper: "Approach Overview").
//
//   F = f_a + f_r,   f_a = K·log(ξ⁻¹ ξ_g) − D·v,   v̇ = 𝓘 F,
//   v_k = v_{k−1} + ½ δt v̇_k,   ξ_{k+1} = ξ_k exp(δt v_k)
//
// All twists and wrenches here are in the agent's body frame, ordered [angular; linear].
#pragma once

#include <string>

#include "gmapp/exec/query.hpp"
#include "gmapp/math/motor.hpp"

namespace gmapp::planner {

/// K and D of the attractor as linear/angular pairs (K = diag(k_ang·I₃, k_lin·I₃), D likewise).
struct AttractorGains {
  float k_lin = 1.0f;  ///< N/m
  float k_ang = 1.0f;  ///< N·m/rad
  float d_lin = 2.5f;  ///< N·s/m
  float d_ang = 2.5f;  ///< N·m·s/rad
};

/// The inertia tensor 𝓘 = diag(1/J·I₃, 1/m·I₃) (so v̇ = 𝓘 F), and optional speed limits.
struct Inertia {
  float mass = 1.0f;       ///< kg
  float rot_inertia = 1.0f;  ///< kg·m²
  /// Speed limits applied after each velocity update (0 = none). The paper's update has none; the
  /// multi-agent framework's agents clip their speed, and without a limit an agent at ε from a wall
  /// can cross it within one δt. Documented in docs/planner.md.
  float v_max = 0.0f;      ///< m/s
  float w_max = 0.0f;      ///< rad/s
};

/// One virtual agent: a heuristic (with r_a, r_d, k_f, ... in its params) + attractor + inertia.
struct AgentConfig {
  std::string name;
  HeuristicId heuristic = HeuristicId::apf;
  HeuristicParams params = heuristics::Apf::kDefaults;
  AttractorGains gains;
  Inertia inertia;
};

/// Pose ξ and body twist v of an agent.
struct AgentState {
  Motorf pose;
  Twist<float> twist;
};

/// f_a = K·log(ξ⁻¹ ξ_g) − D·v in the body frame. The error uses the shorter of the two rotors of
/// ξ⁻¹ξ_g (canonical()), so an agent never turns the long way round.
GMAPP_HD inline Wrench<float> attractor(const AttractorGains& k, const AgentState& s, const Motorf& goal) {
  const Twist<float> e = s.pose.between(goal).canonical().log();
  return Wrench<float>(e.angular * k.k_ang - s.twist.angular * k.d_ang, e.linear * k.k_lin - s.twist.linear * k.d_lin);
}

/// The force query for this agent in state s.
inline exec::AgentQuery make_query(const AgentConfig& a, const AgentState& s, const Motorf& goal) {
  exec::AgentQuery q;
  q.pose = s.pose;
  q.twist = s.twist;
  q.goal = goal;
  q.heuristic = a.heuristic;
  q.params = a.params;
  return q;
}

/// The velocity half of a step, shared by every robot model: F = f_a + R̃ f_r, v̇ = 𝓘 F,
/// v_k = v_{k−1} + ½ δt v̇_k, then the speed limits. f_a is the attractor (body frame), f_r is in the
/// world frame (as the force engine returns it); the result is the new body twist.
GMAPP_HD inline Twist<float> twist_update(const Inertia& inertia, const AgentState& s, const Wrench<float>& fa,
                                          const Wrench<float>& f_r_world, float dt) {
  const Rotor<float> r_inv = s.pose.rotor.reverse();
  const Vec3<float> f = fa.force + r_inv.rotate(f_r_world.force);
  const Vec3<float> m = fa.torque + r_inv.rotate(f_r_world.torque);
  const Vec3<float> acc_lin = f * (1.0f / inertia.mass);
  const Vec3<float> acc_ang = m * (1.0f / inertia.rot_inertia);
  Twist<float> v(s.twist.angular + acc_ang * (0.5f * dt), s.twist.linear + acc_lin * (0.5f * dt));
  if (inertia.v_max > 0.0f) {
    const float l = norm(v.linear);
    if (l > inertia.v_max) v.linear = v.linear * (inertia.v_max / l);
  }
  if (inertia.w_max > 0.0f) {
    const float l = norm(v.angular);
    if (l > inertia.w_max) v.angular = v.angular * (inertia.w_max / l);
  }
  return v;
}

inline Twist<float> twist_update(const AgentConfig& a, const AgentState& s, const Motorf& goal,
                                 const Wrench<float>& f_r_world, float dt) {
  return twist_update(a.inertia, s, attractor(a.gains, s, goal), f_r_world, dt);
}

/// The point mass's step given the attractor wrench f_a (body frame) and the repulsive wrench f_r
/// (world frame): twist_update, then ξ_{k+1} = ξ_k exp(δt v_k). Split from step_point_mass so that
/// a kernel can compute f_a (which needs no obstacle) while the repulsion is still being summed.
/// (The arm's step is planner/arm_agent.hpp.)
GMAPP_HD inline AgentState integrate_point_mass(const Inertia& inertia, const AgentState& s, const Wrench<float>& fa,
                                                const Wrench<float>& f_r_world, float dt) {
  AgentState n;
  n.twist = twist_update(inertia, s, fa, f_r_world, dt);
  n.pose = s.pose * Motorf::exp(n.twist * dt);
  n.pose.rotor = n.pose.rotor.normalized();  // keep the rotor unit over long rollouts
  return n;
}

/// One integration step given the repulsive wrench f_r (world frame, as the force engine returns).
/// Host and device: the CPU planner, the controller and the CUDA rollout kernel all step with it.
GMAPP_HD inline AgentState step_point_mass(const AttractorGains& gains, const Inertia& inertia, const AgentState& s,
                                           const Motorf& goal, const Wrench<float>& f_r_world, float dt) {
  return integrate_point_mass(inertia, s, attractor(gains, s, goal), f_r_world, dt);
}

inline AgentState step_point_mass(const AgentConfig& a, const AgentState& s, const Motorf& goal,
                                  const Wrench<float>& f_r_world, float dt) {
  return step_point_mass(a.gains, a.inertia, s, goal, f_r_world, dt);
}

}  // namespace gmapp::planner
