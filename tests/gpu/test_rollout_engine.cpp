// The GPU rollout engine's own promises (label gpu): rotors from the host bit for bit, outputs
// written in place or copied alike, launch options checked, empty worlds and bad states.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/planner/realtime.hpp"
#include "gmapp/world/primitives.hpp"
#include "gpu_support.hpp"
#include "rollout_check.hpp"

namespace gmapp::exec::test_gpu {
namespace {

// The rotor half of every step comes from the host (the rotation never sees an obstacle), one
// trajectory per class of agents with equal gains and inertia: every rotor and angular velocity
// of the GPU rollouts is the CPU planner's bit for bit, and the first steps' positions, before
// float summation order can matter, agree closely. In every shape of the kernel (blocks an agent,
// threads a block), in the fast-math build, and with agents of three classes.
TEST(Gpu, RolloutRotorsAreTheCpuPlannersBitForBit) {
  GMAPP_NEED_GPU();
  std::vector<planner::AgentConfig> classes = planner::multi_ensemble();  // all of one class
  classes[3].gains.k_ang *= 1.5f;  // a second class
  classes[7].inertia.rot_inertia *= 2.0f;  // a third
  classes[12].inertia.rot_inertia *= 2.0f;  // the third again
  for (const char* name : {"trap", "complex"}) {
    for (const bool three : {true, false}) {
      const std::vector<planner::AgentConfig> ens = three ? classes : planner::multi_ensemble();
      const eval::Scene scene = eval::builtin_scene(name);
      planner::PlannerSettings ps;
      planner::Planner cpu(ens, ps, cpu_grid);
      cpu.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
      planner::AgentState s;
      s.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f}), scene.start.translation);
      s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f});
      const planner::Rollouts rc = cpu.plan(s, scene.goal).rollouts;
      // 384 threads: 12 warps, the one block size whose warps are not a power of two (also with one
      // block an agent: "1"); 16 blocks: a non-portable cluster.
      for (const KernelShape& k : {KernelShape{0, 512, false}, KernelShape{1, 512, false}, KernelShape{2, 512, false},
                                   KernelShape{4, 256, false}, KernelShape{0, 256, false}, KernelShape{0, 512, true},
                                   KernelShape{0, 384, false}, KernelShape{1, 384, false}, KernelShape{16, 384, false}}) {
        const std::string what = std::string(name) + (three ? ", three classes" : "") + ", blocks " + std::to_string(k.blocks) +
                                 ", threads " + std::to_string(k.threads) + ", fast " + (k.fast ? "1" : "0");
        const planner::Rollouts g = gpu_rollouts_with(k, ens, name);
        ASSERT_EQ(g.poses.size(), rc.poses.size()) << what;
        EXPECT_EQ(rotor_diff(rc, g), 0u) << what << ": samples whose rotor differs from the CPU's";
        for (int a = 0; a < rc.agents; ++a)
          EXPECT_LE(norm(g.pose(a, 10).translation - rc.pose(a, 10).translation), 1e-5f) << what << " agent " << a;
      }
    }
  }
}

// The rotor halves are uploaded again only where the start's rotor or angular velocity or the
// goal's rotor changed (a robot that does not turn reuses them every cycle): a planner kept across
// cycles of other states and goals still has the CPU planner's rotors bit for bit, and the same
// translations, at every cycle.
TEST(Gpu, RolloutRotorHalvesFollowEveryCyclesStartAndGoal) {
  GMAPP_NEED_GPU();
  const eval::Scene scene = eval::builtin_scene("complex");
  const world::SnapshotPtr w = world::make_snapshot(eval::sample_scene(scene, 0.0f));
  planner::PlannerSettings ps;
  planner::Planner gpu(planner::multi_ensemble(), ps, cuda);
  gpu.set_world(w);
  const Rotor<float> turned = Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f});
  const Rotor<float> other = Rotor<float>::from_rotation_vector({-0.5f, 0.1f, 0.2f});
  struct Cycle {
    const char* what;
    Rotor<float> start;
    Vec3<float> offset, angular, linear;
    Rotor<float> goal;
  };
  const Cycle cycles[] = {
      {"turned start", turned, {0, 0, 0}, {0.0f, 0.0f, 0.1f}, {0.1f, 0.3f, 0.0f}, scene.goal.rotor},
      {"same rotors, moved and faster", turned, {0.05f, -0.03f, 0.02f}, {0.0f, 0.0f, 0.1f}, {0.3f, 0.0f, 0.1f}, scene.goal.rotor},
      {"same rotors again", turned, {0.05f, -0.03f, 0.02f}, {0.0f, 0.0f, 0.1f}, {0.3f, 0.0f, 0.1f}, scene.goal.rotor},
      {"other angular velocity", turned, {0, 0, 0}, {0.2f, 0.0f, 0.0f}, {0.1f, 0.3f, 0.0f}, scene.goal.rotor},
      {"other start rotor", other, {0, 0, 0}, {0.2f, 0.0f, 0.0f}, {0.1f, 0.3f, 0.0f}, scene.goal.rotor},
      {"other goal rotor", other, {0, 0, 0}, {0.2f, 0.0f, 0.0f}, {0.1f, 0.3f, 0.0f}, turned},
      {"not turning", Rotor<float>(), {0, 0, 0}, {0, 0, 0}, {0.1f, 0.3f, 0.0f}, Rotor<float>()},
  };
  for (const Cycle& c : cycles) {
    planner::AgentState s;
    s.pose = Motorf(c.start, scene.start.translation + c.offset);
    s.twist = Twist<float>(c.angular, c.linear);
    const Motorf goal(c.goal, scene.goal.translation);
    planner::Planner cpu(planner::multi_ensemble(), ps, cpu_grid);
    cpu.set_world(w);
    const planner::Rollouts rc = cpu.plan(s, goal).rollouts;
    const planner::Rollouts g = gpu.plan(s, goal).rollouts;
    ASSERT_EQ(g.poses.size(), rc.poses.size()) << c.what;
    EXPECT_EQ(rotor_diff(rc, g), 0u) << c.what << ": samples whose rotor differs from the CPU's";
    for (int a = 0; a < rc.agents; ++a)
      EXPECT_LE(norm(g.pose(a, 10).translation - rc.pose(a, 10).translation), 1e-5f) << c.what << " agent " << a;
  }
}

// The kernels write the samples into the caller's arrays (registered with the driver), or, where
// the driver refuses to register them (forced by RolloutOptions::register_outputs = false), into the rollouts'
// pinned outputs, which run() copies: both give the same bits, cycle after cycle (the log says
// which path each took). And the rotor
// halves are computed once for cycles that start from the same rotors and angular velocity
// towards the same goal rotor (RolloutOptions::host_times counts the cycles that computed them).
TEST(Gpu, RolloutOutputsCopiedOrWrittenInPlaceAreTheSameBitsAndHalvesAreReused) {
  GMAPP_NEED_GPU();
  const eval::Scene scene = eval::builtin_scene("complex");
  const world::SnapshotPtr w = world::make_snapshot(eval::sample_scene(scene, 0.0f));
  constexpr int kCycles = 3;
  auto cycles = [&](bool register_outputs, std::string& log) {
    std::vector<planner::Rollouts> out;
    planner::PlannerSettings ps;
    ps.gpu.register_outputs = register_outputs;
    ps.gpu.host_times = true;
    testing::internal::CaptureStderr();
    try {
      planner::Planner gpu(planner::multi_ensemble(), ps, cuda);
      gpu.set_world(w);
      for (int i = 0; i < kCycles; ++i) {
        planner::AgentState s;
        s.pose = Motorf(Rotor<float>::from_rotation_vector({0.3f, -0.2f, 0.9f}),
                        scene.start.translation + Vec3<float>(0.01f * i, 0.0f, 0.0f));
        s.twist = Twist<float>({0.0f, 0.0f, 0.1f}, {0.1f + 0.05f * i, 0.3f, 0.0f});
        out.push_back(gpu.plan(s, scene.goal, 0.02 * i).rollouts);  // the same clock for both (the memory's)
      }
    } catch (...) {  // stderr back before the failure is reported
      log = testing::internal::GetCapturedStderr();
      throw;
    }  // the rollouts print their host phases when they go
    log = testing::internal::GetCapturedStderr();
    return out;
  };
  std::string in_place_log, copied_log;
  const std::vector<planner::Rollouts> in_place = cycles(true, in_place_log), copied = cycles(false, copied_log);
  for (int i = 0; i < kCycles; ++i) {
    const planner::Rollouts &a = in_place[static_cast<std::size_t>(i)], &b = copied[static_cast<std::size_t>(i)];
    ASSERT_EQ(a.poses.size(), b.poses.size());
    ASSERT_FALSE(a.poses.empty());
    EXPECT_EQ(std::memcmp(a.poses.data(), b.poses.data(), a.poses.size() * sizeof(Motorf)), 0) << "cycle " << i << ": poses";
    EXPECT_EQ(std::memcmp(a.twists.data(), b.twists.data(), a.twists.size() * sizeof(Twist<float>)), 0)
        << "cycle " << i << ": twists";
    EXPECT_EQ(std::memcmp(a.clearance.data(), b.clearance.data(), a.clearance.size() * sizeof(float)), 0)
        << "cycle " << i << ": clearances";
    ASSERT_EQ(a.costs.size(), b.costs.size());
    for (std::size_t j = 0; j < a.costs.size(); ++j)
      EXPECT_EQ(a.costs[j].total, b.costs[j].total) << "cycle " << i << ", agent " << j;
  }
  // The cycles differ (another start translation and linear velocity), the rollouts with them.
  EXPECT_NE(std::memcmp(in_place[0].poses.data(), in_place[1].poses.data(), in_place[0].poses.size() * sizeof(Motorf)), 0);
  for (const std::string* log : {&in_place_log, &copied_log}) {
    EXPECT_NE(log->find("mean of 3 cycles"), std::string::npos) << *log;
    EXPECT_NE(log->find("computed in 1 cycles"), std::string::npos) << *log;
  }
  // Both paths were taken: the planner's arrays registered and written in place, or all copied.
  EXPECT_NE(in_place_log.find("in place 3 of 3 arrays"), std::string::npos) << in_place_log;
  EXPECT_NE(copied_log.find("in place 0 of 3 arrays"), std::string::npos) << copied_log;
}

// The launch options are checked with the GPU planner too (tests/exec/test_rollout_options.cpp
// checks each field on the CPU): a bad one is refused, naming it, before anything is launched.
TEST(Gpu, RolloutOptionsAreChecked) {
  GMAPP_NEED_GPU();
  planner::PlannerSettings ps;
  ps.gpu.threads = 1024;
  try {
    planner::Planner gpu(planner::multi_ensemble(), ps, cuda);
    ADD_FAILURE() << "threads 1024 was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("threads"), std::string::npos) << e.what();
  }
  ps.gpu.threads = 384;
  ps.gpu.blocks_plan = {8, 8};
  try {
    planner::Planner gpu(planner::multi_ensemble(), ps, cuda);
    ADD_FAILURE() << "a plan of 2 counts for 16 agents was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("blocks_plan"), std::string::npos) << e.what();
  }
}

TEST(Gpu, RolloutInEmptyWorldAndBadState) {
  GMAPP_NEED_GPU();
  planner::PlannerSettings ps;
  ps.steps = 50;
  planner::Planner gpu(planner::multi_ensemble(), ps, cuda), cpu(planner::multi_ensemble(), ps, cpu_grid);
  planner::AgentState s;
  EXPECT_THROW(gpu.plan(s, Motorf::from_translation({1, 0, 0})), Error);  // no world
  const auto empty = world::make_snapshot(world::SphereWorld{});
  gpu.set_world(empty);
  cpu.set_world(empty);
  const auto& rg = gpu.plan(s, Motorf::from_translation({1, 0, 0}));
  EXPECT_TRUE(std::isinf(rg.rollouts.clearance[10]));
  const Vec3<float> end_gpu = rg.rollouts.pose(0, 49).translation;
  const auto& rc = cpu.plan(s, Motorf::from_translation({1, 0, 0}));
  EXPECT_LE(norm(end_gpu - rc.rollouts.pose(0, 49).translation), 1e-5f);
  EXPECT_GT(end_gpu.x, 0.05f);  // it moved towards the goal
  s.twist.linear.x = std::nanf("");
  EXPECT_THROW(gpu.plan(s, Motorf::from_translation({1, 0, 0})), Error);
}

// A GPU error mid-run (RolloutOptions::inject_failures raises cudaErrorLaunchFailure through the
// engine's own CUDA check after the launch): plan() throws a gmapp::Error naming it, the engine
// runs again at the next cycle with the same results as before the fault, and a real-time loop
// over it survives a failing stretch by moving to its CPU fallback.
TEST(Gpu, RolloutEngineRecoversFromALaunchFailureMidRun) {
  GMAPP_NEED_GPU();
  const eval::Scene scene = eval::builtin_scene("trap");
  planner::PlannerSettings ps;
  ps.gpu.inject_failures = std::make_shared<std::atomic<int>>(0);
  planner::Planner p(planner::multi_ensemble(), ps, cuda);
  ASSERT_TRUE(p.gpu_rollouts());
  p.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  planner::AgentState s;
  s.pose = scene.start;
  const planner::Rollouts before = p.plan(s, scene.goal).rollouts;
  p.reset();
  ps.gpu.inject_failures->store(1);
  try {
    p.plan(s, scene.goal);
    ADD_FAILURE() << "the injected launch failure did not reach plan()";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("launch failure"), std::string::npos) << e.what();
  }
  p.reset();
  const planner::Rollouts after = p.plan(s, scene.goal).rollouts;
  ASSERT_EQ(after.poses.size(), before.poses.size());
  EXPECT_EQ(std::memcmp(after.poses.data(), before.poses.data(), before.poses.size() * sizeof before.poses[0]), 0)
      << "the engine after the fault computes what it did before it";
  for (int a = 0; a < before.agents; ++a) EXPECT_EQ(after.costs[a].total, before.costs[a].total) << "agent " << a;

  planner::RealtimeSettings rs;
  rs.control_rate = 500.0f;
  rs.realtime_priority = false;
  rs.spin = 0.0;
  rs.fallback = cpu_grid.with_threads(1);
  planner::RealtimeLoop loop(p, rs);
  loop.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  loop.start(s, scene.goal);
  while (loop.planning_cycles() < 5 && loop.error().empty()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ps.gpu.inject_failures->store(3);  // fallback_after's default: the CPU takes over
  // Until the fallback is reported and a cycle on the CPU succeeded (the planner itself is the
  // planning thread's until stop()).
  const auto recovered = [&] {
    bool fell_back = false, cleared = false;
    for (const planner::FaultEvent& e : loop.faults()) {
      fell_back |= e.fault == planner::Fault::fallback;
      cleared |= fell_back && e.fault == planner::Fault::plan_failed && !e.raised;
    }
    return cleared;
  };
  const auto t0 = std::chrono::steady_clock::now();
  while (!recovered() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10))
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const planner::TickStats st = loop.stop();
  EXPECT_TRUE(loop.error().empty()) << loop.error();
  EXPECT_FALSE(p.gpu_rollouts()) << "the planner moved to the CPU fallback";
  EXPECT_EQ(st.failed_cycles, 3u);
  int fallbacks = 0;
  for (const planner::FaultEvent& e : loop.faults()) fallbacks += e.fault == planner::Fault::fallback && e.raised;
  EXPECT_EQ(fallbacks, 1);
  EXPECT_GT(st.ticks, 0u);
}

}  // namespace
}  // namespace gmapp::exec::test_gpu
