// The rollouts of a planning cycle, wherever they run (private): the planner asks exec for an
// engine (make_rollout_engine) and never sees a device. CPU: one batched force query a step for
// all agents through the ForceEngine (any policy, the point mass or the Panda). CUDA: the
// whole-rollout kernel, every step of every agent in one launch per cluster size.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "gmapp/exec/force_engine.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/exec/rollout_options.hpp"
#include "gmapp/planner/agent.hpp"
#include "gmapp/planner/arm_agent.hpp"
#include "gmapp/planner/cost_terms.hpp"
#include "gmapp/planner/rollouts.hpp"
#include "gmapp/world/device_snapshot.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::exec::detail {

/// What every agent's rollout of a cycle shares.
struct RolloutSpec {
  int steps = 0;
  float dt = 0.02f;
  planner::CostParams cost;  ///< cost.dt = dt
  planner::CostWeights weights;
  float min_clearance = 0.0f;
  planner::RobotModel robot;
};

class RolloutEngine {
 public:
  virtual ~RolloutEngine() = default;
  /// True for an engine whose rollouts run on the GPU (it then also reads device worlds).
  virtual bool on_gpu() const = 0;
  virtual void set_world(const world::SnapshotPtr& snapshot) = 0;
  /// A world already in GPU memory; an Error for an engine that runs on the CPU.
  virtual void set_world(const world::DeviceSnapshotPtr& snapshot) = 0;
  /// Every agent's N_k samples from s towards goal, and its four costs, into out (sized by the
  /// planner: agents · steps samples; joints for the Panda). The stall rule is the planner's. A GPU
  /// engine may write the sample arrays directly (registered with the driver at their first use):
  /// they must stay allocated while the engine lives, or until other arrays are passed.
  virtual void run(const planner::RobotState& s, const Motorf& goal, planner::Rollouts& out) = 0;
  /// Times the rollouts from (s, goal) under other launch shapes and keeps the fastest (GPU);
  /// returns a line saying what it chose and measured, or why there was nothing to tune.
  virtual std::string tune(const planner::AgentState& s, const Motorf& goal) = 0;
};

/// The engine for `policy`: exec::cuda with the point mass gets the GPU whole rollouts (with
/// `gpu`'s launch options and policy.fast_math), everything else the CPU engine over `forces`,
/// which must outlive it.
std::unique_ptr<RolloutEngine> make_rollout_engine(const Policy& policy, const std::vector<planner::AgentConfig>& agents,
                                                   const RolloutSpec& spec, const RolloutOptions& gpu, ForceEngine& forces);

/// `options`: only its test hooks that every engine honours (inject_failures).
std::unique_ptr<RolloutEngine> make_cpu_rollouts(const std::vector<planner::AgentConfig>& agents, const RolloutSpec& spec,
                                                 ForceEngine& forces, const RolloutOptions& options = {});
/// Defined only in builds with GMAPP_WITH_CUDA (cuda/rollout/engine.cu).
std::unique_ptr<RolloutEngine> make_cuda_rollouts(const Policy& policy, const std::vector<planner::AgentConfig>& agents,
                                                  const RolloutSpec& spec, const RolloutOptions& gpu);

}  // namespace gmapp::exec::detail
