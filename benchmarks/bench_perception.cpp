// The CPU perception pipeline on one fused frame pair: two synthetic 848×480 depth frames of a
// table scene with a Panda in view (tests/perception/synthetic_rig.hpp) → sphere world.
//
//   bench_perception [--benchmark_filter=...]
//
// BM_Pipeline/method:M/nocrop:C (M: 0 radix, the library's; 1 sort, 2 hash: voxel_methods.hpp, the groupings kept only to
// be compared) runs the back-projected clouds and reports the total per frame pair and, as counters, each stage's mean
// time (ms) and the stage counts; BM_BackProject the two back-projections;
// BM_DepthPair/device:D/nocrop:C the depth pair itself, on the CPU (D = 0) or the CUDA pipeline (D = 1); threads:N the
// CPU threads (PipelineSettings::threads; the CUDA pipeline ignores it). BM_PerceiveToPlan/route:R the depth pair to
// one GPU planning cycle, the world handed over through the host (R = 0) or kept on the device (R = 1).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/robot/panda.hpp"
#include "perception/synthetic_rig.hpp"
#include "voxel_methods.hpp"

namespace {

using namespace gmapp;
using namespace gmapp::perception;
using bench::VoxelMethod;

struct Rig {
  std::array<testing::Camera, 2> cams = testing::table_cameras(848, 480);
  std::array<std::shared_ptr<const DepthImage>, 2> depth;
  std::array<std::shared_ptr<const PointCloud>, 2> clouds;
  world::SphereWorld robot;
  /// The two depth images as the pipeline takes them (it back-projects them itself).
  std::vector<SensorFrame> depth_pair() const {
    return {{depth[0], cams[0].k, 0.001f, cams[0].pose}, {depth[1], cams[1].k, 0.001f, cams[1].pose}};
  }
  Rig() {
    testing::SyntheticScene scene = testing::table_scene();
    for (const auto& s : robot::posed_spheres(robot::kPandaReady)) {
      scene.balls.push_back({s.centre, s.radius});
      robot.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
    }
    for (int c = 0; c < 2; ++c) {
      depth[c] = std::make_shared<const DepthImage>(
          testing::render(scene, cams[c], 0.001f, testing::RenderNoise{}, 17u + static_cast<unsigned>(c)));
      clouds[c] = std::make_shared<const PointCloud>(back_project(*depth[c], cams[c].k, 0.001f));
    }
  }
};
const Rig& rig() {
  static const Rig r;
  return r;
}

// crop = true: the workspace above the table (~51k points reach the voxelizer); false: no crop box,
// the whole room (~790k points).
PipelineSettings settings(bool crop = true) {
  PipelineSettings s;
  s.voxel = 0.02f;
  if (crop) s.crop = {-0.3f, -0.8f, 0.02f, 1.2f, 0.8f, 1.3f};
  s.min_points = 3;
  s.persistence = 1;
  s.self_margin = 0.02f;
  return s;
}

// Runs frames through p as often as the benchmark asks; each stage's mean time and the counts as
// counters.
void measure(benchmark::State& state, Pipeline& p, const std::vector<SensorFrame>& frames) {
  PipelineTimings sum;
  PipelineCounts counts;
  PipelineResult res;  // reused: the realtime use, no allocation once warm
  for (auto _ : state) {
    p.run(frames, res);
    benchmark::DoNotOptimize(res.world.x().data());
    sum.transform += res.timings.transform;
    sum.crop += res.timings.crop;
    sum.self_filter += res.timings.self_filter;
    sum.voxelize += res.timings.voxelize;
    sum.filter += res.timings.filter;
    sum.spheres += res.timings.spheres;
    sum.total += res.timings.total;
    counts = res.counts;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["transform_ms"] = sum.transform / n;
  state.counters["crop_ms"] = sum.crop / n;
  state.counters["self_ms"] = sum.self_filter / n;
  state.counters["voxelize_ms"] = sum.voxelize / n;
  state.counters["filter_ms"] = sum.filter / n;
  state.counters["spheres_ms"] = sum.spheres / n;
  state.counters["total_ms"] = sum.total / n;
  state.counters["points_in"] = static_cast<double>(counts.points_in);
  state.counters["invalid"] = static_cast<double>(counts.invalid);
  state.counters["cropped"] = static_cast<double>(counts.cropped);
  state.counters["self_filtered"] = static_cast<double>(counts.self_filtered);
  state.counters["voxels"] = static_cast<double>(counts.voxels);
  state.counters["spheres"] = static_cast<double>(counts.spheres);
}

// The back-projected clouds through the CPU pipeline, each voxel method.
void BM_Pipeline(benchmark::State& state) {
  const Rig& r = rig();
  PipelineSettings s = settings(state.range(1) == 0);
  s.threads = static_cast<int>(state.range(2));
  Pipeline p(s);
  bench::use_voxel_method(p, static_cast<VoxelMethod>(state.range(0)));
  p.set_robot_spheres(r.robot);
  measure(state, p, {{r.clouds[0], r.cams[0].pose, 0.0}, {r.clouds[1], r.cams[1].pose, 0.0}});
}
BENCHMARK(BM_Pipeline)
    ->ArgsProduct({{static_cast<int>(VoxelMethod::radix), static_cast<int>(VoxelMethod::sort),
                    static_cast<int>(VoxelMethod::hash)},
                   {0, 1},
                   {1, 2}})
    ->ArgNames({"method", "nocrop", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_BackProject(benchmark::State& state) {
  const Rig& r = rig();
  for (auto _ : state) {
    for (int c = 0; c < 2; ++c) {
      PointCloud pc = back_project(*r.depth[c], r.cams[c].k, 0.001f);
      benchmark::DoNotOptimize(pc.x.data());
    }
  }
}
BENCHMARK(BM_BackProject)->Unit(benchmark::kMillisecond);

// The paper's input: the depth pair itself → sphere world (back-projection inside the pipeline),
// on the CPU (device:0) and the GPU (device:1; upload of the raw depth, the whole pipeline on the
// device, the spheres back to the host).
void BM_DepthPair(benchmark::State& state) {
  const Rig& r = rig();
  PipelineSettings s = settings(state.range(1) == 0);
  s.device = state.range(0) == 1 ? PipelineDevice::cuda : PipelineDevice::cpu;
  s.threads = static_cast<int>(state.range(2));
  std::unique_ptr<Pipeline> p;
  try {
    p = std::make_unique<Pipeline>(s);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  p->set_robot_spheres(r.robot);
  const std::vector<SensorFrame> frames = r.depth_pair();
  p->run(frames);  // warm-up: buffers, first launches
  measure(state, *p, frames);
}
BENCHMARK(BM_DepthPair)
    ->ArgsProduct({{0, 1}, {0, 1}, {1, 2}})
    ->ArgNames({"device", "nocrop", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Sensor to plan on the GPU: the depth pair through the CUDA pipeline, the world into a CUDA
// planner (MULTI, 11 × 200), one planning cycle. route:0 hands the world over through the host
// (spheres copied back, WorldSnapshot built on the CPU, uploaded by Planner::set_world); route:1
// keeps it on the device (PipelineSettings::device_world: grid index built there, no copy).
// Counters: perceive_ms (pipeline run, incl. the device world build), handoff_ms (host snapshot +
// set_world), plan_ms, and the spheres.
void BM_PerceiveToPlan(benchmark::State& state) {
  const Rig& r = rig();
  const bool device = state.range(0) == 1;
  PipelineSettings s = settings(state.range(1) == 0);
  s.device = PipelineDevice::cuda;
  s.device_world = device;
  s.host_world = !device;
  std::unique_ptr<Pipeline> p;
  std::unique_ptr<planner::Planner> pl;
  try {
    p = std::make_unique<Pipeline>(s);
    auto agents = planner::multi_ensemble();
    agents.resize(11);
    pl = std::make_unique<planner::Planner>(agents, planner::PlannerSettings{}, exec::cuda);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  p->set_robot_spheres(r.robot);
  const std::vector<SensorFrame> frames = r.depth_pair();
  planner::AgentState start;
  start.pose = Motorf::from_translation({0.1f, -0.4f, 0.9f});
  const Motorf goal = Motorf::from_translation({0.9f, 0.5f, 0.4f});
  PipelineResult res;
  double perceive = 0, handoff = 0, plan = 0;
  using Clock = std::chrono::steady_clock;
  const auto ms = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
  };
  const auto cycle = [&] {
    const auto t0 = Clock::now();
    p->run(frames, res);
    const auto t1 = Clock::now();
    if (device)
      pl->set_world(res.device_world);
    else
      pl->set_world(world::make_snapshot(res.world));
    const auto t2 = Clock::now();
    benchmark::DoNotOptimize(pl->plan(start, goal).best);
    const auto t3 = Clock::now();
    perceive += ms(t0, t1);
    handoff += ms(t1, t2);
    plan += ms(t2, t3);
  };
  cycle();  // warm-up
  perceive = handoff = plan = 0;
  for (auto _ : state) cycle();
  const double n = static_cast<double>(state.iterations());
  state.counters["perceive_ms"] = perceive / n;
  state.counters["handoff_ms"] = handoff / n;
  state.counters["plan_ms"] = plan / n;
  state.counters["spheres"] = static_cast<double>(res.counts.spheres);
}
BENCHMARK(BM_PerceiveToPlan)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"route", "nocrop"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
