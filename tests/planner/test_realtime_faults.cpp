// Faults the real-time loop must survive (docs/reliability.md, "Faults"): a planning cycle that
// fails (the GPU's error path, injected through RolloutOptions::inject_failures), repeated
// failures and the fallback policy, no GPU, a sensor that stops, old and out-of-order frames, world
// updates during cycles, a cycle that overruns, a robot callback that throws. In each, the control
// thread keeps ticking, the fault is reported once when it begins and once when it ends, and the
// loop recovers. Rates are checked loosely (these run under sanitizers on two cores); the jitter
// itself is measured by `gmapp control`.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/planner/realtime.hpp"
#include "gmapp/world/primitives.hpp"

namespace gmapp::planner {
namespace {

using namespace std::chrono_literals;

world::SnapshotPtr side_wall(float y = 0.0f) {
  world::Box b;
  b.size = {1.0f, 0.08f, 1.0f};
  b.pose = Motorf::from_translation({3.0f, y, 0.0f});  // off to the side: a free path to the goal
  return world::make_snapshot(world::sample(b, 0.02f));
}

const Motorf kGoal = Motorf::from_translation({0.0f, 0.5f, 0.0f});

RealtimeSettings quiet_settings(float rate = 500.0f) {
  RealtimeSettings rs;
  rs.control_rate = rate;
  rs.realtime_priority = false;
  rs.spin = 0.0;
  return rs;
}

struct Count {
  int raised = 0, cleared = 0;
  std::string first_message;
};
Count count(const std::vector<FaultEvent>& events, Fault f) {
  Count c;
  for (const FaultEvent& e : events) {
    if (e.fault != f) continue;
    if (e.raised && c.raised++ == 0) c.first_message = e.message;
    if (!e.raised) ++c.cleared;
  }
  return c;
}

// Waits up to `limit` for pred(); true when it held.
bool wait_for(const std::function<bool()>& pred, std::chrono::milliseconds limit = 10000ms) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(2ms);
  }
  return pred();
}

bool active(const RealtimeLoop& loop, Fault f) { return (loop.active_faults() >> static_cast<unsigned>(f)) & 1u; }

float speed(const AgentState& s) { return norm(s.twist.linear); }

// At least half the ticks a period of `rate` gives over `seconds`: the tick kept running.
void expect_rate_held(std::size_t ticks, float rate, double seconds) {
  EXPECT_GE(static_cast<double>(ticks), 0.5 * rate * seconds) << "the control thread did not keep its rate";
}

TEST(RealtimeFaults, FailedCyclesMidRunKeepTheLastPlanAndRecover) {
  PlannerSettings ps;
  ps.steps = 30;
  ps.gpu.inject_failures = std::make_shared<std::atomic<int>>(0);
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings rs = quiet_settings();
  rs.retry_delay = 0.01;
  RealtimeLoop loop(planner, rs);
  loop.set_world(side_wall());
  loop.start(AgentState{}, kGoal);
  ASSERT_TRUE(wait_for([&] { return loop.agent_in_control() >= 0; }));
  std::this_thread::sleep_for(200ms);
  const int agent = loop.agent_in_control();
  const auto t0 = std::chrono::steady_clock::now();
  ps.gpu.inject_failures->store(6);  // the next six cycles fail as a GPU launch would
  ASSERT_TRUE(wait_for([&] { return active(loop, Fault::plan_failed); }));
  const float y_during = loop.state().pose.translation.y;
  EXPECT_EQ(loop.agent_in_control(), agent) << "the last good plan stays in control";
  ASSERT_TRUE(wait_for([&] { return ps.gpu.inject_failures->load() == 0 && !active(loop, Fault::plan_failed); }));
  const std::size_t ticks_before = loop.ticks();
  std::this_thread::sleep_for(300ms);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_EQ(st.failed_cycles, 6u);
  const Count c = count(loop.faults(), Fault::plan_failed);
  EXPECT_EQ(c.raised, 1) << "reported once per occurrence";
  EXPECT_EQ(c.cleared, 1) << "and once when it ended";
  EXPECT_NE(c.first_message.find("injected failure"), std::string::npos) << c.first_message;
  EXPECT_EQ(st.braked, 0u) << "six 10 ms retries leave the plan younger than max_plan_age";
  EXPECT_GT(loop.state().pose.translation.y, y_during) << "the robot kept moving on the last good plan";
  EXPECT_GT(st.ticks - ticks_before, 0u);
  expect_rate_held(st.ticks, rs.control_rate, seconds);
  EXPECT_EQ(loop.active_faults(), 0u);
}

TEST(RealtimeFaults, RepeatedFailuresMoveThePlannerToTheFallbackPolicy) {
  PlannerSettings ps;
  ps.steps = 30;
  ps.gpu.inject_failures = std::make_shared<std::atomic<int>>(0);
  Planner planner(multi_ensemble(), ps, exec::cpu_scalar.with_threads(1));
  RealtimeSettings rs = quiet_settings();
  rs.fallback = exec::cpu_grid.with_threads(1);
  rs.fallback_after = 3;
  RealtimeLoop loop(planner, rs);
  loop.set_world(side_wall());
  loop.start(AgentState{}, kGoal);
  ASSERT_TRUE(wait_for([&] { return loop.agent_in_control() >= 0; }));
  ps.gpu.inject_failures->store(3);  // exactly fallback_after: the fallback's first cycle succeeds
  ASSERT_TRUE(wait_for([&] { return count(loop.faults(), Fault::fallback).raised == 1 && !active(loop, Fault::plan_failed); }));
  std::this_thread::sleep_for(100ms);
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_EQ(planner.engine().policy().backend, exec::Backend::cpu_grid);
  const std::vector<FaultEvent> ev = loop.faults();
  const Count fb = count(ev, Fault::fallback);
  EXPECT_EQ(fb.raised, 1);
  EXPECT_NE(fb.first_message.find("grid"), std::string::npos) << fb.first_message;
  EXPECT_EQ(count(ev, Fault::plan_failed).raised, 1);
  EXPECT_EQ(st.failed_cycles, 3u);
  EXPECT_GT(st.cycles, 1u);
}

// Without a GPU a CUDA policy is refused by name, and a planner asked to move to one keeps working
// on what it had; with one, the planner moves and back.
TEST(RealtimeFaults, NoGpuIsAClearErrorAndLeavesThePlannerAsItWas) {
  PlannerSettings ps;
  ps.steps = 20;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  planner.set_world(side_wall());
  AgentState s;
  const int before = planner.plan(s, kGoal).best;
  if (!exec::cuda_available()) {
    try {
      planner.set_policy(exec::cuda);
      ADD_FAILURE() << "set_policy(exec::cuda) without a GPU did not throw";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("exec::cuda"), std::string::npos) << e.what();
    }
    EXPECT_THROW(Planner(multi_ensemble(), ps, exec::cuda), Error);
    EXPECT_EQ(planner.engine().policy().backend, exec::Backend::cpu_grid);
  } else {
    planner.set_policy(exec::cuda);
    EXPECT_TRUE(planner.gpu_rollouts());
    planner.set_policy(exec::cpu_grid.with_threads(1));
  }
  EXPECT_FALSE(planner.gpu_rollouts());
  EXPECT_EQ(planner.plan(s, kGoal).best, before) << "the planner plans as before, in the world it had";
}

TEST(RealtimeFaults, ASensorThatStopsBrakesTheRobotUntilItResumes) {
  PlannerSettings ps;
  ps.steps = 30;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings rs = quiet_settings();
  rs.max_world_age = 0.15;
  RealtimeLoop loop(planner, rs);
  const world::SnapshotPtr w = side_wall();
  loop.set_world(w);
  loop.start(AgentState{}, kGoal);
  const auto feed = [&](std::chrono::milliseconds for_how_long) {  // a 30 FPS camera
    const auto until = std::chrono::steady_clock::now() + for_how_long;
    while (std::chrono::steady_clock::now() < until) {
      loop.set_world(w);
      std::this_thread::sleep_for(33ms);
    }
  };
  feed(400ms);
  EXPECT_FALSE(active(loop, Fault::world_stale));
  EXPECT_GT(speed(loop.state()), 0.01f) << "the robot should be on its way";
  // The sensor stops.
  ASSERT_TRUE(wait_for([&] { return active(loop, Fault::world_stale); }, 2000ms));
  ASSERT_TRUE(wait_for([&] { return speed(loop.state()) == 0.0f; }, 2000ms)) << "braked to a stop";
  const Vec3<float> held = loop.state().pose.translation;
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(norm(loop.state().pose.translation - held), 0.0f) << "stopped means stopped";
  // It resumes.
  feed(300ms);
  EXPECT_FALSE(active(loop, Fault::world_stale));
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_GT(norm(loop.state().pose.translation - held), 0.0f) << "moving again";
  const Count c = count(loop.faults(), Fault::world_stale);
  EXPECT_EQ(c.raised, 1);
  EXPECT_EQ(c.cleared, 1);
  EXPECT_GT(st.braked, 0u);
}

// Frames that arrive old or out of order are dropped by FrameSync and never reach the world; the
// world the loop gets comes only from fused sets, and the ticks go on.
TEST(RealtimeFaults, OldAndOutOfOrderFramesNeverReachTheWorld) {
  perception::FrameSync sync(2, 0.01, 0.2);
  perception::Pipeline pipeline;
  PlannerSettings ps;
  ps.steps = 20;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeLoop loop(planner, quiet_settings());
  loop.set_world(side_wall());
  loop.start(AgentState{}, kGoal);
  // A wall of points 1 m to the side, seen by both sensors.
  perception::PointCloud cloud;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) cloud.push_back(1.0f, -0.5f + 0.05f * i, -0.5f + 0.05f * j);
  const auto shared = std::make_shared<const perception::PointCloud>(cloud);
  std::vector<perception::SensorFrame> frames;
  int fused = 0;
  const auto push = [&](int sensor, double stamp) {
    sync.push(sensor, shared, Motorf(), stamp);
    if (sync.pop(frames)) {
      loop.set_world(world::make_snapshot(pipeline.run(frames).world));
      ++fused;
    }
  };
  double t = 10.0;
  for (int k = 0; k < 20; ++k, t += 0.033) {
    push(0, t);
    push(1, t + 0.002);
    push(0, t - 0.5);  // old: beyond the timeout
    push(1, t - 0.02);  // out of order: older than what sensor 1 sent
    std::this_thread::sleep_for(5ms);
  }
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_EQ(fused, 20) << "every in-order pair fused, nothing else";
  EXPECT_EQ(sync.dropped(), 40u) << "each old and each out-of-order frame dropped and counted";
  EXPECT_GT(st.ticks, 0u);
  EXPECT_EQ(st.failed_cycles, 0u);
}

// A world handed in while a cycle runs is taken before the next cycle; the tick's engine for it is
// prepared by the planning thread. Many updates during long cycles: no error, no fault.
TEST(RealtimeFaults, WorldUpdatesDuringCyclesAreTakenBetweenThem) {
  PlannerSettings ps;
  ps.steps = 200;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings rs = quiet_settings();
  rs.max_plan_age = 5.0;
  rs.plan_budget = 5.0;
  RealtimeLoop loop(planner, rs);
  const world::SnapshotPtr a = side_wall(0.0f), b = side_wall(0.3f);
  loop.set_world(a);
  loop.start(AgentState{}, kGoal);
  const auto t0 = std::chrono::steady_clock::now();
  int updates = 0;
  while (std::chrono::steady_clock::now() - t0 < 800ms) {
    loop.set_world(updates % 2 ? a : b);
    ++updates;
    std::this_thread::sleep_for(1ms);
  }
  // The cycle running at the last update may still end on the world before; the one after it
  // starts from the newest.
  const std::size_t cycles_at_last_update = loop.planning_cycles();
  ASSERT_TRUE(wait_for([&] { return loop.planning_cycles() >= cycles_at_last_update + 2; }));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_TRUE(loop.faults().empty());
  const world::SnapshotPtr last = (updates - 1) % 2 ? a : b;
  EXPECT_EQ(planner.world(), last) << "the newest world is the one planned in";
  expect_rate_held(st.ticks, rs.control_rate, seconds);
}

// A cycle that takes far longer than its budget (a world of 200k spheres under the brute-force
// scalar policy, against 50 before and after): reported while it runs; the plan in control grows too old and the robot brakes;
// a small world again and both faults end.
TEST(RealtimeFaults, AnOverrunningCycleIsReportedAndTheRobotBrakes) {
  PlannerSettings ps;
  ps.steps = 100;
  Planner planner(multi_ensemble(), ps, exec::cpu_scalar.with_threads(1));
  RealtimeSettings rs = quiet_settings();
  rs.plan_budget = 0.05;
  rs.max_plan_age = 0.15;
  RealtimeLoop loop(planner, rs);
  // The small world: 50 spheres off to the side, a cycle far inside the budget even under the
  // sanitizers (the scalar policy sums every sphere: its cost is the world's size).
  world::SphereWorld few;
  for (int i = 0; i < 50; ++i) few.add(3.0f, -0.5f + 0.02f * static_cast<float>(i), 0.0f, 0.02f);
  const world::SnapshotPtr small = world::make_snapshot(std::move(few));
  world::SphereWorld big_world;
  big_world.reserve(200000);
  for (int i = 0; i < 200000; ++i) big_world.add(5.0f + 0.001f * static_cast<float>(i % 1000), 5.0f, 0.002f * (i / 1000), 0.01f);
  const world::SnapshotPtr big = world::make_snapshot(std::move(big_world));
  loop.set_world(small);
  loop.start(AgentState{}, kGoal);
  ASSERT_TRUE(wait_for([&] { return loop.agent_in_control() >= 0; }));
  std::this_thread::sleep_for(200ms);
  loop.set_world(big);
  ASSERT_TRUE(wait_for([&] { return active(loop, Fault::plan_overrun); })) << "the overrun is reported while it runs";
  loop.set_world(small);  // taken when the long cycle ends
  ASSERT_TRUE(wait_for([&] { return active(loop, Fault::plan_stale); })) << "the old plan no longer steers";
  ASSERT_TRUE(wait_for([&] { return loop.active_faults() == 0; }, 60000ms)) << "both end with the next fast cycle";
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  const std::vector<FaultEvent> ev = loop.faults();
  const Count over = count(ev, Fault::plan_overrun), stale = count(ev, Fault::plan_stale);
  EXPECT_GE(over.raised, 1);
  EXPECT_EQ(over.raised, over.cleared);
  EXPECT_GE(stale.raised, 1);
  EXPECT_EQ(stale.raised, stale.cleared);
  EXPECT_GT(st.braked, 0u);
  EXPECT_GT(st.plan_age_max_ms, 150.0);
  EXPECT_EQ(st.failed_cycles, 0u);
}

TEST(RealtimeFaults, ARobotCallbackThatThrowsIsReportedOnceAndTheTicksGoOn) {
  PlannerSettings ps;
  ps.steps = 20;
  Planner planner(multi_ensemble(), ps, exec::cpu_grid.with_threads(1));
  RealtimeSettings rs = quiet_settings();
  RealtimeLoop loop(planner, rs);
  loop.set_world(side_wall());
  std::atomic<long> calls{0};
  loop.set_robot_callback([&](const AgentState&, double) {
    const long k = calls.fetch_add(1);
    if (k >= 100 && k < 200) throw std::runtime_error("robot driver: the arm is not answering");
  });
  const auto t0 = std::chrono::steady_clock::now();
  loop.start(AgentState{}, kGoal);
  ASSERT_TRUE(wait_for([&] { return calls.load() > 300; }));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_EQ(st.callback_errors, 100u);
  const Count c = count(loop.faults(), Fault::callback_failed);
  EXPECT_EQ(c.raised, 1);
  EXPECT_EQ(c.cleared, 1);
  EXPECT_EQ(c.first_message, "robot driver: the arm is not answering");
  EXPECT_EQ(static_cast<long>(st.ticks), calls.load()) << "every tick called the robot";
  expect_rate_held(st.ticks, rs.control_rate, seconds);
}

TEST(RealtimeFaults, BadFaultSettingsAreRefusedByName) {
  PlannerSettings ps;
  ps.steps = 10;
  Planner planner(apf_pair(), ps, exec::cpu_grid.with_threads(1));
  const auto refused = [&](const std::function<void(RealtimeSettings&)>& edit, const std::string& name) {
    RealtimeSettings rs;
    edit(rs);
    try {
      RealtimeLoop loop(planner, rs);
      ADD_FAILURE() << name << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  refused([](RealtimeSettings& r) { r.max_plan_age = 0; }, "max_plan_age");
  refused([](RealtimeSettings& r) { r.max_plan_age = std::nan(""); }, "max_plan_age");
  refused([](RealtimeSettings& r) { r.plan_budget = -1; }, "plan_budget");
  refused([](RealtimeSettings& r) { r.max_world_age = -0.1; }, "max_world_age");
  refused([](RealtimeSettings& r) { r.stop_decel = 0; }, "stop_decel");
  refused([](RealtimeSettings& r) { r.stop_angular_decel = INFINITY; }, "stop_angular_decel");
  refused([](RealtimeSettings& r) { r.fallback_after = 0; }, "fallback_after");
  refused([](RealtimeSettings& r) { r.retry_delay = 2; }, "retry_delay");
  EXPECT_STREQ(to_string(Fault::world_stale), "world_stale");
}

}  // namespace
}  // namespace gmapp::planner
