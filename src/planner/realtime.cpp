#include "gmapp/planner/realtime.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <cerrno>
#endif

#include "gmapp/core/error.hpp"

namespace gmapp::planner {

namespace {
using clock = std::chrono::steady_clock;

// Sleeps until t on the monotonic clock. On Linux with an absolute-time clock_nanosleep (what
// steady_clock reads), so a preemption between computing the wait and sleeping cannot lengthen it.
void sleep_until_abs(clock::time_point t) {
#if defined(__linux__)
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
  timespec ts;
  ts.tv_sec = static_cast<time_t>(ns / 1000000000);
  ts.tv_nsec = static_cast<long>(ns % 1000000000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
#else
  std::this_thread::sleep_until(t);
#endif
}

double percentile_us(std::vector<std::int64_t>& v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return static_cast<double>(v[i]) * 1e-3;
}
}  // namespace

RealtimeLoop::RealtimeLoop(Planner& planner, const RealtimeSettings& settings) : planner_(planner), settings_(settings) {
  if (!(settings_.control_rate >= 1.0f && settings_.control_rate <= 20000.0f) || !std::isfinite(settings_.control_rate))
    throw Error("realtime loop: control_rate must be in [1, 20000] Hz");
  if (!(settings_.spin >= 0.0) || settings_.spin > 1.0 / settings_.control_rate)
    throw Error("realtime loop: spin must be in [0, one control period] s");
}

RealtimeLoop::~RealtimeLoop() {
  if (running_) stop();
}

void RealtimeLoop::set_world(world::SnapshotPtr snapshot) {
  if (!snapshot) throw Error("realtime loop: the world snapshot is null");
  std::lock_guard<std::mutex> lock(world_mutex_);
  pending_world_ = std::move(snapshot);
}

void RealtimeLoop::set_robot_callback(RobotCallback cb) {
  if (running_) throw Error("realtime loop: set the robot callback before start()");
  callback_ = std::move(cb);
}

AgentState RealtimeLoop::state() const {
  std::lock_guard<std::mutex> lock(observed_mutex_);
  observed_.read(observed_last_);
  return observed_last_;
}

std::string RealtimeLoop::error() const {
  std::lock_guard<std::mutex> lock(error_mutex_);
  return error_;
}

void RealtimeLoop::start(const AgentState& state, const Motorf& goal) {
  if (running_) throw Error("realtime loop: already running");
  {
    std::lock_guard<std::mutex> lock(world_mutex_);
    if (!pending_world_ && !planner_.world()) throw Error("realtime loop: no world set (call set_world first)");
  }
  const float v[7] = {state.pose.translation.x, state.pose.translation.y, state.pose.translation.z, state.pose.rotor.w,
                      goal.translation.x,       goal.translation.y,       goal.translation.z};
  for (float x : v)
    if (!std::isfinite(x)) throw Error("realtime loop: the start state or the goal is not finite");
  start_ = state;
  goal_ = goal;
  observed_last_ = state;
  plans_.reset();
  states_.reset();
  observed_.reset();
  live_worlds_.clear();
  control_seq_ = 0;
  late_ns_.assign(settings_.max_recorded_ticks, 0);
  work_ns_.assign(settings_.max_recorded_ticks, 0);
  missed_ = 0;
  ticks_ = 0;
  cycles_ = 0;
  cycle_ms_sum_ = 0;
  in_control_ = -1;
  error_.clear();
  stop_ = false;
  running_ = true;
  planner_.reset();
  plan_thread_ = std::thread([this] { plan_loop(); });
  control_thread_ = std::thread([this] { control_loop(); });
#if defined(__linux__)
  if (settings_.realtime_priority) {
    sched_param sp{};
    sp.sched_priority = 80;
    fifo_ = pthread_setschedparam(control_thread_.native_handle(), SCHED_FIFO, &sp) == 0;
  }
  if (settings_.control_cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(settings_.control_cpu, &set);
    pthread_setaffinity_np(control_thread_.native_handle(), sizeof set, &set);
  }
#endif
}

TickStats RealtimeLoop::stop() {
  TickStats st;
  if (!running_ && !plan_thread_.joinable()) return st;
  stop_ = true;
  if (control_thread_.joinable()) control_thread_.join();
  if (plan_thread_.joinable()) plan_thread_.join();
  running_ = false;
  const std::size_t n = std::min(ticks_.load(), late_ns_.size());
  st.ticks = ticks_.load();
  st.missed = missed_;
  std::vector<std::int64_t> late(late_ns_.begin(), late_ns_.begin() + static_cast<std::ptrdiff_t>(n));
  std::vector<std::int64_t> work(work_ns_.begin(), work_ns_.begin() + static_cast<std::ptrdiff_t>(n));
  st.late_p50_us = percentile_us(late, 0.5);
  st.late_p99_us = percentile_us(late, 0.99);
  st.late_max_us = late.empty() ? 0.0 : static_cast<double>(*std::max_element(late.begin(), late.end())) * 1e-3;
  st.work_p50_us = percentile_us(work, 0.5);
  st.work_p99_us = percentile_us(work, 0.99);
  st.work_max_us = work.empty() ? 0.0 : static_cast<double>(*std::max_element(work.begin(), work.end())) * 1e-3;
  st.cycles = cycles_.load();
  st.cycle_mean_ms = st.cycles ? cycle_ms_sum_.load() / static_cast<double>(st.cycles) : 0.0;
  st.fifo = fifo_.load();
  return st;
}

void RealtimeLoop::plan_loop() {
  std::uint64_t seq = 0;
  AgentState s = start_;
  try {
    while (!stop_.load(std::memory_order_relaxed)) {
      world::SnapshotPtr fresh;
      {
        std::lock_guard<std::mutex> lock(world_mutex_);
        fresh = std::move(pending_world_);
        pending_world_.reset();
      }
      if (fresh) {
        planner_.set_world(fresh);
        live_worlds_.emplace_back(seq + 1, fresh);  // first used by the next plan
      } else if (live_worlds_.empty()) {
        live_worlds_.emplace_back(seq + 1, planner_.world());
      }
      states_.read(s);
      const auto t0 = clock::now();
      const PlanResult& r = planner_.plan(s, goal_);
      cycle_ms_sum_ = cycle_ms_sum_.load() + std::chrono::duration<double, std::milli>(clock::now() - t0).count();
      cycles_.fetch_add(1);
      plans_.write(PlanMsg{r.best, planner_.world().get(), ++seq});
      // Worlds the control thread has moved past can go (here, not in the tick).
      const std::uint64_t ack = control_seq_.load();
      while (live_worlds_.size() > 1 && live_worlds_[1].first <= ack) live_worlds_.erase(live_worlds_.begin());
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    error_ = e.what();
    stop_ = true;
  }
}

void RealtimeLoop::control_loop() {
  const auto& agents = planner_.agents();
  exec::ForceEngine engine(exec::cpu_grid.with_threads(1));
  const world::WorldSnapshot* current = nullptr;
  int agent = -1;
  AgentState s = start_;
  const double period = 1.0 / settings_.control_rate;
  const auto step = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(period));
  const auto spin = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(settings_.spin));
  const auto t_origin = clock::now();
  auto deadline = t_origin;
  std::size_t k = 0;
  const std::size_t cap = late_ns_.size();
  try {
    while (!stop_.load(std::memory_order_relaxed)) {
      deadline += step;
      if (spin.count() > 0) {
        sleep_until_abs(deadline - spin);
        while (clock::now() < deadline) {
        }
      } else {
        sleep_until_abs(deadline);
      }
      const auto t0 = clock::now();
      PlanMsg m;
      if (plans_.read(m)) {
        if (m.world != current) {
          // Non-owning alias: the planning thread keeps the snapshot alive until we acknowledge.
          engine.set_world(world::SnapshotPtr(world::SnapshotPtr(), m.world));
          current = m.world;
        }
        agent = m.agent;
        in_control_.store(agent, std::memory_order_relaxed);
        control_seq_.store(m.seq);
      }
      if (agent >= 0) {
        const exec::AgentQuery q = make_query(agents[agent], s, goal_);
        const exec::ForceResult f = engine.reduce_one(q);
        s = step_point_mass(agents[agent], s, goal_, f.wrench, static_cast<float>(period));
      }
      states_.write(s);
      observed_.write(s);
      if (callback_) callback_(s, std::chrono::duration<double>(t0 - t_origin).count());
      const auto t1 = clock::now();
      if (k < cap) {
        late_ns_[k] = std::chrono::duration_cast<std::chrono::nanoseconds>(t0 - deadline).count();
        work_ns_[k] = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
        if (t0 - deadline >= step || t1 > deadline + step) ++missed_;
      }
      ++k;
      ticks_.store(k, std::memory_order_relaxed);
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    error_ = std::string("control tick: ") + e.what();
    stop_ = true;
  }
}

}  // namespace gmapp::planner
