#include "gmapp/planner/arm_agent.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gmapp::planner {

namespace {

/// The arm step of either arm (PandaArm, ChainArm: the same interface), `joints` updated in place;
/// `step(joints, v, achieved, limited)` is the arm's step at this v.
template <class Arm, class Joints, class Step>
AgentState step_arm(const AgentConfig& a, const AgentState& s, Joints& joints, const Arm& arm, const Motorf& goal,
                    const Wrench<float>& f_r_world, float dt, const Step& step) {
  const Twist<float> v = twist_update(a, s, goal, f_r_world, dt);
  Twist<double> achieved;
  bool limited = false;
  joints = step(Twist<double>(Vec3<double>::cast(v.angular), Vec3<double>::cast(v.linear)), &achieved, &limited);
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
  return step_arm(a, s, joints, arm, goal, f_r_world, dt,
                  [&](const Twist<double>& v, Twist<double>* ach, bool* lim) { return arm.step(joints, v, dt, ach, lim); });
}

AgentState step_chain(const AgentConfig& a, const AgentState& s, robot::ChainState& joints, const robot::ChainArm& arm,
                      const Motorf& goal, const Wrench<float>& f_r_world, float dt, const std::vector<robot::AvoidRow>* avoid) {
  return step_arm(a, s, joints, arm, goal, f_r_world, dt, [&](const Twist<double>& v, Twist<double>* ach, bool* lim) {
    return avoid ? arm.step(joints, v, dt, *avoid, ach, lim) : arm.step(joints, v, dt, ach, lim);
  });
}

void add_sphere_queries(const robot::ChainArm& arm, const std::vector<double>& q, const WholeBody& wb,
                        std::vector<exec::AgentQuery>& out) {
  for (const world::Sphere& sp : arm.posed_spheres(q)) {
    exec::AgentQuery query;
    query.pose = Motorf::from_translation(sp.centre);
    query.goal = query.pose;
    query.heuristic = HeuristicId::apf;
    query.params.k_f = 1.0f;
    query.params.r_d = wb.reach;
    query.params.r_a = sp.radius;
    out.push_back(query);
  }
}

float avoid_rows(const robot::ChainArm& arm, const WholeBody& wb, const exec::ForceResult* answers,
                 std::vector<robot::AvoidRow>& rows) {
  rows.clear();
  float nearest = std::numeric_limits<float>::infinity();
  const Rotor<float> to_base = arm.base().rotor.reverse();
  for (std::size_t i = 0; i < arm.spheres().size(); ++i) {
    const exec::ForceResult& r = answers[i];
    nearest = std::min(nearest, r.min_distance);
    const float h = std::clamp(1.0f - r.min_distance / wb.reach, 0.0f, 1.0f);
    const Vec3<float> f = r.wrench.force;
    const float len = norm(f);
    if (!(h > 0.0f) || !(len > 0.0f) || !std::isfinite(len)) continue;
    const Vec3<float> away = to_base.rotate(f * (1.0f / len));
    rows.push_back({static_cast<int>(i), Vec3<double>::cast(away * (wb.speed * h)), static_cast<double>(wb.weight * h * h)});
  }
  return nearest;
}

}  // namespace gmapp::planner
