// Private interface between the host library (compiled by the C++ compiler) and the CUDA backend
// (cuda/*.cu, compiled by nvcc). Exists only in builds with GMAPP_WITH_CUDA; not installed.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "gmapp/exec/policy.hpp"
#include "gmapp/planner/agent.hpp"
#include "gmapp/planner/cost_terms.hpp"
#include "gmapp/world/device_snapshot.hpp"
#include "gmapp/world/snapshot.hpp"
#include "kernels.hpp"

namespace gmapp::exec::detail {

/// Force reductions on the GPU. Queries arrive validated and prepared by the ForceEngine; the
/// backend returns one Partial per query (sums in double, min clearance, count).
class CudaForces {
 public:
  virtual ~CudaForces() = default;
  /// Uploads the snapshot unless it is the one already on the device (keyed on its id).
  virtual void set_world(const world::SnapshotPtr& snapshot) = 0;
  virtual void reduce(const PreparedQuery* q, std::size_t n, Partial* out) = 0;
};
/// backend: cuda_alg1, cuda_brute, cuda_grid or cuda (= cuda_grid). stream: a cudaStream_t or null.
std::unique_ptr<CudaForces> make_cuda_forces(Backend backend, void* stream);

/// One agent of a GPU rollout: what the kernel needs of an AgentConfig.
struct RolloutAgent {
  PreparedQuery query;  ///< heuristic, params and reach; the pose fields are ignored
  planner::AttractorGains gains;
  planner::Inertia inertia;
  int angular_class = 0;  ///< agents of equal gains and inertia share one rotor trajectory (set by the backend)
  float skin = 0.2f;      ///< the agent's Verlet-list skin, m (set by the backend: its default, or the tuner's)
  /// How far ahead of the agent, in skins along its velocity, its list is gathered: in [0, 1] (0:
  /// around it; set by the backend: GMAPP_CUDA_LEAD, or the tuner's). Moving straight on, the agent
  /// then stays within the skin of the list's centre for 1 + lead skins of path; the rebuild test
  /// (more than a skin from the centre) keeps every list a superset of the spheres within reach,
  /// a fresh one too as long as the lead is at most one skin.
  float lead = 0.0f;
};
struct RolloutSpec {
  int steps = 0;
  float dt = 0.02f;
  planner::CostParams cost;
  planner::CostWeights weights;
  float min_clearance = 0.0f;
};

/// Whole rollouts on the GPU: N_k steps of force, attractor, integration and costs for all agents
/// in one launch per cluster size (blocks an agent). Outputs are laid out agent-major (agent a, sample k at a·steps + k).
class CudaRollouts {
 public:
  virtual ~CudaRollouts() = default;
  virtual void set_world(const world::SnapshotPtr& snapshot) = 0;
  /// A world built on the device (no upload).
  virtual void set_world(const world::DeviceSnapshotPtr& snapshot) = 0;
  /// Plans the blocks again and gives every agent the default skin and lead: a tuning (tune) is undone.
  virtual void set_agents(const std::vector<RolloutAgent>& agents, const RolloutSpec& spec) = 0;
  /// Throws gmapp::Error if a force became non-finite (overflow without f_max). The kernels may
  /// write poses, twists and clearance directly (registered with the driver at their first run):
  /// the arrays must stay allocated while this object lives, or until other arrays are passed.
  virtual void run(const planner::AgentState& start, const Motorf& goal, Motorf* poses, Twist<float>* twists,
                   float* clearance, planner::Costs* costs) = 0;
  /// Blocks of each agent (a thread-block cluster where > 1), as set_agents planned them (or tune).
  virtual const std::vector<int>& blocks_per_agent() const = 0;
  /// Times the rollouts from (start, goal) in the current world under other blocks an agent,
  /// skins and list leads (tune_rollouts, src/exec/cluster_plan.hpp) and keeps the fastest;
  /// returns one line saying what it chose and measured. Blocks fixed by the constructor or the
  /// variables, a skin fixed by GMAPP_CUDA_SKIN (and then the leads) and a lead fixed by
  /// GMAPP_CUDA_LEAD are left alone.
  virtual std::string tune(const planner::AgentState& start, const Motorf& goal) = 0;
};
/// blocks_per_agent: 0 = chosen from the device; 1, 2, 4, 8 or 16 forces a cluster size. fast_math:
/// the kernel compiled with contraction and approximate division and square root
/// (exec::Policy::fast_math); the variable GMAPP_CUDA_FAST=0|1, where set, overrides it (tuning).
std::unique_ptr<CudaRollouts> make_cuda_rollouts(void* stream, int blocks_per_agent = 0, bool fast_math = false);

}  // namespace gmapp::exec::detail
