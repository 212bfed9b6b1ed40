// gmapp/planner/arm_agent.hpp — an agent whose body is the Panda arm (paper: "Approach Overview",
// robotic arm): the point-mass twist update gives the end-effector's body twist v_k, then
//
//   q̇_k = J⁺(q_k) v_k,   q_{k+1} = q_k + δt q̇_k,   ξ_{k+1} = base · FK(q_{k+1})
//
// with the damped pseudo-inverse and the joint limits of robot::PandaArm (docs/robot.md).
#pragma once

#include "gmapp/planner/agent.hpp"
#include "gmapp/robot/panda.hpp"

namespace gmapp::planner {

/// Which body the agents drive.
enum class RobotKind { point_mass, panda };

struct RobotModel {
  RobotKind kind = RobotKind::point_mass;
  robot::PandaArm panda;  ///< base pose and damping; used when kind == panda

  static RobotModel point_mass() { return RobotModel{}; }
  static RobotModel panda_at(const Motorf& base) {
    RobotModel m;
    m.kind = RobotKind::panda;
    m.panda.base = base;
    return m;
  }
  bool is_panda() const { return kind == RobotKind::panda; }
  const char* name() const { return is_panda() ? "panda" : "pointmass"; }
};

/// The robot's state at the start of a planning cycle or a control tick: the control point's pose
/// and body twist, and for the Panda its joints (ignored for the point mass). For the Panda,
/// agent.pose must be base · FK(joints.q).
struct RobotState {
  AgentState agent;
  robot::PandaState joints;
};

/// One arm step: twist_update (as the point mass), q̇ = arm.resolve(q, v, δt) (damped pseudo-inverse,
/// joint position and velocity limits), q ← q + δt q̇, pose = base · FK(q). The returned twist is
/// v_k, or, when a joint position or velocity limit cut the motion, the body twist the arm achieved,
/// J_b(q) q̇ (anti-windup: the twist does not grow while the arm is held). `joints` is updated in
/// place.
AgentState step_panda(const AgentConfig& a, const AgentState& s, robot::PandaState& joints, const robot::PandaArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt);

}  // namespace gmapp::planner
