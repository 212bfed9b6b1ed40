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
// plan and the forces that execute it always come from the same world.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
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
};

/// Control-tick timing over the recorded ticks. Lateness = tick start − its deadline.
struct TickStats {
  std::size_t ticks = 0;
  std::size_t missed = 0;  ///< ticks that started a whole period or more late, or ran past the next deadline
  double late_p50_us = 0, late_p99_us = 0, late_max_us = 0;
  double work_p50_us = 0, work_p99_us = 0, work_max_us = 0;  ///< time inside the tick
  std::size_t cycles = 0;  ///< planning cycles completed
  double cycle_mean_ms = 0;
  bool fifo = false;  ///< whether SCHED_FIFO was granted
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
  /// An exception the planning thread stopped on (empty when none).
  std::string error() const;

 private:
  struct PlanMsg {
    int agent = -1;
    const world::WorldSnapshot* world = nullptr;
    std::uint64_t seq = 0;
  };
  void plan_loop();
  void control_loop();

  Planner& planner_;
  RealtimeSettings settings_;
  RobotCallback callback_;
  Motorf goal_;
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
  std::vector<std::pair<std::uint64_t, world::SnapshotPtr>> live_worlds_;
  std::atomic<std::uint64_t> control_seq_{0};
  std::vector<std::int64_t> late_ns_, work_ns_;
  std::size_t missed_ = 0;
  mutable std::mutex error_mutex_;
  std::string error_;
};

}  // namespace gmapp::planner
