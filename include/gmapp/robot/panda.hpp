// gmapp/robot/panda.hpp — the Franka Emika Panda: kinematic model, forward kinematics, geometric
// Jacobian, damped least-squares resolution of a task-space twist into joint velocities with joint
// position and velocity limits, and a collision-sphere model (docs/robot.md).
//
// Kinematics: Franka's published modified DH parameters (Craig convention). Frame i is
//   T_{i-1,i} = RotX(α_i) · TransX(a_i) · RotZ(θ_i) · TransZ(d_i)
// with the row-i values of PandaModel; frame 8 is the flange (d = 0.107 m, θ = 0). The control
// point (tool centre point, TCP) is Franka Hand's: 0.1034 m beyond the flange along its z axis,
// turned −π/4 about it (Franka's F_T_EE). All poses here are in the robot's base frame unless a
// base pose is given.
//
// Joint-space quantities are double (q is integrated over long horizons); poses handed to the
// planner are Motorf. No Eigen here: the linear algebra lives in src/robot/panda.cpp.
#pragma once

#include <array>
#include <vector>

#include "gmapp/math/motor.hpp"
#include "gmapp/world/primitives.hpp"

namespace gmapp::robot {

constexpr int kPandaJoints = 7;
using JointVector = std::array<double, kPandaJoints>;

/// Franka Emika Panda parameters from Franka's public documentation ("Robot and interface
/// specifications" / "Control parameters": modified DH table, joint position and velocity limits).
struct PandaModel {
  /// Rows 1..7 are the joints, row 8 the flange. Metres and radians.
  static constexpr double a[8] = {0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088, 0.0};
  static constexpr double d[8] = {0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0, 0.107};
  static constexpr double alpha[8] = {0.0,
                                      -1.5707963267948966,
                                      1.5707963267948966,
                                      1.5707963267948966,
                                      -1.5707963267948966,
                                      1.5707963267948966,
                                      1.5707963267948966,
                                      0.0};
  static constexpr double q_min[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  static constexpr double q_max[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  static constexpr double dq_max[7] = {2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100};
  /// Flange → TCP (Franka Hand): TransZ(0.1034) after RotZ(−π/4).
  static constexpr double tcp_offset = 0.1034;
  static constexpr double tcp_yaw = -0.7853981633974483;
};

/// The Panda "ready" configuration (0, −π/4, 0, −3π/4, 0, π/2, π/4) of Franka's examples: TCP at
/// (0.307, 0, 0.487) m, pointing down.
inline constexpr JointVector kPandaReady = {
    0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483};

/// Joint positions and velocities.
struct PandaState {
  JointVector q = kPandaReady;
  JointVector dq{};
};

/// Throws gmapp::Error naming `what` and the joint when q is not finite or outside [q_min, q_max]
/// (a tolerance of 1e-9 rad allows values clamped onto a limit).
void validate_joints(const JointVector& q, const char* what = "q");
/// Throws gmapp::Error naming `what` and the joint when q is not finite.
void check_finite(const JointVector& q, const char* what = "q");

// Kinematics is geometry: FK and the Jacobians accept any finite q (q = 0 itself lies outside the
// limit of joint 4); the arm's motion (PandaArm) and the planner's states enforce the limits.

/// Frames 0..8 in the base frame: index i is Franka's link i (0 = the base itself, 1..7 the joint
/// frames of the DH table), 8 the flange. Throws like check_finite.
std::array<Motord, 9> panda_link_frames(const JointVector& q);
/// The TCP pose in the base frame (double / float). Throws like check_finite.
Motord panda_tcp(const JointVector& q);
Motorf panda_fk(const JointVector& q);

/// A 6×7 Jacobian, row-major, rows [ωx, ωy, ωz, vx, vy, vz] (gmapp's Twist ordering).
struct Jacobian {
  std::array<double, 6 * kPandaJoints> m{};
  double& operator()(int r, int c) { return m[static_cast<std::size_t>(r * kPandaJoints + c)]; }
  double operator()(int r, int c) const { return m[static_cast<std::size_t>(r * kPandaJoints + c)]; }
};

/// Geometric Jacobian in the base frame at the TCP point: [ω; ṗ] = J q̇ with ω the angular velocity
/// and ṗ the velocity of the TCP, both in base coordinates.
Jacobian geometric_jacobian(const JointVector& q);
/// The same rotated into the TCP frame (both blocks by R_TCPᵀ): the body twist of gmapp's agents,
/// for which ξ ← ξ·exp(δt·v) moves the TCP by R v δt and turns it by ω δt in its own frame.
Jacobian body_jacobian(const JointVector& q);
/// J q̇ as a twist.
Twist<double> twist_from(const Jacobian& j, const JointVector& dq);

/// Damped least squares q̇ = Jᵀ(JJᵀ + λ²I)⁻¹ v (no limits). λ >= 0; λ = 0 is the plain
/// pseudo-inverse (the Jacobian must then have full row rank).
JointVector damped_pseudo_inverse(const Jacobian& j, const Twist<double>& v, double lambda);

/// The arm as an agent's body: the base pose in the world and the resolution settings.
struct PandaArm {
  Motorf base;  ///< base frame in the world
  /// λ of the damped pseudo-inverse (rad/s and m/s alike). 0.02 keeps the tracking error below
  /// λ²/σ² (a few % for the Panda's smallest singular values of ~0.1 away from singularities)
  /// and bounds |q̇| by |v|/(2λ) near one; docs/robot.md.
  double damping = 0.02;

  /// Joint velocities that realise the body twist v at q as well as the limits allow, over a step
  /// of dt (docs/robot.md): the damped pseudo-inverse; a joint whose step would leave
  /// [q_min, q_max] is moved exactly onto its limit and the rest re-solved for the remaining
  /// twist; then q̇ is scaled down uniformly so that |q̇_i| <= dq_max_i.
  JointVector resolve(const JointVector& q, const Twist<double>& v, double dt) const;
  /// One step: q̇ = resolve(q, v, dt), q ← clamp(q + dt q̇). Returns the new state; `achieved`
  /// (if not null) receives the body twist J_b(q) q̇ the arm actually moves with, `limited` (if not
  /// null) whether a position or velocity limit cut the motion (damping alone does not count).
  PandaState step(const PandaState& s, const Twist<double>& v, double dt, Twist<double>* achieved = nullptr,
                  bool* limited = nullptr) const;
  /// TCP pose in the world: base · FK(q).
  Motorf pose(const JointVector& q) const;
};

/// One collision sphere of the arm, in the frame of `link` (0..8 as panda_link_frames; 9 is the
/// Franka Hand frame, the flange turned by −π/4 about z).
struct LinkSphere {
  int link;
  Vec3<float> centre;
  float radius;
};
/// The arm's collision spheres: an approximate, own fit to the Panda's link and hand geometry in the
/// spirit of the public cuRobo / MoveIt sphere models (docs/robot.md lists them).
const std::vector<LinkSphere>& panda_collision_spheres();
/// The spheres posed by FK in the world (base · frame · centre). Throws like check_finite.
std::vector<world::Sphere> posed_spheres(const JointVector& q, const Motorf& base = Motorf());

}  // namespace gmapp::robot
