// The CPU perception pipeline on one fused frame pair: two synthetic 848×480 depth frames of a
// table scene with a Panda in view (tests/perception/synthetic_rig.hpp) → sphere world.
//
//   bench_perception [--benchmark_filter=...]
//
// BM_Pipeline/method:M/nocrop:C (M: 0 radix, 1 sort, 2 hash) reports the total per frame pair and, as counters, each stage's mean time
// (ms) and the stage counts; BM_BackProject the two back-projections that precede it.
#include <benchmark/benchmark.h>

#include <cstdio>

#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/robot/panda.hpp"
#include "perception/synthetic_rig.hpp"

namespace {

using namespace gmapp;
using namespace gmapp::perception;

struct Rig {
  std::array<testing::Camera, 2> cams = testing::table_cameras(848, 480);
  std::array<DepthImage, 2> depth;
  std::array<PointCloud, 2> clouds;
  world::SphereWorld robot;
  Rig() {
    testing::SyntheticScene scene = testing::table_scene();
    for (const auto& s : robot::posed_spheres(robot::kPandaReady)) {
      scene.balls.push_back({s.centre, s.radius});
      robot.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
    }
    for (int c = 0; c < 2; ++c) {
      depth[c] = testing::render(scene, cams[c], 0.001f, testing::RenderNoise{}, 17u + static_cast<unsigned>(c));
      clouds[c] = back_project(depth[c], cams[c].k, 0.001f);
    }
  }
};
const Rig& rig() {
  static const Rig r;
  return r;
}

// crop = true: the workspace above the table (~51k points reach the voxelizer); false: no crop box,
// the whole room (~790k points).
PipelineSettings settings(VoxelMethod m, bool crop = true) {
  PipelineSettings s;
  s.voxel = 0.02f;
  if (crop) s.crop = {-0.3f, -0.8f, 0.02f, 1.2f, 0.8f, 1.3f};
  s.min_points = 3;
  s.persistence = 1;
  s.self_margin = 0.02f;
  s.voxel_method = m;
  return s;
}

void BM_Pipeline(benchmark::State& state) {
  const Rig& r = rig();
  Pipeline p(settings(static_cast<VoxelMethod>(state.range(0)), state.range(1) == 0));
  p.set_robot_spheres(r.robot);
  const std::vector<SensorFrame> frames = {{&r.clouds[0], r.cams[0].pose, 0.0}, {&r.clouds[1], r.cams[1].pose, 0.0}};
  PipelineTimings sum;
  PipelineCounts counts;
  for (auto _ : state) {
    PipelineResult res = p.run(frames);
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
BENCHMARK(BM_Pipeline)
    ->ArgsProduct({{static_cast<int>(VoxelMethod::radix), static_cast<int>(VoxelMethod::sort), static_cast<int>(VoxelMethod::hash)}, {0, 1}})
    ->ArgNames({"method", "nocrop"})
    ->Unit(benchmark::kMillisecond);

void BM_BackProject(benchmark::State& state) {
  const Rig& r = rig();
  for (auto _ : state) {
    for (int c = 0; c < 2; ++c) {
      PointCloud pc = back_project(r.depth[c], r.cams[c].k, 0.001f);
      benchmark::DoNotOptimize(pc.x.data());
    }
  }
}
BENCHMARK(BM_BackProject)->Unit(benchmark::kMillisecond);

// Back-projection and pipeline together: depth pair → sphere world.
void BM_DepthPairToWorld(benchmark::State& state) {
  const Rig& r = rig();
  Pipeline p(settings(VoxelMethod::radix));
  p.set_robot_spheres(r.robot);
  for (auto _ : state) {
    std::array<PointCloud, 2> pc;
    for (int c = 0; c < 2; ++c) pc[c] = back_project(r.depth[c], r.cams[c].k, 0.001f);
    PipelineResult res = p.run({{&pc[0], r.cams[0].pose, 0.0}, {&pc[1], r.cams[1].pose, 0.0}});
    benchmark::DoNotOptimize(res.world.x().data());
  }
}
BENCHMARK(BM_DepthPairToWorld)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
