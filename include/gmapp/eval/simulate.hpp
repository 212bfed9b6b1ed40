// gmapp/eval/simulate.hpp — closed-loop simulation of planner + controller against a scene.
//
// Simulated clock. A planning cycle starts from the robot state at time t with the world sensed at
// t (the true geometry sampled to spheres); its measured wall time W is charged to the clock, so
// its choice reaches the controller only at t + W (with --realtime the loop also sleeps to keep
// pace). Between, the controller keeps steering with the agent chosen before, at its own rate:
// each tick queries the force for the current pose with that agent's configuration and integrates
// one step. Collisions are judged against the true geometry, swept between ticks.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "gmapp/eval/scene.hpp"
#include "gmapp/planner/planner.hpp"

namespace gmapp::eval {

struct SimSettings {
  float control_rate = 100.0f;  ///< Hz
  float plan_period = 0.02f;  ///< s: a planning cycle starts at most this often (0 = back to back)
  float goal_tolerance = 0.10f;  ///< m
  bool realtime = false;  ///< pace the loop to wall time
  float sense_period = 1.0f / 30.0f;  ///< s between world updates of a dynamic scene (a 30 FPS camera; 0 = every cycle)
  /// When >= 0, charge this planning time (s) to the clock instead of the measured wall time, so a
  /// trial is reproducible bit for bit (tests, comparisons across machines).
  float fixed_plan_time = -1.0f;
  /// Called after every planning cycle (when set) with its plan, the simulated time it started at
  /// and its wall time, ms: for progress lines and traces that keep only part of each cycle.
  std::function<void(const planner::PlanResult& plan, float t, double wall_ms)> on_cycle;
};

struct TrialResult {
  bool success = false;
  bool collided = false;
  bool timed_out = false;
  float t_m = 0.0f;  ///< motion time until the goal (or the end), s
  float l_min = 0.0f;  ///< minimum clearance to the true geometry over the motion, m
  int switches = 0;  ///< N_sw
  int cycles = 0;
  std::vector<double> t_c_ms;  ///< wall time of each planning cycle
  std::vector<Vec3<float>> path;  ///< the executed positions, one per control tick
  std::vector<int> agent;  ///< agent in control at each tick (-1 before the first plan)
  /// Arms only: the minimum over the control ticks (and the start) of the whole-arm clearance,
  /// min over the posed collision spheres of (distance to the true geometry − radius), m; +inf for
  /// the point mass. Reported, not judged: success and `collided` concern the end-effector sphere.
  float arm_clearance = std::numeric_limits<float>::infinity();
  bool arm_contact = false;  ///< arms: some link sphere touched the true geometry
  std::vector<robot::JointVector> joints;  ///< Panda: the joint positions, one per control tick
  /// A chain arm: its joint positions, `arm_dof` a control tick.
  std::vector<double> arm_joints;
  int arm_dof = 0;
};

/// Optional per-cycle record for --trace.
struct CycleTrace {
  float t = 0.0f;  ///< sim time the cycle started
  double wall_ms = 0.0;
  int best = -1;
  std::vector<planner::Costs> costs;
  std::vector<std::vector<Vec3<float>>> rollouts;  ///< [agent][step] positions
};

/// Runs one trial. The planner's agents define the controller's agents too, and its robot model the
/// controller's body: with the Panda (PlannerSettings::robot) the controller integrates the arm
/// from scene.q_start and the planner's base must be scene.robot_base. `trace` (may be null)
/// receives every cycle. Throws gmapp::Error on invalid settings.
TrialResult simulate(const Scene& scene, planner::Planner& planner, const SimSettings& settings,
                     std::vector<CycleTrace>* trace = nullptr);

/// Whether collision checks use FCL (built with GMAPP_WITH_FCL) or the exact analytic distances.
const char* collision_checker();

}  // namespace gmapp::eval
