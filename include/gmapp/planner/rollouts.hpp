// gmapp/planner/rollouts.hpp — the rollouts of one planning cycle, as every rollout engine (CPU or
// GPU) writes them.
#pragma once

#include <cstddef>
#include <vector>

#include "gmapp/math/motor.hpp"
#include "gmapp/math/twist.hpp"
#include "gmapp/planner/costs.hpp"
#include "gmapp/robot/panda.hpp"

namespace gmapp::planner {

/// Agent a's sample k is at index a·steps + k. Sample 0 is the robot state the cycle started from.
struct Rollouts {
  int agents = 0, steps = 0;
  std::vector<Motorf> poses;
  std::vector<Twist<float>> twists;
  std::vector<float> clearance;  ///< min signed clearance to the sphere world (m, +inf beyond r_obs)
  std::vector<robot::JointVector> joints;  ///< the Panda's joint positions per sample (empty for the point mass)
  /// A chain arm's joint positions, `dof` a sample (sample i's at i·dof; empty unless the robot is
  /// a chain).
  std::vector<double> chain_q;
  int dof = 0;
  std::vector<Costs> costs;  ///< one per agent (total includes the stall penalty, when applied)
  std::vector<unsigned char> stalled;  ///< one per agent: 1 when the stall rule applied to its rollout
  const Motorf& pose(int a, int k) const { return poses[static_cast<std::size_t>(a) * steps + k]; }
};

}  // namespace gmapp::planner
