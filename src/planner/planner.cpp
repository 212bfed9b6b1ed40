#include "gmapp/planner/planner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "rollout_engine.hpp"

namespace gmapp::planner {

namespace {
bool finite_state(const AgentState& s) {
  const float v[13] = {s.pose.rotor.w,       s.pose.rotor.x,       s.pose.rotor.y,    s.pose.rotor.z,    s.pose.translation.x,
                       s.pose.translation.y, s.pose.translation.z, s.twist.angular.x, s.twist.angular.y, s.twist.angular.z,
                       s.twist.linear.x,     s.twist.linear.y,     s.twist.linear.z};
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}
}  // namespace

Planner::~Planner() { rollouts_.reset(); }  // before result_, whose arrays a GPU engine has registered
Planner::Planner(Planner&&) noexcept = default;
Planner& Planner::operator=(Planner&&) noexcept = default;

void Planner::set_world(world::SnapshotPtr snapshot) {
  if (snapshot) rollouts_->set_world(snapshot);
  engine_->set_world(std::move(snapshot));
  device_world_.reset();
}

void Planner::set_world(world::DeviceSnapshotPtr snapshot) {
  if (!snapshot) throw Error("planner: the device snapshot is null");
  rollouts_->set_world(snapshot);
  device_world_ = std::move(snapshot);
}

bool Planner::gpu_rollouts() const { return rollouts_->on_gpu(); }

Planner::Planner(std::vector<AgentConfig> agents, const PlannerSettings& settings, const exec::Policy& policy)
    : agents_(std::move(agents)), settings_(settings), engine_(std::make_unique<exec::ForceEngine>(policy)) {
  if (agents_.empty()) throw Error("planner: no agents");
  if (settings_.steps < 2) throw Error("planner: steps (N_k) must be >= 2, got " + std::to_string(settings_.steps));
  if (!(settings_.dt > 0.0f) || !std::isfinite(settings_.dt)) throw Error("planner: dt must be finite and > 0");
  if (!(settings_.alpha > 0.0f && settings_.alpha <= 1.0f)) throw Error("planner: alpha must be in (0, 1]");
  if (!(settings_.cost.r_goal > 0.0f) || !(settings_.cost.r_obs > 0.0f) || !(settings_.cost.a_max > 0.0f) ||
      !(settings_.cost.r_obs <= 1e3f) || !std::isfinite(settings_.cost.r_goal) || !std::isfinite(settings_.cost.a_max))
    throw Error("planner: cost radii must be in (0, 1000] m and a_max finite and > 0");
  if (!(settings_.min_clearance >= 0.0f) || !std::isfinite(settings_.min_clearance))
    throw Error("planner: min_clearance must be finite and >= 0");
  if (!(settings_.stall_penalty >= 0.0f) || !std::isfinite(settings_.stall_penalty) || !(settings_.stall_window > 0.0f) ||
      !std::isfinite(settings_.stall_window) || !(settings_.stall_speed >= 0.0f) || !std::isfinite(settings_.stall_speed))
    throw Error("planner: stall_penalty and stall_speed must be finite and >= 0, stall_window finite and > 0");
  if (!(settings_.memory_weight >= 0.0f) || !std::isfinite(settings_.memory_weight) || !(settings_.memory_cell > 0.0f) ||
      !std::isfinite(settings_.memory_cell) || !(settings_.memory_dwell > 0.0f) || !std::isfinite(settings_.memory_dwell) ||
      !(settings_.memory_decay > 0.0f) || !std::isfinite(settings_.memory_decay))
    throw Error("planner: memory_weight must be finite and >= 0, memory_cell, memory_dwell and memory_decay finite and > 0");
  settings_.cost.dt = settings_.dt;
  if (settings_.robot.is_panda()) {
    const robot::PandaArm& arm = settings_.robot.panda;
    if (!(arm.damping >= 0.0) || !std::isfinite(arm.damping)) throw Error("planner: the Panda's damping must be finite and >= 0");
    const Motorf& b = arm.base;
    const float v[7] = {b.rotor.w, b.rotor.x, b.rotor.y, b.rotor.z, b.translation.x, b.translation.y, b.translation.z};
    for (float x : v)
      if (!std::isfinite(x)) throw Error("planner: the Panda's base pose is not finite");
  }
  if (settings_.robot.is_chain() && !settings_.robot.arm)
    throw Error("planner: the robot model is a chain arm but has none (RobotModel::chain_arm(arm))");
  const WholeBody& wb = settings_.robot.whole_body;
  if (!(wb.reach > 0.0f) || !std::isfinite(wb.reach) || !(wb.speed >= 0.0f) || !std::isfinite(wb.speed) || !(wb.weight >= 0.0f) ||
      !std::isfinite(wb.weight))
    throw Error("planner: whole_body.reach must be finite and > 0, whole_body.speed and whole_body.weight finite and >= 0");
  for (std::size_t i = 0; i < agents_.size(); ++i) {
    const AgentConfig& a = agents_[i];
    try {
      validate(a.params);
    } catch (const Error& e) {
      throw Error("planner: agent " + std::to_string(i) + " (" + a.name + "): " + e.what());
    }
    if (!(a.inertia.mass > 0.0f) || !(a.inertia.rot_inertia > 0.0f))
      throw Error("planner: agent " + std::to_string(i) + " (" + a.name + "): mass and inertia must be > 0");
  }
  exec::validate(settings_.gpu, agents_.size());
  const std::size_t n = agents_.size(), k = static_cast<std::size_t>(settings_.steps);
  totals_.resize(n);
  Rollouts& r = result_.rollouts;
  r.agents = static_cast<int>(n);
  r.steps = settings_.steps;
  r.poses.resize(n * k);
  r.twists.resize(n * k);
  r.clearance.resize(n * k);
  if (settings_.robot.is_panda()) r.joints.resize(n * k);
  if (settings_.robot.is_chain()) {
    r.dof = settings_.robot.arm->joints();
    r.chain_q.resize(n * k * static_cast<std::size_t>(r.dof));
  }
  r.costs.resize(n);
  r.stalled.assign(n, 0);
  rollouts_ = make_rollouts(policy, *engine_);
  tune_ = policy.tune && rollouts_->on_gpu();
}

std::unique_ptr<exec::detail::RolloutEngine> Planner::make_rollouts(const exec::Policy& policy, exec::ForceEngine& forces) const {
  exec::detail::RolloutSpec spec;
  spec.steps = settings_.steps;
  spec.dt = settings_.dt;
  spec.cost = settings_.cost;
  spec.weights = settings_.weights;
  spec.min_clearance = settings_.min_clearance;
  spec.robot = settings_.robot;
  return exec::detail::make_rollout_engine(policy, agents_, spec, settings_.gpu, forces);
}

void Planner::set_policy(const exec::Policy& policy) {
  // Everything new is built before anything old goes: a policy that cannot be had (no GPU) throws
  // here and leaves the planner as it was.
  const world::SnapshotPtr host = engine_->world();
  auto forces = std::make_unique<exec::ForceEngine>(policy);
  if (host) forces->set_world(host);
  auto rollouts = make_rollouts(policy, *forces);
  const bool keep_device = !host && device_world_ && rollouts->on_gpu();
  if (host) rollouts->set_world(host);
  if (keep_device) rollouts->set_world(device_world_);
  rollouts_.reset();  // before the force engine it may query, and it unregisters result_'s arrays
  rollouts_ = std::move(rollouts);
  engine_ = std::move(forces);
  if (!keep_device) device_world_.reset();
  tune_ = policy.tune && rollouts_->on_gpu();
  tuning_.clear();
}

namespace {
double steady_now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
}  // namespace

const PlanResult& Planner::plan(const AgentState& s, const Motorf& goal) { return plan(s, goal, steady_now()); }
const PlanResult& Planner::plan(const RobotState& rs, const Motorf& goal) { return plan(rs, goal, steady_now()); }

const PlanResult& Planner::plan(const AgentState& s, const Motorf& goal, double t) {
  if (settings_.robot.is_arm())
    throw Error(std::string("planner: the ") + (settings_.robot.is_panda() ? "Panda" : "arm") +
                " robot model plans from its joint state: call plan(RobotState, goal)");
  RobotState rs;
  rs.agent = s;
  return plan(rs, goal, t);
}

void Planner::reset() {
  result_.best = -1;
  visits_.clear();
  last_t_ = -1.0;
}

std::uint64_t Planner::cell_key(const Vec3<float>& p) const {
  // 21 bits an axis (±10⁶ cells), which covers ±10 km (world::kMaxFileCoordinate) at cells ≥ 1 cm.
  const float inv = 1.0f / settings_.memory_cell;
  const auto axis = [inv](float x) {
    const double c = std::clamp(std::floor(static_cast<double>(x) * inv), -1048575.0, 1048575.0);
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(c) + 1048576) & 0x1FFFFFu;
  };
  return axis(p.x) | (axis(p.y) << 21) | (axis(p.z) << 42);
}

float Planner::visited(const Vec3<float>& p, double t) const {
  if (settings_.memory_weight <= 0.0f) return 0.0f;
  const auto it = visits_.find(cell_key(p));
  if (it == visits_.end()) return 0.0f;
  const double age = std::max(0.0, t - it->second.t);
  return it->second.dwell * static_cast<float>(std::exp(-age / settings_.memory_decay));
}

void Planner::remember(const Vec3<float>& p, const Motorf& goal, double t) {
  if (norm(goal.translation - memory_goal_) > settings_.cost.r_goal) {
    visits_.clear();
    last_t_ = -1.0;
    memory_goal_ = goal.translation;
  }
  // The robot stayed at p since the previous cycle (at most a second counts: a pause in planning is
  // not a stay).
  const double dt = last_t_ < 0.0 ? 0.0 : std::clamp(t - last_t_, 0.0, 1.0);
  last_t_ = std::max(last_t_, t);
  if (dt <= 0.0) return;
  Visit& v = visits_[cell_key(p)];
  const double age = std::max(0.0, t - v.t);
  v.dwell = v.dwell * static_cast<float>(std::exp(-age / settings_.memory_decay)) + static_cast<float>(dt);
  v.t = t;
  // Forget cells that have decayed to nothing, so the map stays as small as the places visited lately.
  if (visits_.size() > 4096) {
    for (auto it = visits_.begin(); it != visits_.end();)
      it = (it->second.dwell * std::exp(-(t - it->second.t) / settings_.memory_decay) < 1e-3) ? visits_.erase(it) : std::next(it);
  }
}

const std::string& Planner::tune(const AgentState& s, const Motorf& goal) {
  RobotState rs;
  rs.agent = s;
  return tune(rs, goal);
}

const std::string& Planner::tune(const RobotState& rs, const Motorf& goal) {
  if (!tune_) return tuning_;
  if (!engine_->world() && !device_world_) throw Error("planner: no world set");
  if (!finite_state(rs.agent)) throw Error("planner: the robot state is not finite");
  tune_ = false;  // once, also where it throws
  tuning_ = rollouts_->tune(rs.agent, goal);
  return tuning_;
}

const PlanResult& Planner::plan(const RobotState& rs, const Motorf& goal, double t) {
  if (!engine_->world() && !device_world_) throw Error("planner: no world set");
  const AgentState& s = rs.agent;
  if (!finite_state(s)) throw Error("planner: the robot state is not finite");
  if (!std::isfinite(t)) throw Error("planner: the state's time is not finite");
  const bool panda = settings_.robot.is_panda();
  if (panda) robot::validate_joints(rs.joints.q, "planner: the Panda's joint state");
  if (settings_.robot.is_chain()) {
    settings_.robot.arm->validate(rs.chain.q, "planner: the arm's joint state");
    for (std::size_t i = 0; i < rs.chain.dq.size() && i < rs.chain.q.size(); ++i)
      if (!std::isfinite(rs.chain.dq[i])) throw Error("planner: the arm's joint velocities are not finite");
  }
  Rollouts& r = result_.rollouts;
  const int n = r.agents, steps = r.steps;
  if (tune_) tune(rs, goal);
  rollouts_->run(rs, goal, r);
  for (int a = 0; a < n; ++a) totals_[a] = r.costs[a].total;
  // The stall rule (host side, after the rollouts' costs: the same for the CPU and GPU rollouts).
  for (int a = 0; a < n; ++a) {
    r.stalled[a] = 0;
    if (settings_.stall_penalty <= 0.0f) continue;
    if (rollout_stalled(&r.pose(a, 0), steps, settings_.dt, goal.translation, settings_.cost.r_goal, settings_.stall_window,
                        settings_.stall_speed)) {
      r.stalled[a] = 1;
      r.costs[a].total += settings_.stall_penalty;
      totals_[a] = r.costs[a].total;
    }
  }
  // The memory of visited places (host side too): the robot's stay since the last cycle, then each
  // rollout's share of samples in cells where it has stayed.
  if (settings_.memory_weight > 0.0f) {
    remember(s.pose.translation, goal, t);
    const int stride = std::max(1, steps / 50);
    for (int a = 0; a < n; ++a) {
      float sum = 0.0f;
      int count = 0;
      for (int k = 0; k < steps; k += stride, ++count)
        sum += std::min(1.0f, visited(r.pose(a, k).translation, t) / settings_.memory_dwell);
      r.costs[a].total += settings_.memory_weight * sum / static_cast<float>(count);
      totals_[a] = r.costs[a].total;
    }
  }
  result_.previous = result_.best;
  result_.best = select_best(totals_, result_.previous, settings_.alpha);
  result_.switched = result_.previous >= 0 && result_.best != result_.previous;
  return result_;
}

bool rollout_stalled(const Motorf* poses, int n, float dt, const Vec3<float>& g, float r_goal, float window, float speed) {
  if (n < 2) return false;
  const Vec3<float>& end = poses[n - 1].translation;
  if (norm(end - g) <= r_goal) return false;
  const int m = std::clamp(static_cast<int>(std::lround(window / dt)), 1, n - 1);
  return norm(end - poses[n - 1 - m].translation) < speed * static_cast<float>(m) * dt;
}

}  // namespace gmapp::planner
