// Planning and control threads: the lock-free hand-off, the control tick (no allocation), world
// switches while running, and bad input. Timing goals are measured by `gmapp control`, not here.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <new>
#include <thread>

#include "gmapp/core/error.hpp"
#include "gmapp/planner/realtime.hpp"
#include "gmapp/world/primitives.hpp"

// Allocation counter per thread: the control tick must not allocate.
namespace {
thread_local std::size_t t_allocations = 0;
}
void* operator new(std::size_t n) {
  ++t_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace gmapp::planner {
namespace {

struct Pair {
  long a = 0, b = 0;
};

TEST(TripleBuffer, ConsumerSeesNewestCompleteValuesInOrder) {
  TripleBuffer<Pair> tb;
  Pair v;
  EXPECT_FALSE(tb.read(v));
  constexpr long kN = 300000;
  std::thread producer([&] {
    for (long i = 1; i <= kN; ++i) tb.write(Pair{i, -i});
  });
  long last = 0, reads = 0;
  bool torn = false, backwards = false;
  while (last < kN) {
    if (tb.read(v)) {
      torn |= v.b != -v.a;
      backwards |= v.a < last;
      last = v.a;
      ++reads;
    }
  }
  producer.join();
  EXPECT_FALSE(torn);
  EXPECT_FALSE(backwards);
  EXPECT_EQ(last, kN);
  EXPECT_GT(reads, 0);
  EXPECT_FALSE(tb.read(v));  // nothing new
}

world::SnapshotPtr wall_snapshot(float y) {
  world::Box b;
  b.size = {1.0f, 0.08f, 1.0f};
  b.pose = Motorf::from_translation({3.0f, y, 0.0f});  // off to the side: free path to the goal
  return world::make_snapshot(world::sample(b, 0.02f));
}

TEST(Realtime, ControlTicksMoveTheRobotToTheGoalWithoutAllocating) {
  PlannerSettings ps;
  ps.steps = 40;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings rs;
  rs.control_rate = 1000.0f;
  rs.realtime_priority = false;
  RealtimeLoop loop(planner, rs);
  loop.set_world(wall_snapshot(0.0f));
  std::atomic<std::size_t> calls{0}, allocs_at_50{0}, allocs_late{0};
  loop.set_robot_callback([&](const AgentState&, double) {
    const std::size_t k = calls.fetch_add(1) + 1;
    if (k == 50) allocs_at_50 = t_allocations;
    allocs_late = t_allocations;
  });
  AgentState s;
  const Motorf goal = Motorf::from_translation({0.0f, 0.5f, 0.0f});
  loop.start(s, goal);
  EXPECT_THROW(loop.start(s, goal), Error);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  // A world update while running: taken between cycles, the old one released after the hand-over.
  loop.set_world(wall_snapshot(0.2f));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_GT(st.ticks, 1000u);
  EXPECT_EQ(calls.load(), st.ticks);
  EXPECT_GT(st.cycles, 5u);
  EXPECT_GE(loop.agent_in_control(), 0);
  EXPECT_EQ(allocs_late.load(), allocs_at_50.load()) << "the control tick allocated after warm-up";
  const AgentState end = loop.state();
  // 2 s of the overdamped attractor (slow time constant ≈ 2.3 s) take 0.5 m down to about 0.2 m.
  EXPECT_LT(norm(end.pose.translation - goal.translation), 0.3f) << "the robot should have moved towards the goal";
  EXPECT_GT(end.pose.translation.y, 0.2f);
  EXPECT_GE(st.late_max_us, st.late_p99_us);
  EXPECT_GE(st.late_p99_us, st.late_p50_us);
  EXPECT_GT(st.work_p50_us, 0.0);
}

TEST(Realtime, ANewGoalWhileRunningIsPlannedAndSteeredTo) {
  PlannerSettings ps;
  ps.steps = 30;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings rs;
  rs.control_rate = 500.0f;
  rs.realtime_priority = false;
  RealtimeLoop loop(planner, rs);
  loop.set_world(wall_snapshot(0.0f));
  loop.start(AgentState{}, Motorf::from_translation({0.0f, 0.5f, 0.0f}));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GT(loop.state().pose.translation.y, 0.0f);
  const Motorf other = Motorf::from_translation({0.0f, -0.5f, 0.0f});
  loop.set_goal(other);
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  EXPECT_THROW(loop.set_goal(Motorf::from_translation({std::nanf(""), 0.0f, 0.0f})), Error);
  loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_LT(loop.state().pose.translation.y, -0.2f) << "the robot turned to the new goal";
}

TEST(Realtime, BadInputIsRejected) {
  PlannerSettings ps;
  ps.steps = 10;
  Planner planner(apf_pair(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings bad;
  bad.control_rate = 0.0f;
  EXPECT_THROW(RealtimeLoop(planner, bad), Error);
  bad.control_rate = 1000.0f;
  bad.spin = 0.01;  // longer than the period
  EXPECT_THROW(RealtimeLoop(planner, bad), Error);
  RealtimeLoop loop(planner);
  AgentState s;
  EXPECT_THROW(loop.start(s, Motorf()), Error);  // no world
  EXPECT_THROW(loop.set_world(nullptr), Error);
  loop.set_world(wall_snapshot(0.0f));
  s.pose.translation.x = std::nanf("");
  EXPECT_THROW(loop.start(s, Motorf()), Error);
  EXPECT_FALSE(loop.running());
  const TickStats st = loop.stop();  // stopping a loop that never ran is harmless
  EXPECT_EQ(st.ticks, 0u);
}

}  // namespace
}  // namespace gmapp::planner
