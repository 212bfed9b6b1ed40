// gmapp/planner/realtime.hpp — the planner on a robot: a planning thread looping planning cycles
// and a control thread ticking at a fixed rate (100 Hz default; 1 kHz works), joined by lock-free
// hand-offs (paper: "Planner Architecture").
//
//   planner::RealtimeLoop loop(planner, {1000.0f});          // 1 kHz control
//   loop.set_world(snapshot);                                  // any thread, any time
//   loop.start(state, goal);                                   // spawns both threads
//   ...                                                        // loop.state() from any thread
//   const planner::TickStats st = loop.stop();                 // jitter p50/p99/max, missed deadlines
//
// The control tick reads the agent now in control from a triple buffer, queries the force for the
// current pose with that agent's configuration (its own single-thread CPU engine), integrates one
// step and publishes the new state (another triple buffer the planning thread reads). The tick
// takes no lock, allocates nothing and does no I/O; a robot callback, if set, is called from it
// (what it does is the caller's business). World updates are immutable snapshots: the planning
// thread takes a new one between cycles and hands it to the control thread with its plan, so a
// plan and the forces that execute it always come from the same world; the planning thread also
// prepares the tick's force engine for each new world, so a world update costs the tick nothing.
//
// Faults (docs/reliability.md, "Faults"): a planning cycle that throws (a GPU error), overruns its
// budget or leaves the plan in control too old, a world that is not renewed (a sensor that
// stopped), a robot callback that throws. The control thread keeps its rate through all of them:
// it follows the last good plan while it is younger than max_plan_age, and brakes the robot to a
// stop when the plan or the world is too old. Each fault is reported once when it begins and once
// when it ends (faults()); after repeated failed cycles the planner can move to a fallback policy.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gmapp/planner/planner.hpp"

namespace gmapp::planner {

/// A single-producer single-consumer triple buffer: write() never waits, read() returns the newest
/// complete value. Neither allocates or locks; T is copied.
template <class T>
class TripleBuffer {
 public:
  /// Producer: publishes v.
  void write(const T& v) {
    slots_[back_] = v;
    // Swap the back slot with the middle one, marking the middle as fresh.
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }
  /// Consumer: true and the newest value in v when something was written since the last read.
  bool read(T& v) {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    v = slots_[front_];
    return true;
  }
  /// Back to empty. Only while neither side runs.
  void reset() {
    slots_ = {};
    back_ = 0;
    front_ = 1;
    middle_.store(2);
  }

 private:
  static constexpr std::uint8_t kFresh = 4, kIndex = 3;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0, front_ = 1;
  std::atomic<std::uint8_t> middle_{2};
};

struct RealtimeSettings {
  float control_rate = 100.0f;  ///< Hz
  /// The last part of each period is spun rather than slept, for punctual ticks (s). 0 = sleep only.
  double spin = 100e-6;
  /// Ticks whose timings are recorded (preallocated); later ticks still run, uncounted.
  std::size_t max_recorded_ticks = 200000;
  /// Request SCHED_FIFO for the control thread (needs the privilege; silently kept otherwise).
  bool realtime_priority = true;
  /// Pin the control thread to this CPU (-1 = no pinning).
  int control_cpu = -1;
  /// The plan in control steers while it is younger than this (s since its planning cycle began);
  /// older, the robot brakes to a stop (Fault::plan_stale) until a newer plan arrives. > 0.
  double max_plan_age = 0.5;
  /// A planning cycle still running after this long is reported while it runs (Fault::plan_overrun), s > 0.
  double plan_budget = 0.1;
  /// A world not renewed by set_world for this long brakes the robot to a stop (Fault::world_stale)
  /// until the next one, s; 0 never (a static world set once).
  double max_world_age = 0;
  /// Braking to a stop: linear and angular deceleration, m/s² and rad/s², > 0.
  float stop_decel = 2.0f, stop_angular_decel = 4.0f;
  /// When set, the planner moves to this policy after `fallback_after` failed cycles in a row (for
  /// example exec::cpu_grid behind exec::cuda); Fault::fallback is reported once.
  std::optional<exec::Policy> fallback;
  int fallback_after = 3;
  /// Pause after a failed planning cycle before the next try, s, in [0, 1].
  double retry_delay = 0.01;
};

/// What can go wrong while the loop runs.
enum class Fault : std::uint8_t {
  plan_failed,  ///< a planning cycle threw (a GPU error, say); the last good plan stays in control
  plan_overrun,  ///< the running planning cycle has taken longer than plan_budget
  plan_stale,  ///< the plan in control is older than max_plan_age: the robot brakes to a stop
  world_stale,  ///< no new world for max_world_age (a sensor that stopped): the robot brakes to a stop
  callback_failed,  ///< the robot callback threw; the ticks go on
  fallback,  ///< the planner moved to RealtimeSettings::fallback (raised only, it stays)
};
constexpr int kFaultKinds = 6;
const char* to_string(Fault f);

/// One fault's beginning (raised) or end (recovered).
struct FaultEvent {
  Fault fault = Fault::plan_failed;
  bool raised = true;  ///< false: the cause went away
  double t = 0;  ///< s since start()
  std::string message;  ///< what went wrong (raised only; at most ~150 characters from the tick)
};

/// Control-tick timing over the recorded ticks. Lateness = tick start − its deadline.
struct TickStats {
  std::size_t ticks = 0;
  std::size_t missed = 0;  ///< ticks that started a whole period or more late, or ran past the next deadline
  /// Of those, the ticks that started a whole period or more late: the thread woke late (the OS),
  /// not a tick whose work ran long (missed − missed_late).
  std::size_t missed_late = 0;
  double late_p50_us = 0, late_p99_us = 0, late_max_us = 0;
  double work_p50_us = 0, work_p99_us = 0, work_max_us = 0;  ///< time inside the tick
  std::size_t cycles = 0;  ///< planning cycles completed
  double cycle_mean_ms = 0;
  bool fifo = false;  ///< whether SCHED_FIFO was granted
  std::size_t braked = 0;  ///< ticks spent braking (plan or world too old)
  std::size_t failed_cycles = 0;  ///< planning cycles that threw
  std::size_t callback_errors = 0;  ///< robot callback calls that threw
  std::size_t faults = 0;  ///< fault events raised (each occurrence once)
  double plan_age_max_ms = 0;  ///< the oldest plan a tick steered or braked with
  std::size_t lost_fault_events = 0;  ///< tick events not logged: more than 256 between two drains
};

/// What the control thread sends a real robot each tick: the commanded state and the sim/robot time.
using RobotCallback = std::function<void(const AgentState& commanded, double t)>;

class RealtimeLoop {
 public:
  /// The planner must outlive the loop; the loop uses it from the planning thread only.
  RealtimeLoop(Planner& planner, const RealtimeSettings& settings = {});
  ~RealtimeLoop();
  RealtimeLoop(const RealtimeLoop&) = delete;
  RealtimeLoop& operator=(const RealtimeLoop&) = delete;

  /// A new world; taken by the planning thread before its next cycle. Thread-safe.
  void set_world(world::SnapshotPtr snapshot);
  /// A new goal while running (from one thread at a time); the next planning cycle plans towards
  /// it and hands it to the tick with its plan. Throws gmapp::Error if not finite.
  void set_goal(const Motorf& goal);
  /// Called from the control tick with each commanded state (set before start()).
  void set_robot_callback(RobotCallback cb);
  /// Starts both threads. Throws gmapp::Error if running, if no world was set, or on bad settings.
  void start(const AgentState& state, const Motorf& goal);
  /// Stops and joins both threads; the statistics of the run.
  TickStats stop();
  bool running() const { return running_.load(); }
  /// Newest robot state (thread-safe copy).
  AgentState state() const;
  /// Agent in control (-1 before the first plan).
  int agent_in_control() const { return in_control_.load(); }
  std::size_t ticks() const { return ticks_.load(); }
  /// Planning cycles completed since start().
  std::size_t planning_cycles() const { return cycles_.load(); }
  /// Each recorded tick's lateness against its deadline, ns (after stop(); the ticks of the last run
  /// up to RealtimeSettings::max_recorded_ticks): where a long run's misses came from.
  std::vector<std::int64_t> lateness_ns() const;
  /// An exception the loop stopped on (empty when none): only what it cannot survive, such as a
  /// fallback policy that cannot be had. Faults it survives are in faults().
  std::string error() const;
  /// Every fault event since start(), in order (thread-safe copy). What the control tick raises
  /// is collected without a lock or an allocation in the tick and appears here at once.
  std::vector<FaultEvent> faults() const;
  /// The faults now active: bit (1 << Fault).
  unsigned active_faults() const { return active_.load(); }

 private:
  struct PlanMsg {
    int agent = -1;
    exec::ForceEngine* engine = nullptr;  ///< the tick's engine over the plan's world
    Motorf goal;  ///< the goal the plan steers to
    std::int64_t cycle_start_ns = 0;  ///< when the cycle that made the plan began (steady clock)
    std::uint64_t seq = 0;
  };
  /// A world the control thread may still use, with the tick's engine over it, from plan `seq` on.
  struct LiveWorld {
    std::uint64_t seq = 0;
    world::SnapshotPtr world;
    std::unique_ptr<exec::ForceEngine> engine;
  };
  /// A fault event raised by the tick: fixed size, no allocation.
  struct TickEvent {
    Fault fault = Fault::plan_failed;
    bool raised = true;
    std::int64_t t_ns = 0;
    char message[152] = {};
  };
  void plan_loop();
  void control_loop();
  void take_world(std::uint64_t seq);
  bool plan_once(AgentState& s, std::uint64_t seq, int& failures, bool& failing, bool& fell_back);
  void log_fault(Fault f, bool raised, std::int64_t t_ns, std::string message);
  void push_tick_event(Fault f, bool raised, std::int64_t t_ns, const char* message);
  void drain_tick_events() const;  ///< under faults_mutex_
  AgentState brake(const AgentState& s, float dt) const;

  Planner& planner_;
  RealtimeSettings settings_;
  RobotCallback callback_;
  Motorf goal_;  ///< planning thread's (start() sets it)
  Motorf start_goal_;  ///< the control thread's until the first plan
  TripleBuffer<Motorf> goals_;  ///< set_goal() to the planning thread
  std::thread plan_thread_, control_thread_;
  std::atomic<bool> running_{false}, stop_{false}, fifo_{false};
  std::atomic<int> in_control_{-1};
  std::atomic<std::size_t> ticks_{0}, cycles_{0};
  std::atomic<double> cycle_ms_sum_{0};
  TripleBuffer<PlanMsg> plans_;
  TripleBuffer<AgentState> states_;
  // The newest state for state(): the tick writes a triple buffer; observers read it one at a time
  // under a mutex that the tick never takes.
  mutable TripleBuffer<AgentState> observed_;
  mutable std::mutex observed_mutex_;
  mutable AgentState observed_last_;
  AgentState start_;
  // World hand-over: set_world() stores under the mutex (planning side only); the snapshots the
  // control thread may still read are kept alive until it acknowledges a newer plan.
  std::mutex world_mutex_;
  world::SnapshotPtr pending_world_;
  std::vector<LiveWorld> live_worlds_;
  std::atomic<std::uint64_t> control_seq_{0};
  std::atomic<std::int64_t> world_ns_{0};  ///< when the newest world was handed in
  std::atomic<std::int64_t> cycle_start_ns_{0};  ///< the running cycle's start; 0 between cycles
  std::int64_t origin_ns_ = 0;  ///< start()
  std::vector<std::int64_t> late_ns_, work_ns_;
  std::size_t missed_ = 0, missed_late_ = 0, braked_ = 0, callback_errors_ = 0;
  std::int64_t plan_age_max_ns_ = 0;
  std::atomic<std::size_t> failed_cycles_{0};
  mutable std::mutex error_mutex_;
  std::string error_;
  // Fault events: the planning thread appends to the log under the mutex; the tick writes a
  // single-producer ring that whoever holds the mutex drains into the log.
  static constexpr std::size_t kRing = 256;
  mutable std::mutex faults_mutex_;
  mutable std::vector<FaultEvent> fault_log_;
  std::array<TickEvent, kRing> ring_{};
  std::atomic<std::size_t> ring_head_{0};
  mutable std::atomic<std::size_t> ring_tail_{0};
  std::size_t ring_lost_ = 0;  ///< tick events that found the ring full (control thread)
  std::atomic<unsigned> active_{0};
  std::atomic<std::size_t> raised_{0};
};

}  // namespace gmapp::planner
