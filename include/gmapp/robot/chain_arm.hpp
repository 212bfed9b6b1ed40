// gmapp/robot/chain_arm.hpp — any serial arm from its chain (robot::load_urdf) as an agent's body:
// forward kinematics of its tip, the tip's body Jacobian, and the damped least-squares resolution
// of a body twist into joint velocities with the joint position and velocity limits (docs/robot.md,
// "Arm motion"): the same resolution, in one definition, as the built-in Panda's (PandaArm), for
// chains of up to kMaxChainJoints joints.
//
//   const robot::UrdfRobot ur5 = robot::load_urdf("ur5_robot.urdf", {.tip = "tool0"});
//   const robot::ChainArm arm(ur5);
//   robot::ChainState s{q0};
//   s = arm.step(s, twist, 0.01);        // q̇ from the twist, limits applied, q integrated
//
// The control point is the origin of the chain's last link (the URDF tip); poses are in the world
// (base · FK) where a base pose is given, joint quantities in double.
#pragma once

#include <string>
#include <vector>

#include "gmapp/math/motor.hpp"
#include "gmapp/robot/chain.hpp"
#include "gmapp/world/primitives.hpp"

namespace gmapp::robot {

struct UrdfRobot;

/// Joint positions and velocities of a ChainArm (one entry a movable joint, base to tip).
struct ChainState {
  std::vector<double> q;
  std::vector<double> dq;  ///< empty reads as zeros
};

/// A collision sphere of the arm in the frame of chain link `link` (UrdfRobot::spheres).
struct ArmSphere {
  int link = 0;
  Vec3<double> centre;
  double radius = 0;
};

/// What whole-body avoidance asks of one collision sphere (ChainArm::step): sphere `sphere` (an
/// index into ChainArm::spheres()) should move along `velocity`'s direction at its length (base
/// frame, m/s; along the obstacle it stays free), a wish of `weight` (>= 0) beside the tool's
/// task, whose rows weigh 1.
struct AvoidRow {
  int sphere = 0;
  Vec3<double> velocity;
  double weight = 0;
};

class ChainArm {
 public:
  /// The arm of `chain` with its joints named `joint_names` (base to tip; for messages), its base
  /// at `base` in the world and the pseudo-inverse's damping λ (>= 0). Throws gmapp::Error for a
  /// chain without movable joints, a joint whose velocity limit is not > 0 or whose position
  /// limits are not ordered, a name list of the wrong length, a non-finite base or damping.
  ChainArm(const Chain<double>& chain, std::vector<std::string> joint_names, const Motorf& base = Motorf(),
           double damping = 0.02);
  /// The arm of a robot read from its URDF (its chain, joint names and collision spheres).
  explicit ChainArm(const UrdfRobot& robot, const Motorf& base = Motorf(), double damping = 0.02);

  /// The arm's collision spheres (link frames). Throws gmapp::Error for a link not on the chain or
  /// a radius that is not a positive finite number, naming the sphere.
  void set_spheres(std::vector<ArmSphere> spheres);
  const std::vector<ArmSphere>& spheres() const { return spheres_; }
  /// The spheres in the world at q: base · frame(link) · centre. Throws like validate.
  std::vector<world::Sphere> posed_spheres(const std::vector<double>& q) const;

  int joints() const { return chain_.num_joints; }
  const Chain<double>& chain() const { return chain_; }
  const Motorf& base() const { return base_; }
  double damping() const { return damping_; }

  /// Throws gmapp::Error naming `what` and the joint when q has the wrong length, is not finite or
  /// is outside the limits (a tolerance of 1e-9 allows values clamped onto a limit).
  void validate(const std::vector<double>& q, const char* what = "q") const;
  /// The tip's pose in the base frame (double) and in the world (base · tip, float).
  Motord tip(const std::vector<double>& q) const;
  Motorf pose(const std::vector<double>& q) const;
  /// The tip's body Jacobian (6 × joints(), rows [ω; v] in the tip's frame): the body twist of
  /// gmapp's agents, for which ξ ← ξ·exp(δt·v) moves the tip by R v δt.
  ChainJacobian<double> body_jacobian(const std::vector<double>& q) const;
  /// Joint velocities that realise the body twist v at q as well as the limits allow over a step
  /// of dt (the PandaArm rule: damped pseudo-inverse; a joint that would leave its range moved
  /// exactly onto its limit and the rest re-solved; then one factor for the velocity limits).
  std::vector<double> resolve(const std::vector<double>& q, const Twist<double>& v, double dt) const;
  /// One step: q̇ = resolve(q, v, dt), q ← clamp(q + dt q̇). `achieved` (if not null) receives the
  /// body twist J_b(q) q̇, `limited` (if not null) whether a position or velocity limit cut it.
  ChainState step(const ChainState& s, const Twist<double>& v, double dt, Twist<double>* achieved = nullptr,
                  bool* limited = nullptr) const;
  /// The step with whole-body avoidance (docs/robot.md, "Whole-body avoidance"): one weighted
  /// least-squares problem over the tool's body twist (six rows, weight 1) and each row of
  /// `avoid` (one row: the sphere centre's velocity along the row's direction through its point
  /// Jacobian, at its weight), damped by λ, under the same limit rule. Rows of weight 0 drop out; with none left it
  /// is step() above, bit for bit. Throws like step() and for a row naming no sphere, a non-finite
  /// velocity or a weight that is not finite and >= 0.
  ChainState step(const ChainState& s, const Twist<double>& v, double dt, const std::vector<AvoidRow>& avoid,
                  Twist<double>* achieved = nullptr, bool* limited = nullptr) const;

 private:
  void check_step(const std::vector<double>& q, const Twist<double>& v, double dt) const;
  Chain<double> chain_;
  std::vector<std::string> names_;
  std::vector<ArmSphere> spheres_;
  Motorf base_;
  double damping_;
};

}  // namespace gmapp::robot
