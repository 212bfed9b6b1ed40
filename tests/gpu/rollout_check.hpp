// The GPU rollouts against the CPU planner (shared by the GPU rollout tests). Two checks:
// 1. Step by step along the GPU's own trajectories: each sample's clearance equals the CPU engine's
//    minimum distance at that pose, each next sample equals the CPU step from it (from the CPU
//    engine's float force, or from the double reference force) within what the force parity bound
//    (1e-5 · Σ‖f_i‖) allows (Δp = ½δt²Δf/m, twice that for the clip), and the costs equal the CPU
//    costs of those samples. A step may exceed that only where the force itself is not determined
//    to the bound by the state: where moving the pose by 1e-7 m (float rounding) changes the
//    double-precision reference force by more than the bound (a circular field's discrete switch:
//    an obstacle counted as behind the agent or not, a test that reads the velocity too, so the
//    velocity is moved by float rounding as well: force_jump). Such steps must be rare.
// 2. Whole trajectories within 1e-4 m over 200 steps of the CPU planner's, for every rollout that
//    is well-conditioned: one whose CPU trajectory moves by at most 1e-5 m when its start moves by
//    1e-7 m along any axis or its velocity by 2e-7 relative. (Elsewhere a rounding difference at a
//    switch sends the rollout on another path, on the CPU too; check 1 still covers every step.)
#pragma once

#include <vector>

#include "gmapp/exec/force_engine.hpp"
#include "gmapp/exec/rollout_options.hpp"
#include "gmapp/planner/planner.hpp"

namespace gmapp::exec::test_gpu {

/// Steps checked, and those at a force switch, since the last reset (each check adds to them).
extern int switch_steps, steps_checked;

/// The largest distance between two rollouts' positions of one agent; first: the first step
/// farther apart than 1e-6 m (-1: none).
double max_gap(const planner::Rollouts& a, const planner::Rollouts& b, int agent, int* first = nullptr);

/// Samples whose rotor or angular velocity differ, bit for bit, between two rollouts of one shape.
std::size_t rotor_diff(const planner::Rollouts& a, const planner::Rollouts& b);

/// A world, a start and a goal to compare the GPU rollouts with the CPU's on.
struct RolloutCase {
  const char* name;
  world::SnapshotPtr snap;
  Motorf start, goal;
  int steps = 200;
};

/// Both checks for every agent of `agents` in `scene`, the GPU planner built with `gpu_policy` and
/// launch options `gpu`; counts the well-conditioned rollouts by heuristic in `conditioned`.
void check_rollouts(const RolloutCase& scene, const std::vector<planner::AgentConfig>& agents, std::vector<int>& conditioned,
                    const Policy& gpu_policy, const RolloutOptions& gpu = {});
/// check_rollouts in a built-in scene from its start towards its goal.
void check_scene(const char* scene_name, const std::vector<planner::AgentConfig>& agents, std::vector<int>& conditioned,
                 const Policy& gpu_policy = cuda, const RolloutOptions& gpu = {});
/// check_scene over the five point-mass scenes with MULTI, with at least 10 well-conditioned
/// rollouts and at most 0.5 % of the steps at a switch.
void check_every_scene(const Policy& policy, const char* label, const RolloutOptions& gpu = {});

/// A launch shape of the GPU planner: blocks an agent (0: planned), threads a block, the fast
/// build, and the cluster ranks that walk the grid beside the others' lists.
struct KernelShape {
  int blocks = 0;
  int threads = 384;
  bool fast = false;
  unsigned walk = 0;
  std::vector<int> plan = {};  ///< blocks_plan (with blocks 0)
  int list_slots = 0;  ///< RolloutOptions::list_slots (0: as the device allows)
};
/// The GPU planner's rollouts in a built-in scene with that shape, from a turned, moving start.
planner::Rollouts gpu_rollouts_with(const KernelShape& k, const std::vector<planner::AgentConfig>& agents,
                                    const char* scene_name);

}  // namespace gmapp::exec::test_gpu
