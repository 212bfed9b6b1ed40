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

std::int64_t ns_of(clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}
std::int64_t ns_from_s(double s) { return static_cast<std::int64_t>(s * 1e9); }

double percentile_us(std::vector<std::int64_t>& v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return static_cast<double>(v[i]) * 1e-3;
}
}  // namespace

const char* to_string(Fault f) {
  switch (f) {
    case Fault::plan_failed: return "plan_failed";
    case Fault::plan_overrun: return "plan_overrun";
    case Fault::plan_stale: return "plan_stale";
    case Fault::world_stale: return "world_stale";
    case Fault::callback_failed: return "callback_failed";
    case Fault::fallback: return "fallback";
  }
  return "unknown";
}

RealtimeLoop::RealtimeLoop(Planner& planner, const RealtimeSettings& settings) : planner_(planner), settings_(settings) {
  if (!(settings_.control_rate >= 1.0f && settings_.control_rate <= 20000.0f) || !std::isfinite(settings_.control_rate))
    throw Error("realtime loop: control_rate must be in [1, 20000] Hz");
  if (!(settings_.spin >= 0.0) || settings_.spin > 1.0 / settings_.control_rate)
    throw Error("realtime loop: spin must be in [0, one control period] s");
  const RealtimeSettings& r = settings_;
  if (!(r.max_plan_age > 0.0) || !std::isfinite(r.max_plan_age))
    throw Error("realtime loop: max_plan_age must be finite and > 0 s");
  if (!(r.plan_budget > 0.0) || !std::isfinite(r.plan_budget)) throw Error("realtime loop: plan_budget must be finite and > 0 s");
  if (!(r.max_world_age >= 0.0) || !std::isfinite(r.max_world_age))
    throw Error("realtime loop: max_world_age must be finite and >= 0 s (0: not checked)");
  if (!(r.stop_decel > 0.0f) || !std::isfinite(r.stop_decel) || !(r.stop_angular_decel > 0.0f) ||
      !std::isfinite(r.stop_angular_decel))
    throw Error("realtime loop: stop_decel and stop_angular_decel must be finite and > 0");
  if (r.fallback_after < 1) throw Error("realtime loop: fallback_after must be >= 1");
  if (!(r.retry_delay >= 0.0 && r.retry_delay <= 1.0)) throw Error("realtime loop: retry_delay must be in [0, 1] s");
}

RealtimeLoop::~RealtimeLoop() {
  if (running_) stop();
}

void RealtimeLoop::set_world(world::SnapshotPtr snapshot) {
  if (!snapshot) throw Error("realtime loop: the world snapshot is null");
  std::lock_guard<std::mutex> lock(world_mutex_);
  pending_world_ = std::move(snapshot);
  world_ns_.store(ns_of(clock::now()));
}

void RealtimeLoop::set_goal(const Motorf& goal) {
  const float v[7] = {goal.rotor.w,       goal.rotor.x,       goal.rotor.y,      goal.rotor.z,
                      goal.translation.x, goal.translation.y, goal.translation.z};
  for (float x : v)
    if (!std::isfinite(x)) throw Error("realtime loop: the goal is not finite");
  goals_.write(goal);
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

std::vector<std::int64_t> RealtimeLoop::lateness_ns() const {
  if (running_) throw Error("realtime loop: lateness_ns() is read after stop()");
  const std::size_t n = std::min(ticks_.load(), late_ns_.size());
  return std::vector<std::int64_t>(late_ns_.begin(), late_ns_.begin() + static_cast<std::ptrdiff_t>(n));
}

std::vector<FaultEvent> RealtimeLoop::faults() const {
  std::lock_guard<std::mutex> lock(faults_mutex_);
  drain_tick_events();
  return fault_log_;
}

void RealtimeLoop::drain_tick_events() const {
  const std::size_t head = ring_head_.load(std::memory_order_acquire);
  std::size_t tail = ring_tail_.load(std::memory_order_relaxed);
  for (; tail != head; ++tail) {
    const TickEvent& e = ring_[tail % kRing];
    fault_log_.push_back(FaultEvent{e.fault, e.raised, static_cast<double>(e.t_ns - origin_ns_) * 1e-9, e.message});
  }
  ring_tail_.store(tail, std::memory_order_release);
}

void RealtimeLoop::log_fault(Fault f, bool raised, std::int64_t t_ns, std::string message) {
  const unsigned bit = 1u << static_cast<unsigned>(f);
  if (raised) {
    active_.fetch_or(bit);
    raised_.fetch_add(1);
  } else {
    active_.fetch_and(~bit);
  }
  std::lock_guard<std::mutex> lock(faults_mutex_);
  drain_tick_events();
  fault_log_.push_back(FaultEvent{f, raised, static_cast<double>(t_ns - origin_ns_) * 1e-9, std::move(message)});
}

void RealtimeLoop::push_tick_event(Fault f, bool raised, std::int64_t t_ns, const char* message) {
  const unsigned bit = 1u << static_cast<unsigned>(f);
  if (raised) {
    active_.fetch_or(bit, std::memory_order_relaxed);
    raised_.fetch_add(1, std::memory_order_relaxed);
  } else {
    active_.fetch_and(~bit, std::memory_order_relaxed);
  }
  const std::size_t head = ring_head_.load(std::memory_order_relaxed);
  if (head - ring_tail_.load(std::memory_order_acquire) >= kRing) {
    ++ring_lost_;
    return;
  }
  TickEvent& e = ring_[head % kRing];
  e.fault = f;
  e.raised = raised;
  e.t_ns = t_ns;
  std::size_t i = 0;
  if (message)
    for (; message[i] != '\0' && i + 1 < sizeof e.message; ++i) e.message[i] = message[i];
  e.message[i] = '\0';
  ring_head_.store(head + 1, std::memory_order_release);
}

AgentState RealtimeLoop::brake(const AgentState& s, float dt) const {
  auto slow = [dt](const Vec3<float>& v, float decel) {
    const float m = norm(v), dv = decel * dt;
    return m <= dv ? Vec3<float>{} : v * ((m - dv) / m);
  };
  AgentState n;
  n.twist = Twist<float>(slow(s.twist.angular, settings_.stop_angular_decel), slow(s.twist.linear, settings_.stop_decel));
  // The point mass's kinematics (translate_point_mass): body-frame twist, rotor then translation.
  n.pose = Motorf((s.pose.rotor * Rotor<float>::from_rotation_vector(n.twist.angular * dt)).normalized(),
                  s.pose.translation + s.pose.rotor.rotate(n.twist.linear * dt));
  return n;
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
  start_goal_ = goal;
  observed_last_ = state;
  plans_.reset();
  goals_.reset();
  states_.reset();
  observed_.reset();
  live_worlds_.clear();
  control_seq_ = 0;
  late_ns_.assign(settings_.max_recorded_ticks, 0);
  work_ns_.assign(settings_.max_recorded_ticks, 0);
  missed_ = missed_late_ = braked_ = callback_errors_ = ring_lost_ = 0;
  plan_age_max_ns_ = 0;
  failed_cycles_ = 0;
  {
    std::lock_guard<std::mutex> lock(faults_mutex_);
    fault_log_.clear();
    ring_head_ = 0;
    ring_tail_ = 0;
  }
  active_ = 0;
  raised_ = 0;
  cycle_start_ns_ = 0;
  origin_ns_ = ns_of(clock::now());
  {
    std::lock_guard<std::mutex> lock(world_mutex_);
    if (!pending_world_) world_ns_ = origin_ns_;  // the planner's own world counts from now
  }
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
  st.missed_late = missed_late_;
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
  st.braked = braked_;
  st.failed_cycles = failed_cycles_.load();
  st.callback_errors = callback_errors_;
  st.faults = raised_.load();
  st.plan_age_max_ms = static_cast<double>(plan_age_max_ns_) * 1e-6;
  st.lost_fault_events = ring_lost_;
  return st;
}

void RealtimeLoop::take_world(std::uint64_t seq) {
  world::SnapshotPtr fresh;
  {
    std::lock_guard<std::mutex> lock(world_mutex_);
    fresh = std::move(pending_world_);
    pending_world_.reset();
  }
  if (!fresh && !live_worlds_.empty()) return;
  if (!fresh) fresh = planner_.world();
  // The tick's engine, prepared here rather than in the tick. A one-thread grid engine: the tick
  // queries one pose.
  auto engine = std::make_unique<exec::ForceEngine>(exec::cpu_grid.with_threads(1));
  engine->set_world(fresh);
  (void)engine->reduce_one(make_query(planner_.agents()[0], start_, goal_));  // its first query's allocations happen here
  try {
    if (fresh != planner_.world()) planner_.set_world(fresh);
  } catch (...) {
    std::lock_guard<std::mutex> lock(world_mutex_);
    if (!pending_world_) pending_world_ = std::move(fresh);  // tried again next cycle, unless a newer one came
    throw;
  }
  live_worlds_.push_back(LiveWorld{seq + 1, std::move(fresh), std::move(engine)});  // first used by the next plan
}

bool RealtimeLoop::plan_once(AgentState& s, std::uint64_t seq, int& failures, bool& failing, bool& fell_back) {
  const auto t0 = clock::now();
  const std::int64_t t0_ns = ns_of(t0);
  std::string what;
  int best = -1;
  cycle_start_ns_.store(t0_ns);
  try {
    take_world(seq);
    states_.read(s);
    goals_.read(goal_);
    best = planner_.plan(s, goal_, static_cast<double>(t0_ns) * 1e-9).best;
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
    what = "unknown exception";
  }
  cycle_start_ns_.store(0);
  if (what.empty() && best >= 0) {
    cycle_ms_sum_ = cycle_ms_sum_.load() + std::chrono::duration<double, std::milli>(clock::now() - t0).count();
    cycles_.fetch_add(1);
    if (failing) log_fault(Fault::plan_failed, false, ns_of(clock::now()), {});
    failing = false;
    failures = 0;
    plans_.write(PlanMsg{best, live_worlds_.back().engine.get(), goal_, t0_ns, seq + 1});
    return true;
  }
  if (what.empty()) what = "the planner selected no agent";
  failed_cycles_.fetch_add(1);
  ++failures;
  if (!failing) log_fault(Fault::plan_failed, true, ns_of(clock::now()), what);
  failing = true;
  if (settings_.fallback && !fell_back && failures >= settings_.fallback_after) {
    planner_.set_policy(*settings_.fallback);  // throws where it cannot be had: the loop stops
    fell_back = true;
    log_fault(Fault::fallback, true, ns_of(clock::now()),
              "after " + std::to_string(failures) + " failed planning cycles the planner runs on " +
                  exec::to_string(settings_.fallback->backend) + " (last error: " + what + ")");
  }
  const auto until =
      clock::now() + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(settings_.retry_delay));
  while (!stop_.load(std::memory_order_relaxed) && clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return false;
}

void RealtimeLoop::plan_loop() {
  std::uint64_t seq = 0;
  AgentState s = start_;
  int failures = 0;
  bool failing = false, fell_back = false;
  try {
    while (!stop_.load(std::memory_order_relaxed)) {
      if (plan_once(s, seq, failures, failing, fell_back)) ++seq;
      {
        std::lock_guard<std::mutex> lock(faults_mutex_);
        drain_tick_events();
      }
      // Worlds (and their tick engines) the control thread has moved past can go: here, not in the tick.
      const std::uint64_t ack = control_seq_.load();
      while (live_worlds_.size() > 1 && live_worlds_[1].seq <= ack) live_worlds_.erase(live_worlds_.begin());
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(error_mutex_);
    error_ = e.what();
    stop_ = true;
  }
}

void RealtimeLoop::control_loop() {
  const auto& agents = planner_.agents();
  exec::ForceEngine* engine = nullptr;
  int agent = -1;
  std::int64_t plan_ns = 0;
  AgentState s = start_;
  Motorf goal = start_goal_;
  const double period = 1.0 / settings_.control_rate;
  const auto step = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(period));
  const auto spin = std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(settings_.spin));
  const std::int64_t max_plan_age = ns_from_s(settings_.max_plan_age), budget = ns_from_s(settings_.plan_budget),
                     max_world_age = ns_from_s(settings_.max_world_age);
  bool active[kFaultKinds] = {};
  const auto fault = [&](Fault f, bool on, std::int64_t t, const char* message) {
    bool& a = active[static_cast<int>(f)];
    if (a == on) return;  // once per occurrence
    a = on;
    push_tick_event(f, on, t, on ? message : nullptr);
  };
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
      const std::int64_t now = ns_of(t0);
      PlanMsg m;
      if (plans_.read(m)) {
        engine = m.engine;
        agent = m.agent;
        goal = m.goal;
        plan_ns = m.cycle_start_ns;
        in_control_.store(agent, std::memory_order_relaxed);
        control_seq_.store(m.seq);
      }
      const std::int64_t running = cycle_start_ns_.load(std::memory_order_relaxed);
      fault(Fault::plan_overrun, running != 0 && now - running > budget, now,
            "the planning cycle has run longer than plan_budget");
      const std::int64_t age = agent >= 0 ? now - plan_ns : 0;
      plan_age_max_ns_ = std::max(plan_age_max_ns_, age);
      const bool stale_plan = agent >= 0 && age > max_plan_age;
      fault(Fault::plan_stale, stale_plan, now, "the plan in control is older than max_plan_age: braking to a stop");
      const bool stale_world = max_world_age > 0 && now - world_ns_.load(std::memory_order_relaxed) > max_world_age;
      fault(Fault::world_stale, stale_world, now, "no new world for max_world_age: braking to a stop");
      if (stale_plan || stale_world) {
        s = brake(s, static_cast<float>(period));
        ++braked_;
      } else if (agent >= 0) {
        const exec::AgentQuery q = make_query(agents[agent], s, goal);
        const exec::ForceResult f = engine->reduce_one(q);
        s = step_point_mass(agents[agent], s, goal, f.wrench, static_cast<float>(period));
      }
      states_.write(s);
      observed_.write(s);
      if (callback_) {
        try {
          callback_(s, std::chrono::duration<double>(t0 - t_origin).count());
          fault(Fault::callback_failed, false, now, nullptr);
        } catch (const std::exception& e) {
          ++callback_errors_;
          fault(Fault::callback_failed, true, now, e.what());
        } catch (...) {
          ++callback_errors_;
          fault(Fault::callback_failed, true, now, "the robot callback threw a non-standard exception");
        }
      }
      const auto t1 = clock::now();
      if (k < cap) {
        late_ns_[k] = std::chrono::duration_cast<std::chrono::nanoseconds>(t0 - deadline).count();
        work_ns_[k] = std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count();
        if (t0 - deadline >= step) {
          ++missed_;
          ++missed_late_;
        } else if (t1 > deadline + step) {
          ++missed_;
        }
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
