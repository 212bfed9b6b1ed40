// The CPU rollout engine: a step at a time for all agents, one batched force query a step through
// the ForceEngine (whatever its policy), then each agent's integration (point mass or Panda) and,
// after the last step, its four costs. The reference every other rollout engine is tested against.
#include <algorithm>
#include <string>
#include <vector>

#include "gmapp/core/error.hpp"
#include "rollout_engine.hpp"

namespace gmapp::exec::detail {

namespace {

class CpuRollouts final : public RolloutEngine {
 public:
  CpuRollouts(const std::vector<planner::AgentConfig>& agents, const RolloutSpec& spec, ForceEngine& forces,
              const RolloutOptions& options)
      : agents_(agents), spec_(spec), forces_(forces), options_(options), queries_(agents.size()), results_(agents.size()) {}

  bool on_gpu() const override { return false; }
  void set_world(const world::SnapshotPtr&) override {}  // the planner sets the force engine's
  void set_world(const world::DeviceSnapshotPtr&) override {
    throw Error(
        "planner: a world in GPU memory needs the GPU rollouts (exec::cuda with point-mass agents); "
        "use a host snapshot (world::make_snapshot) with this policy");
  }
  std::string tune(const planner::AgentState&, const Motorf&) override { return {}; }

  void run(const planner::RobotState& rs, const Motorf& goal, planner::Rollouts& r) override {
    const int n = static_cast<int>(agents_.size()), steps = spec_.steps;
    states_.assign(static_cast<std::size_t>(n), rs.agent);
    if (spec_.robot.is_panda()) arms_.assign(static_cast<std::size_t>(n), rs.joints);
    if (spec_.robot.is_chain()) chains_.assign(static_cast<std::size_t>(n), rs.chain);
    for (int k = 0; k < steps; ++k) {
      for (int a = 0; a < n; ++a) {
        queries_[a] = planner::make_query(agents_[a], states_[a], goal);
        queries_[a].distance_cutoff = spec_.cost.r_obs;
      }
      forces_.reduce(queries_.data(), queries_.size(), results_.data());  // one batched call per step
      if (whole_body()) query_link_spheres(n);
      for (int a = 0; a < n; ++a) record_and_step(a, k, goal, r);
    }
    for (int a = 0; a < n; ++a) {
      planner::CostAccumulator acc;
      const float* c = r.clearance.data() + static_cast<std::size_t>(a) * steps;
      for (int k = 0; k < steps; ++k) acc.add(r.pose(a, k).translation, c[k], goal.translation, spec_.cost);
      r.costs[a] = acc.finish(spec_.cost, spec_.weights, spec_.min_clearance);
    }
    if (take_injected_failure(options_)) throw Error("CPU rollouts: injected failure (RolloutOptions::inject_failures)");
  }

 private:
  /// Stores agent a's sample k and, before the last step, integrates it one step.
  void record_and_step(int a, int k, const Motorf& goal, planner::Rollouts& r) {
    const std::size_t at = static_cast<std::size_t>(a) * spec_.steps + k;
    planner::AgentState& s = states_[a];
    r.poses[at] = s.pose;
    r.twists[at] = s.twist;
    r.clearance[at] = results_[a].min_distance;
    const bool last = k + 1 >= spec_.steps;
    const std::vector<robot::AvoidRow>* avoid = nullptr;
    if (whole_body()) {
      // The obstacle cost sees every link sphere: the sample's clearance is the nearest of all.
      const float links = planner::avoid_rows(*spec_.robot.arm, spec_.robot.whole_body,
                                              link_results_.data() + static_cast<std::size_t>(a) * link_count_, rows_);
      r.clearance[at] = std::min(r.clearance[at], links);
      avoid = &rows_;
    }
    if (spec_.robot.is_panda()) {
      r.joints[at] = arms_[a].q;
      if (!last) s = planner::step_panda(agents_[a], s, arms_[a], spec_.robot.panda, goal, results_[a].wrench, spec_.dt);
    } else if (spec_.robot.is_chain()) {
      const std::vector<double>& q = chains_[a].q;
      std::copy(q.begin(), q.end(), r.chain_q.begin() + static_cast<std::ptrdiff_t>(at * q.size()));
      if (!last) s = planner::step_chain(agents_[a], s, chains_[a], *spec_.robot.arm, goal, results_[a].wrench, spec_.dt, avoid);
    } else if (!last) {
      s = planner::step_point_mass(agents_[a], s, goal, results_[a].wrench, spec_.dt);
    }
  }

  bool whole_body() const { return spec_.robot.is_chain() && spec_.robot.whole_body.enabled; }
  /// Whole-body avoidance: one batched query of every agent's link spheres (agent a's at
  /// a · link_count_), after the agents' own.
  void query_link_spheres(int n) {
    link_queries_.clear();
    for (int a = 0; a < n; ++a)
      planner::add_sphere_queries(*spec_.robot.arm, chains_[a].q, spec_.robot.whole_body, link_queries_);
    link_count_ = spec_.robot.arm->spheres().size();
    link_results_.resize(link_queries_.size());
    if (!link_queries_.empty()) forces_.reduce(link_queries_.data(), link_queries_.size(), link_results_.data());
  }

  std::vector<planner::AgentConfig> agents_;
  RolloutSpec spec_;
  ForceEngine& forces_;
  RolloutOptions options_;
  std::vector<planner::AgentState> states_;
  std::vector<robot::PandaState> arms_;
  std::vector<robot::ChainState> chains_;
  std::vector<AgentQuery> queries_;
  std::vector<ForceResult> results_;
  std::vector<AgentQuery> link_queries_;
  std::vector<ForceResult> link_results_;
  std::size_t link_count_ = 0;
  std::vector<robot::AvoidRow> rows_;
};

}  // namespace

std::unique_ptr<RolloutEngine> make_cpu_rollouts(const std::vector<planner::AgentConfig>& agents, const RolloutSpec& spec,
                                                 ForceEngine& forces, const RolloutOptions& options) {
  return std::make_unique<CpuRollouts>(agents, spec, forces, options);
}

}  // namespace gmapp::exec::detail
