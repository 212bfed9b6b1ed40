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
  float mass = 1.0f;  ///< kg
  float rot_inertia = 1.0f;  ///< kg·m²
  /// Speed limits applied after each velocity update (0 = none). The paper's update has none; the
  /// multi-agent framework's agents clip their speed, and without a limit an agent at ε from a wall
  /// can cross it within one δt. Documented in docs/planner.md.
  float v_max = 0.0f;  ///< m/s
  float w_max = 0.0f;  ///< rad/s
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

/// The force half of the attractor: the translation part of log(ξ⁻¹ ξ_g) (the paper's log keeps
/// the translation of ξ⁻¹ξ_g as it is, and canonical() changes only the rotor's sign), so it needs
/// no logarithm: K_lin·t(ξ⁻¹ξ_g) − D_lin·v.
GMAPP_HD inline Vec3<float> attractor_force(const AttractorGains& k, const AgentState& s, const Motorf& goal) {
  return s.pose.between(goal).translation * k.k_lin - s.twist.linear * k.d_lin;
}

/// f_a = K·log(ξ⁻¹ ξ_g) − D·v in the body frame. The error uses the shorter of the two rotors of
/// ξ⁻¹ξ_g (canonical()), so an agent never turns the long way round. Its torque depends on the
/// rotors and the angular velocity only; its force is attractor_force.
GMAPP_HD inline Wrench<float> attractor(const AttractorGains& k, const AgentState& s, const Motorf& goal) {
  const Twist<float> e = s.pose.between(goal).canonical().log();
  return Wrench<float>(e.angular * k.k_ang - s.twist.angular * k.d_ang, attractor_force(k, s, goal));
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
/// world frame (as the force engine returns it); the result is the new body twist. The angular and
/// the linear halves are separate functions (the angular one needs only the torque, which the
/// paper's repulsion never has, so a kernel computes it before the obstacle force is known).
GMAPP_HD inline Vec3<float> angular_update(const Inertia& inertia, const AgentState& s, const Vec3<float>& fa_torque,
                                           const Vec3<float>& torque_r_world) {
  const Vec3<float> m = fa_torque + s.pose.rotor.reverse().rotate(torque_r_world);
  const Vec3<float> acc_ang = m * (1.0f / inertia.rot_inertia);
  return acc_ang;
}
GMAPP_HD inline Vec3<float> clip_speed(const Vec3<float>& v, float limit) {
  if (limit > 0.0f) {
    const float l = norm(v);
    if (l > limit) return v * (limit / l);
  }
  return v;
}
GMAPP_HD inline Vec3<float> angular_velocity(const Inertia& inertia, const AgentState& s, const Vec3<float>& fa_torque,
                                             const Vec3<float>& torque_r_world, float dt) {
  return clip_speed(s.twist.angular + angular_update(inertia, s, fa_torque, torque_r_world) * (0.5f * dt), inertia.w_max);
}
GMAPP_HD inline Vec3<float> linear_velocity(const Inertia& inertia, const AgentState& s, const Vec3<float>& fa_force,
                                            const Vec3<float>& force_r_world, float dt) {
  const Vec3<float> f = fa_force + s.pose.rotor.reverse().rotate(force_r_world);
  const Vec3<float> acc_lin = f * (1.0f / inertia.mass);
  return clip_speed(s.twist.linear + acc_lin * (0.5f * dt), inertia.v_max);
}
GMAPP_HD inline Twist<float> twist_update(const Inertia& inertia, const AgentState& s, const Wrench<float>& fa,
                                          const Wrench<float>& f_r_world, float dt) {
  return Twist<float>(angular_velocity(inertia, s, fa.torque, f_r_world.torque, dt),
                      linear_velocity(inertia, s, fa.force, f_r_world.force, dt));
}

inline Twist<float> twist_update(const AgentConfig& a, const AgentState& s, const Motorf& goal, const Wrench<float>& f_r_world,
                                 float dt) {
  return twist_update(a.inertia, s, attractor(a.gains, s, goal), f_r_world, dt);
}

/// The point mass's step given the attractor wrench f_a (body frame) and the repulsive wrench f_r
/// (world frame): twist_update, then ξ_{k+1} = ξ_k exp(δt v_k) with exp(ω, v) = (R(ω), v), so the
/// new rotor R_k R(δt ω_k) depends on the torques only and the new translation t_k + R_k δt v_k on
/// the forces. The two halves are separate so that a kernel can compute f_a and the rotor (which
/// need no obstacle) while the repulsion is still being summed; integrate_point_mass is the two in
/// one, with the same arithmetic. (The arm's step is planner/arm_agent.hpp.)
struct PointMassHalfStep {
  Vec3<float> angular;  ///< ω_k
  Rotor<float> rotor;  ///< R_{k+1}, normalised
};
GMAPP_HD inline PointMassHalfStep rotate_point_mass(const Inertia& inertia, const AgentState& s, const Vec3<float>& fa_torque,
                                                    const Vec3<float>& torque_r_world, float dt) {
  PointMassHalfStep h;
  h.angular = angular_velocity(inertia, s, fa_torque, torque_r_world, dt);
  h.rotor = (s.pose.rotor * Rotor<float>::from_rotation_vector(h.angular * dt)).normalized();  // keep it unit
  return h;
}
GMAPP_HD inline AgentState translate_point_mass(const Inertia& inertia, const AgentState& s, const PointMassHalfStep& h,
                                                const Vec3<float>& fa_force, const Vec3<float>& force_r_world, float dt) {
  AgentState n;
  n.twist = Twist<float>(h.angular, linear_velocity(inertia, s, fa_force, force_r_world, dt));
  n.pose = Motorf(h.rotor, s.pose.translation + s.pose.rotor.rotate(n.twist.linear * dt));
  return n;
}
/// The point mass's rotor half of every step of a rollout from `start`, ahead of time: the rotation
/// never feels the obstacles (the repulsion has no torque) and the attractor's torque reads only
/// the rotors and the angular velocity, so the whole angular trajectory follows from the start and
/// the goal. out[k] = rotate_point_mass at step k (k < steps − 1), exactly as a rollout computes it
/// step by step. The GPU rollouts take it from the host.
inline void point_mass_rotor_halves(const AttractorGains& gains, const Inertia& inertia, const AgentState& start,
                                    const Motorf& goal, float dt, int steps, PointMassHalfStep* out) {
  AgentState a = start;
  const Vec3<float> no_torque;
  for (int k = 0; k + 1 < steps; ++k) {
    out[k] = rotate_point_mass(inertia, a, attractor(gains, a, goal).torque, no_torque, dt);
    a.pose.rotor = out[k].rotor;
    a.twist.angular = out[k].angular;
  }
}

GMAPP_HD inline AgentState integrate_point_mass(const Inertia& inertia, const AgentState& s, const Wrench<float>& fa,
                                                const Wrench<float>& f_r_world, float dt) {
  return translate_point_mass(inertia, s, rotate_point_mass(inertia, s, fa.torque, f_r_world.torque, dt), fa.force,
                              f_r_world.force, dt);
}

/// One integration step given the repulsive wrench f_r (world frame, as the force engine returns).
/// Host and device: the CPU planner, the controller and the CUDA rollout kernel all step with it.
GMAPP_HD inline AgentState step_point_mass(const AttractorGains& gains, const Inertia& inertia, const AgentState& s,
                                           const Motorf& goal, const Wrench<float>& f_r_world, float dt) {
  return integrate_point_mass(inertia, s, attractor(gains, s, goal), f_r_world, dt);
}

inline AgentState step_point_mass(const AgentConfig& a, const AgentState& s, const Motorf& goal, const Wrench<float>& f_r_world,
                                  float dt) {
  return step_point_mass(a.gains, a.inertia, s, goal, f_r_world, dt);
}

}  // namespace gmapp::planner
