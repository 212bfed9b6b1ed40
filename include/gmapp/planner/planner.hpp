// gmapp/planner/planner.hpp — the multi-agent planner (paper: "Approach Overview", "Cost
// Functions", "Selection Mechanism"): every planning cycle copies the robot state into N_a agents,
// rolls each out N_k steps (one batched force query per step for all agents), scores the rollouts
// and selects the best agent with hysteresis.
#pragma once

#include <memory>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "gmapp/exec/force_engine.hpp"
#include "gmapp/exec/rollout_options.hpp"
#include "gmapp/planner/agent.hpp"
#include "gmapp/planner/arm_agent.hpp"
#include "gmapp/planner/costs.hpp"
#include "gmapp/planner/ensemble.hpp"
#include "gmapp/planner/rollouts.hpp"
#include "gmapp/world/device_snapshot.hpp"

namespace gmapp::exec::detail {
class RolloutEngine;  // src/exec/rollout_engine.hpp
}

namespace gmapp::planner {

struct PlannerSettings {
  int steps = 200;  ///< N_k
  float dt = 0.02f;  ///< δt of the rollouts, s
  float alpha = 0.9f;  ///< hysteresis α of the selection rule, (0, 1]
  CostParams cost;  ///< cost.dt is set to dt
  CostWeights weights;
  /// Rollouts that come closer than this to the sphere world (m) are penalised by
  /// kCollisionPenalty + their depth below it: a collision-free rollout always beats one that is
  /// not. The paper's costs do not distinguish a rollout that touches an obstacle; 0 disables it.
  /// The default covers the sphere world's discretisation: between lattice spheres of radius r_O
  /// the true surface lies up to r_O(√3 − 1) ≈ 0.73 r_O (1.5 cm at r_O = 2 cm) outside them.
  float min_clearance = 0.02f;
  /// The body the agents drive: the point mass (default) or the Panda arm (docs/robot.md).
  RobotModel robot;
  /// Stall rule, a deviation from the paper (docs/planner.md, "Stalled rollouts"): a rollout whose
  /// mean speed over its last `stall_window` seconds is below `stall_speed` while it ends farther
  /// than cost.r_goal from the goal predicts a local minimum, and gets `stall_penalty` added to its
  /// cost: a collision-free rollout that keeps moving always beats a stalled one, and a stalled one
  /// still beats one that collides (kCollisionPenalty). stall_penalty = 0 disables the rule.
  float stall_penalty = 10.0f;
  float stall_window = 2.0f;  ///< s, clamped to the rollout's length
  float stall_speed = 0.125f;  ///< m/s
  /// Memory of visited places, a deviation from the paper (docs/planner.md, "Memory of visited
  /// places"): the planner keeps how long the robot has stayed in each cell of `memory_cell` (m),
  /// forgetting with the time constant `memory_decay` (s), and adds to each rollout's cost
  /// memory_weight · the mean over its samples of min(1, dwell of the sample's cell / memory_dwell).
  /// A robot held in a local minimum fills its cell, so rollouts that leave it beat those that stay
  /// or come back. memory_weight = 0 disables it. The memory is cleared by reset() and when the
  /// goal moves by more than cost.r_goal.
  float memory_weight = 1.0f;
  float memory_cell = 0.15f;  ///< m
  float memory_dwell = 2.0f;  ///< s
  float memory_decay = 30.0f;  ///< s
  /// exec::cuda with the point mass: how the whole-rollout kernel is launched (threads a block,
  /// Verlet skins, list leads, blocks an agent, test hooks). Read by no other policy; validated by
  /// the constructor with every policy.
  exec::RolloutOptions gpu;
};

/// The stall rule (PlannerSettings::stall_*): true when the rollout p[0..n) (samples dt apart)
/// moves less than speed·window over its last `window` seconds and ends farther than r_goal from g.
bool rollout_stalled(const Motorf* poses, int n, float dt, const Vec3<float>& g, float r_goal, float window, float speed);

struct PlanResult {
  int best = -1;  ///< i*, the agent now in control
  int previous = -1;  ///< the agent in control before this cycle (-1 at the first)
  bool switched = false;  ///< best != previous (and previous >= 0)
  Rollouts rollouts;
};

class Planner {
 public:
  /// Throws gmapp::Error on an empty agent list, invalid parameters, steps < 2, dt <= 0 or alpha
  /// outside (0, 1].
  /// With exec::cuda the whole rollout of all agents runs on the GPU in one launch; the other CUDA
  /// policies (cuda_alg1, cuda_brute, cuda_grid) and the CPU ones query the force engine once per step.
  Planner(std::vector<AgentConfig> agents, const PlannerSettings& settings, const exec::Policy& policy = exec::cpu_grid);
  ~Planner();
  /// A moved-from planner may only be destroyed or assigned to.
  Planner(Planner&&) noexcept;
  Planner& operator=(Planner&&) noexcept;

  void set_world(world::SnapshotPtr snapshot);
  /// A world already in GPU memory (world::make_device_snapshot, or the CUDA perception pipeline's
  /// PipelineResult::device_world): the rollouts read it where it is. Needs the GPU rollouts
  /// (exec::cuda with point-mass agents, gpu_rollouts()); throws gmapp::Error otherwise or if null.
  void set_world(world::DeviceSnapshotPtr snapshot);
  const world::SnapshotPtr& world() const { return engine_->world(); }

  /// One planning cycle from the robot state s towards goal. The result stays valid until the
  /// next call. Throws gmapp::Error if no world is set, the state is not finite, or (Panda) the
  /// joints are outside their limits. Where it throws after the rollouts began (a force that
  /// overflowed), the rollouts' samples may hold part of the failed cycle; best, previous and the
  /// costs are still the last successful cycle's.
  /// `t` is the state's time (s, any epoch, not decreasing between calls), read by the memory of
  /// visited places only; without it the steady clock's now.
  const PlanResult& plan(const RobotState& s, const Motorf& goal);
  const PlanResult& plan(const RobotState& s, const Motorf& goal, double t);
  /// The point mass's cycle from its pose and twist (throws for the Panda, which needs its joints).
  const PlanResult& plan(const AgentState& s, const Motorf& goal);
  const PlanResult& plan(const AgentState& s, const Motorf& goal, double t);

  const std::vector<AgentConfig>& agents() const { return agents_; }
  const PlannerSettings& settings() const { return settings_; }
  int best() const { return result_.best; }
  /// Forget the agent in control (the next cycle selects by plain argmin) and the visited places.
  void reset();
  /// The memory of visited places at time t: how long (s, decayed) the robot has stayed in the cell
  /// of p. 0 where the memory is off.
  float visited(const Vec3<float>& p, double t) const;
  exec::ForceEngine& engine() { return *engine_; }
  /// True when plan() runs the rollouts on the GPU (exec::cuda).
  bool gpu_rollouts() const;
  /// With exec::Policy::tune, after the first plan(): one line saying what the GPU rollouts' tuning
  /// chose and measured (blocks, skins and list leads an agent, the kernel's time before and after, trials);
  /// empty before, and without tuning.
  const std::string& tuning() const { return tuning_; }
  /// With exec::Policy::tune: tunes now, from (s, goal) in the current world, rather than inside the
  /// first plan() (which would then take the tuning's tens of milliseconds); returns tuning().
  /// Nothing happens where the tuning is done or was not asked for. A tuning that throws is not
  /// tried again. Throws gmapp::Error if no world is set.
  const std::string& tune(const RobotState& s, const Motorf& goal);
  const std::string& tune(const AgentState& s, const Motorf& goal);
  /// True while exec::Policy::tune's tuning has not run (the next tune() or plan() runs it).
  bool tune_pending() const { return tune_; }
  /// Runs the following cycles with another policy (for example exec::cpu_grid after the GPU
  /// failed): new force and rollout engines, the host world kept; the agent in control and the
  /// hysteresis are kept too. A world that lives only on the GPU is kept where the new policy runs
  /// the rollouts on the GPU, else dropped (set a host snapshot).
  /// Throws gmapp::Error, and leaves the planner as it was, where the policy cannot be had.
  void set_policy(const exec::Policy& policy);

 private:
  std::vector<AgentConfig> agents_;
  PlannerSettings settings_;
  /// Before engine_, which a CPU engine queries, and result_, whose arrays a GPU engine writes
  /// directly (registered with the driver): a move assignment replaces it before either goes, and
  /// ~Planner resets it first.
  std::unique_ptr<exec::detail::RolloutEngine> rollouts_;
  /// On the heap: the CPU rollout engine holds it, and its address must survive a move.
  std::unique_ptr<exec::ForceEngine> engine_;
  std::unique_ptr<exec::detail::RolloutEngine> make_rollouts(const exec::Policy& policy, exec::ForceEngine& forces) const;
  PlanResult result_;
  std::vector<float> totals_;
  world::DeviceSnapshotPtr device_world_;  ///< the current world when it lives on the device
  /// The memory of visited places: decayed dwell (s) and the time it was last updated, per cell.
  struct Visit {
    float dwell = 0.0f;
    double t = 0.0;
  };
  std::unordered_map<std::uint64_t, Visit> visits_;
  double last_t_ = -1.0;  ///< the previous cycle's time (< 0: none)
  Vec3<float> memory_goal_;
  std::uint64_t cell_key(const Vec3<float>& p) const;
  void remember(const Vec3<float>& p, const Motorf& goal, double t);
  bool tune_ = false;  ///< exec::Policy::tune, not yet done
  std::string tuning_;  ///< what the tuning chose
};

}  // namespace gmapp::planner
