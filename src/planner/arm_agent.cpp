#include "gmapp/planner/arm_agent.hpp"

namespace gmapp::planner {

AgentState step_panda(const AgentConfig& a, const AgentState& s, robot::PandaState& joints, const robot::PandaArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt) {
  const Twist<float> v = twist_update(a, s, goal, f_r_world, dt);
  Twist<double> achieved;
  joints = arm.step(joints, Twist<double>(Vec3<double>::cast(v.angular), Vec3<double>::cast(v.linear)), dt, &achieved);
  AgentState n;
  n.pose = arm.pose(joints.q);
  n.twist = Twist<float>(Vec3<float>::cast(achieved.angular), Vec3<float>::cast(achieved.linear));
  return n;
}

}  // namespace gmapp::planner
