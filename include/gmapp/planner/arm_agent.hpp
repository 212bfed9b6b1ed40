// gmapp/planner/arm_agent.hpp — an agent whose body is an arm, the built-in Panda or any chain from
// a URDF (paper: "Approach Overview", robotic arm): the point-mass twist update gives the
// end-effector's body twist v_k, then
//
//   q̇_k = J⁺(q_k) v_k,   q_{k+1} = q_k + δt q̇_k,   ξ_{k+1} = base · FK(q_{k+1})
//
// with the damped pseudo-inverse and the joint limits of robot::PandaArm or robot::ChainArm (one
// rule, docs/robot.md).
#pragma once

#include <memory>
#include <vector>

#include "gmapp/exec/query.hpp"
#include "gmapp/planner/agent.hpp"
#include "gmapp/robot/chain_arm.hpp"
#include "gmapp/robot/panda.hpp"

namespace gmapp::planner {

/// Which body the agents drive.
enum class RobotKind { point_mass, panda, chain };

/// Whole-body avoidance of a chain arm (docs/robot.md, "Whole-body avoidance"): each collision
/// sphere nearer the sphere world than `reach` is pushed away from it, at `speed` · h along the
/// sphere's APF repulsion, with weight `weight` · h², h = 1 − clearance / reach (0 at `reach`, 1 at
/// contact), in one weighted least-squares step with the tool's task; the obstacle cost and the
/// trial's collision judge then see every link sphere too. On by default (the built-in Panda's
/// model, kind == panda, has none: its spheres are reported only).
struct WholeBody {
  bool enabled = true;
  float reach = 0.15f;  ///< m, > 0
  float speed = 0.3f;  ///< m/s at contact, >= 0
  float weight = 1.0f;  ///< at contact, >= 0
};

struct RobotModel {
  RobotKind kind = RobotKind::point_mass;
  WholeBody whole_body;  ///< used when kind == chain
  robot::PandaArm panda;  ///< base pose and damping; used when kind == panda
  /// The arm (its chain, base pose and damping); used when kind == chain, where it must be set.
  std::shared_ptr<const robot::ChainArm> arm;

  static RobotModel point_mass() { return RobotModel{}; }
  static RobotModel panda_at(const Motorf& base) {
    RobotModel m;
    m.kind = RobotKind::panda;
    m.panda.base = base;
    return m;
  }
  /// Any serial arm, e.g. `std::make_shared<robot::ChainArm>(robot::load_urdf(file, options), base)`.
  static RobotModel chain_arm(std::shared_ptr<const robot::ChainArm> arm) {
    RobotModel m;
    m.kind = RobotKind::chain;
    m.arm = std::move(arm);
    return m;
  }
  bool is_panda() const { return kind == RobotKind::panda; }
  bool is_chain() const { return kind == RobotKind::chain; }
  /// Whether the agents drive joints (the Panda or a chain): plans start from a RobotState.
  bool is_arm() const { return kind != RobotKind::point_mass; }
  const char* name() const { return is_panda() ? "panda" : is_chain() ? "urdf" : "pointmass"; }
};

/// The robot's state at the start of a planning cycle or a control tick: the control point's pose
/// and body twist, and for an arm its joints (`joints` for the Panda, `chain` for a chain; ignored
/// otherwise). For an arm, agent.pose must be its base · FK(q).
struct RobotState {
  AgentState agent;
  robot::PandaState joints;
  robot::ChainState chain;
};

/// One arm step: twist_update (as the point mass), q̇ = arm.resolve(q, v, δt) (damped pseudo-inverse,
/// joint position and velocity limits), q ← q + δt q̇, pose = base · FK(q). The returned twist is
/// v_k, or, when a joint position or velocity limit cut the motion, the body twist the arm achieved,
/// J_b(q) q̇ (anti-windup: the twist does not grow while the arm is held). `joints` is updated in
/// place.
AgentState step_panda(const AgentConfig& a, const AgentState& s, robot::PandaState& joints, const robot::PandaArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt);
/// The same step for a chain's arm (robot::ChainArm::step), `joints` updated in place; with
/// `avoid` (whole-body avoidance rows, avoid_rows) the weighted step.
AgentState step_chain(const AgentConfig& a, const AgentState& s, robot::ChainState& joints, const robot::ChainArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt,
                      const std::vector<robot::AvoidRow>* avoid = nullptr);

/// Whole-body avoidance: the force queries of the arm's collision spheres posed at q (APF, r_d =
/// wb.reach, the sphere's radius as r_a), appended to `out`; and, from their answers (one per
/// sphere, in that order), the avoidance rows (spheres nearer than wb.reach) and the smallest
/// clearance of any sphere (+inf where none is within reach).
void add_sphere_queries(const robot::ChainArm& arm, const std::vector<double>& q, const WholeBody& wb,
                        std::vector<exec::AgentQuery>& out);
float avoid_rows(const robot::ChainArm& arm, const WholeBody& wb, const exec::ForceResult* answers,
                 std::vector<robot::AvoidRow>& rows);

}  // namespace gmapp::planner
