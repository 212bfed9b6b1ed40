// What the host engine (engine.cu) and the rollout kernels (kernels.cu, kernels_fast.cu, and the
// tools' profile.cu) share: the kernels' arguments and the table of a kernel set's entry points.
#pragma once

#include <cuda_runtime.h>

#include "common.cuh"
#include "gmapp/planner/agent.hpp"
#include "gmapp/planner/cost_terms.hpp"
#include "kernels.hpp"

namespace gmapp::exec::detail {

/// One agent of a GPU rollout: what the kernel needs of a planner::AgentConfig.
struct RolloutAgent {
  PreparedQuery query;  ///< heuristic, params and reach; the pose fields are ignored
  planner::AttractorGains gains;
  planner::Inertia inertia;
  int angular_class = 0;  ///< agents of equal gains and inertia share one rotor trajectory
  float skin = 0.2f;  ///< the agent's Verlet-list skin, m (the engine's default, or the tuner's)
  /// How far ahead of the agent, in skins along its velocity, its list is gathered: in [0, 1] (0:
  /// around it). Moving straight on, the agent then stays within the skin of the list's centre
  /// for 1 + lead skins of path; the rebuild test (more than a skin from the centre) keeps every
  /// list a superset of the spheres within reach, a fresh one too as long as the lead is at most
  /// one skin.
  float lead = 0.0f;
};

/// One launch's physics: the world, the agents, the cycle's start and goal, and where the samples go.
struct RolloutArgs {
  DeviceWorldView w;
  const RolloutAgent* __restrict__ agents;
  /// The agents of this launch (one launch per cluster size): cluster c runs agent order[first + c].
  const int* __restrict__ order;
  int first;
  int steps;
  float dt;
  planner::CostParams cost;
  planner::CostWeights weights;
  float min_clearance;
  planner::AgentState start;
  Motorf goal;
  Motorf* poses;  ///< device memory: the samples the cost pass reads back
  float* clearance;  ///< device memory, likewise
  /// What a cycle returns, in pinned host memory the kernel writes over the bus (mapped): the
  /// samples and the costs need no copy back after the launch.
  Motorf* out_poses;
  Twist<float>* out_twists;
  float* out_clearance;
  planner::Costs* out_costs;
  int* out_bad;  ///< out_bad[a] = 1 where agent a's force was not finite (plain stores: no atomics over the bus)
  /// The rotor half of every step, computed ahead on the host (the rotation never sees an
  /// obstacle): agent class c, step k at c·steps + k (planner::point_mass_rotor_halves).
  const planner::PointMassHalfStep* __restrict__ halves;
  /// RolloutOptions::walk_ranks: the cluster ranks (bit r) that walk the grid every step even
  /// where their list holds their share, as a block whose list overflowed does.
  unsigned walk_ranks;
  /// Spheres a block's list holds, and as many extras beside them (shared.cuh): the engine's
  /// choice from RolloutOptions::list_slots and the device, the same for every launch.
  int list_slots;
};

/// A set of rollout kernels (one probe's instantiations, IEEE or fast-math): its entry points.
/// `probe` points to the probe's Args (null: default-constructed), passed to the kernel by value.
struct RolloutKernels {
  /// Shared-memory and cluster attributes for lists of `list_slots` (RolloutArgs), once per engine.
  void (*prepare)(bool clusters, int list_slots);
  /// agents · blocks blocks of `threads` threads (256, 384 or 512) on `stream`, in clusters of
  /// `blocks` where it is > 1 (else block barriers only): agent order[first + c] for cluster c.
  void (*launch)(int threads, int agents, int blocks, cudaStream_t stream, const RolloutArgs& a, const void* probe);
  int (*max_active_clusters)(int threads, int blocks, int list_slots);  ///< clusters of `blocks` resident at once
};

/// The library's kernel sets (cuda/rollout/kernels.cu, kernels_fast.cu): `timed` records each
/// agent's loop in cycles (LoopClock, for the tuner), else no probe at all.
const RolloutKernels& rollout_kernels(bool fast_math, bool timed);
const RolloutKernels& rollout_kernels_fast(bool timed);
const RolloutKernels& rollout_kernels_ieee(bool timed);

}  // namespace gmapp::exec::detail
