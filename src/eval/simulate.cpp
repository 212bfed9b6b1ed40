#include "gmapp/eval/simulate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <thread>

#include "fcl_check.hpp"
#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/registry.hpp"

namespace gmapp::eval {

#if defined(GMAPP_WITH_FCL)
const char* collision_checker() { return "fcl"; }
#else
const char* collision_checker() { return "analytic (built without FCL)"; }
#endif

TrialResult simulate(const Scene& scene, planner::Planner& planner, const SimSettings& cfg, std::vector<CycleTrace>* trace) {
  if (!(cfg.control_rate > 0.0f) || !std::isfinite(cfg.control_rate)) throw Error("simulate: control rate must be > 0");
  if (cfg.plan_period < 0.0f || cfg.goal_tolerance <= 0.0f) throw Error("simulate: plan period >= 0 and goal tolerance > 0");
  if (!(scene.agent_radius > 0.0f) || !std::isfinite(scene.agent_radius))
    throw Error("simulate: the scene's agent radius must be > 0");
  if (!(scene.time_limit > 0.0f) || !std::isfinite(scene.time_limit)) throw Error("simulate: the scene's time limit must be > 0");
  using clock = std::chrono::steady_clock;
  const float dt_c = 1.0f / cfg.control_rate;
  const auto& agents = planner.agents();
  const bool dynamic = scene.dynamic();

  TrialResult res;
  res.l_min = std::numeric_limits<float>::infinity();
  planner.reset();
  // The nearest-neighbour offsets only where an agent reads them (the obstacle heuristics): for a
  // dynamic scene they are most of a sense's cost (26 of 31 ms for Complex's 112k spheres).
  world::SnapshotOptions sense;
  sense.nearest_neighbours = false;
  for (const auto& a : agents) sense.nearest_neighbours = sense.nearest_neighbours || heuristic_info(a.heuristic).uses_neighbour;
  sense.threads = 0;  // between planning cycles: every core is free
  world::SnapshotPtr snap = world::make_snapshot(sample_scene(scene, 0.0f), sense);
  planner.set_world(snap);
  exec::ForceEngine control(exec::cpu_grid.with_threads(1));
  control.set_world(snap);

  const planner::RobotModel& model = planner.settings().robot;
  const bool panda = model.is_panda(), chain = model.is_chain();
  const robot::PandaArm& arm = model.panda;
  planner::RobotState robot;
  robot.agent.pose = scene.start;
  if (panda || chain) {
    const Motorf& a = panda ? arm.base : model.arm->base();
    const Motorf& b = scene.robot_base;
    const float d = std::fabs(a.rotor.w - b.rotor.w) + std::fabs(a.rotor.x - b.rotor.x) + std::fabs(a.rotor.y - b.rotor.y) +
                    std::fabs(a.rotor.z - b.rotor.z) + norm(a.translation - b.translation);
    if (!(d < 1e-6f))
      throw Error(std::string("simulate: the planner's ") + (panda ? "Panda" : "arm") +
                  " base differs from the scene's robot_base");
  }
  if (panda) {
    robot::validate_joints(scene.q_start, "simulate: the scene's q_start");
    robot.joints.q = scene.q_start;
    robot.agent.pose = arm.pose(scene.q_start);
  }
  if (chain) {
    if (scene.arm_q_start.empty()) throw Error("simulate: the scene has no arm_q_start for the planner's chain arm");
    model.arm->validate(scene.arm_q_start, "simulate: the scene's arm_q_start");
    robot.chain.q = scene.arm_q_start;
    robot.agent.pose = model.arm->pose(scene.arm_q_start);
    res.arm_dof = model.arm->joints();
  }
  int in_control = -1;
  float t = 0.0f, last_sense = 0.0f;
  const auto wall0 = clock::now();
  const float r_a = scene.agent_radius;
  // Whole-arm clearance of the Panda at time ts (per tick: a joint moves at most dq_max·δt).
  auto check_arm = [&](float ts) {
    for (const world::Sphere& sp :
         panda ? robot::posed_spheres(robot.joints.q, arm.base) : model.arm->posed_spheres(robot.chain.q)) {
      const float c = distance_to_scene(scene, ts, sp.centre) - sp.radius;
      res.arm_clearance = std::min(res.arm_clearance, c);
      if (c < 0.0f) res.arm_contact = true;
      // With whole-body avoidance the links are the planner's too: their contact fails the trial.
      if (c < 0.0f && chain && model.whole_body.enabled) res.collided = true;
    }
  };
  if (panda || chain) check_arm(0.0f);
  // exec::Policy::tune: before the first timed cycle, so that T_C does not carry it.
  if (planner.tune_pending()) planner.tune(robot, scene.goal);

  std::vector<exec::AgentQuery> link_queries;  // whole-body avoidance of a chain arm
  std::vector<exec::ForceResult> link_answers;
  std::vector<robot::AvoidRow> rows;
  // Advances the controller from t to t_end with agent `a` (-1: hold still).
  auto control_until = [&](float t_end) {
    while (t + 0.5f * dt_c < t_end && !res.collided && !res.success) {
      const Vec3<float> before = robot.agent.pose.translation;
      if (in_control >= 0) {
        exec::AgentQuery q = planner::make_query(agents[in_control], robot.agent, scene.goal);
        const exec::ForceResult f = control.reduce_one(q);
        if (panda) {
          robot.agent = planner::step_panda(agents[in_control], robot.agent, robot.joints, arm, scene.goal, f.wrench, dt_c);
        } else if (chain && model.whole_body.enabled) {
          link_queries.clear();
          planner::add_sphere_queries(*model.arm, robot.chain.q, model.whole_body, link_queries);
          link_answers.resize(link_queries.size());
          if (!link_queries.empty()) control.reduce(link_queries.data(), link_queries.size(), link_answers.data());
          planner::avoid_rows(*model.arm, model.whole_body, link_answers.data(), rows);
          robot.agent =
              planner::step_chain(agents[in_control], robot.agent, robot.chain, *model.arm, scene.goal, f.wrench, dt_c, &rows);
        } else if (chain) {
          robot.agent = planner::step_chain(agents[in_control], robot.agent, robot.chain, *model.arm, scene.goal, f.wrench, dt_c);
        } else {
          robot.agent = planner::step_point_mass(agents[in_control], robot.agent, scene.goal, f.wrench, dt_c);
        }
      }
      t += dt_c;
      if (panda) {
        check_arm(t);
        res.joints.push_back(robot.joints.q);
      }
      if (chain) {
        check_arm(t);
        res.arm_joints.insert(res.arm_joints.end(), robot.chain.q.begin(), robot.chain.q.end());
      }
      // Swept collision check of the control point against the true geometry, sub-sampled at r_a / 4.
      const Vec3<float> after = robot.agent.pose.translation;
      const float len = norm(after - before);
      // A step longer than 100 agent radii is already a failure of the dynamics: cap the sub-steps.
      const float steps_f = std::min(std::ceil(len / (0.25f * r_a)), 400.0f);
      const int sub = std::max(1, static_cast<int>(std::isfinite(steps_f) ? steps_f : 400.0f));
      for (int k = 1; k <= sub; ++k) {
        const float u = static_cast<float>(k) / sub;
        const float ts = t - dt_c + u * dt_c;
        const Vec3<float> ps = before + (after - before) * u;
        const float clear = distance_to_scene(scene, ts, ps) - r_a;
        res.l_min = std::min(res.l_min, clear);
#if defined(GMAPP_WITH_FCL)
        // FCL judges contact; the analytic distance only decides when it is worth asking.
        if (clear < 1e-3f && detail::fcl_collides(scene, ts, ps, r_a)) res.collided = true;
#else
        if (clear < 0.0f) res.collided = true;
#endif
      }
      res.path.push_back(after);
      res.agent.push_back(in_control);
      if (norm(after - scene.goal.translation) <= cfg.goal_tolerance && !res.collided) res.success = true;
      if (cfg.realtime) std::this_thread::sleep_until(wall0 + std::chrono::duration<double>(t));
    }
  };

  while (t < scene.time_limit && !res.collided && !res.success) {
    if (dynamic && t - last_sense >= cfg.sense_period) {
      snap = world::make_snapshot(sample_scene(scene, t), sense);
      planner.set_world(snap);
      control.set_world(snap);
      last_sense = t;
    }
    const float t_start = t;
    const auto w0 = clock::now();
    const planner::PlanResult& plan = planner.plan(robot, scene.goal, t_start);
    const double wall = std::chrono::duration<double>(clock::now() - w0).count();
    res.t_c_ms.push_back(wall * 1e3);
    ++res.cycles;
    if (cfg.on_cycle) cfg.on_cycle(plan, t_start, wall * 1e3);
    if (trace) {
      CycleTrace c;
      c.t = t_start;
      c.wall_ms = wall * 1e3;
      c.best = plan.best;
      c.costs = plan.rollouts.costs;
      for (int a = 0; a < plan.rollouts.agents; ++a) {
        std::vector<Vec3<float>> p;
        for (int k = 0; k < plan.rollouts.steps; ++k) p.push_back(plan.rollouts.pose(a, k).translation);
        c.rollouts.push_back(std::move(p));
      }
      trace->push_back(std::move(c));
    }
    // The plan reaches the controller only after it was computed.
    const float charged = cfg.fixed_plan_time >= 0.0f ? cfg.fixed_plan_time : static_cast<float>(wall);
    control_until(t_start + charged);
    if (res.collided || res.success) break;
    if (plan.best != in_control && in_control >= 0) ++res.switches;
    in_control = plan.best;
    control_until(std::max(t + dt_c, t_start + cfg.plan_period));  // at least one tick a cycle
  }
  res.t_m = t;
  res.timed_out = !res.success && !res.collided;
  return res;
}

}  // namespace gmapp::eval
