#include "gmapp/planner/arm_agent.hpp"

namespace gmapp::planner {

namespace {

/// The arm step of either arm (PandaArm, ChainArm: the same interface), `joints` updated in place.
template <class Arm, class Joints>
AgentState step_arm(const AgentConfig& a, const AgentState& s, Joints& joints, const Arm& arm, const Motorf& goal,
                    const Wrench<float>& f_r_world, float dt) {
  const Twist<float> v = twist_update(a, s, goal, f_r_world, dt);
  Twist<double> achieved;
  bool limited = false;
  joints = arm.step(joints, Twist<double>(Vec3<double>::cast(v.angular), Vec3<double>::cast(v.linear)), dt, &achieved, &limited);
  AgentState n;
  n.pose = arm.pose(joints.q);
  // Anti-windup only where a limit held the arm back: feeding back the damped pseudo-inverse's small
  // tracking error every step would act as extra, direction-dependent damping (measured: the TCP
  // then drifts off the point mass's path by centimetres over a few seconds; docs/robot.md).
  n.twist = limited ? Twist<float>(Vec3<float>::cast(achieved.angular), Vec3<float>::cast(achieved.linear)) : v;
  return n;
}

}  // namespace

AgentState step_panda(const AgentConfig& a, const AgentState& s, robot::PandaState& joints, const robot::PandaArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt) {
  return step_arm(a, s, joints, arm, goal, f_r_world, dt);
}

AgentState step_chain(const AgentConfig& a, const AgentState& s, robot::ChainState& joints, const robot::ChainArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt) {
  return step_arm(a, s, joints, arm, goal, f_r_world, dt);
}

}  // namespace gmapp::planner
