// Traces of planning trials (docs/trace.md): every cycle's rollouts, kept every `stride` steps, the
// choices and the executed path, with the scene's geometry, compact enough to keep every trial.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gmapp/eval/scene.hpp"
#include "gmapp/eval/simulate.hpp"
#include "gmapp/planner/agent.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::cli {

/// Numbers as {"f32" | "i32": base64 of their little-endian bytes, "shape": [...]}.
nlohmann::json f32_array(const std::vector<float>& v, const std::vector<std::size_t>& shape);
nlohmann::json i32_array(const std::vector<std::int32_t>& v, const std::vector<std::size_t>& shape);

/// The rollout steps a trace keeps of n with stride k: 0, k, 2k, ... and always n - 1.
std::vector<int> kept_steps(int n, int stride);
/// The stride that keeps at most 26 points of a rollout of `steps` steps.
int default_stride(int steps);

/// One trial, compact.
struct TrialTrace {
  int trial = 0;
  std::uint32_t variation = 0;
  Vec3<float> start, goal;
  nlohmann::json result;  ///< the trial's line of `gmapp plan --json`'s per_trial
  std::vector<float> path;  ///< [ticks][3]
  std::vector<std::int32_t> path_agent;
  std::vector<float> cycle_t, wall_ms, cost_total, rollouts;  ///< [C], [C], [C][A], [C][A][S][3]
  std::vector<std::int32_t> best;
  int agents = 0;
};

/// Collects trials: begin(), then on_cycle() for each cycle (SimSettings::on_cycle), then end().
class TraceRecorder {
 public:
  TraceRecorder(int steps, int stride);
  void begin(int trial, std::uint32_t variation, const eval::Scene& scene);
  void on_cycle(const planner::PlanResult& plan, float t, double wall_ms);
  void end(const eval::TrialResult& r, nlohmann::json result);
  const std::vector<TrialTrace>& trials() const { return trials_; }
  int stride() const { return stride_; }

 private:
  std::vector<int> kept_;
  int stride_;
  std::vector<TrialTrace> trials_;
};

/// What a trace file holds besides its trials.
struct TraceHeader {
  const eval::Scene* scene = nullptr;  ///< the base scene (variations move only start and goal)
  const world::SphereWorld* world = nullptr;  ///< the sphere world sampled at t = 0
  std::vector<planner::AgentConfig> agents;
  int steps = 0;
  float dt = 0.0f;  ///< the rollouts' step, s
  float control_dt = 0.0f;  ///< between the executed path's points, s
  std::string plan_time;  ///< "measured" or "fixed:MS"
  bool wall_times = true;  ///< write each cycle's wall time (left out with a fixed plan time)
};
/// The trace object (docs/trace.md).
nlohmann::json trace_json(const TraceHeader& h, const TraceRecorder& rec);

}  // namespace gmapp::cli
