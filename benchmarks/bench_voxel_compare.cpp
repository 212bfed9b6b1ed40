// Voxelization against PCL's VoxelGrid and Open3D's VoxelDownSample on the same clouds and CPU
// (benchmark-only dependencies: built when libpcl-dev / libopen3d-dev are installed).
//
//   bench_voxel_compare [--benchmark_filter=...]
//
// Clouds: the perception benchmark's fused frame pair (two synthetic 848×480 depth frames of a
// table scene, transformed into the base frame and merged: ~790k points) and 814k uniformly random
// points in a 4 m cube. gmapp runs its pipeline with no crop box, no self-filter and one point a
// voxel (so it does only what the others do: voxelize and emit one point per occupied voxel).
// VoxelGrid and Open3D emit the centroid of each voxel; gmapp emits the voxel centre.
#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "perception/synthetic_rig.hpp"

#if defined(GMAPP_BENCH_PCL)
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#endif
#if defined(GMAPP_BENCH_OPEN3D)
#include <open3d/geometry/PointCloud.h>
#endif

namespace {

using namespace gmapp;
using namespace gmapp::perception;

// The merged cloud in the base frame.
std::shared_ptr<const PointCloud> fused() {
  static const auto c = std::make_shared<const PointCloud>([] {
    const auto cams = testing::table_cameras(848, 480);
    const testing::SyntheticScene scene = testing::table_scene();
    PointCloud out;
    for (int k = 0; k < 2; ++k) {
      const DepthImage d = testing::render(scene, cams[k], 0.001f, testing::RenderNoise{}, 17u + static_cast<unsigned>(k));
      const PointCloud p = back_project(d, cams[k].k, 0.001f);
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (!(p.z[i] == p.z[i])) continue;  // NaN: no measurement
        const Vec3<float> w = cams[k].pose.act(Vec3<float>(p.x[i], p.y[i], p.z[i]));
        out.push_back(w.x, w.y, w.z);
      }
    }
    out.width = static_cast<std::uint32_t>(out.size());
    out.height = 1;
    return out;
  }());
  return c;
}
std::shared_ptr<const PointCloud> random_cloud() {
  static const auto c = std::make_shared<const PointCloud>([] {
    PointCloud out;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(-2.0f, 2.0f);
    for (int i = 0; i < 814000; ++i) out.push_back(u(rng), u(rng), u(rng));
    out.width = static_cast<std::uint32_t>(out.size());
    out.height = 1;
    return out;
  }());
  return c;
}
std::shared_ptr<const PointCloud> shared_cloud(int which) { return which == 0 ? fused() : random_cloud(); }
const PointCloud& cloud(int which) { return *shared_cloud(which); }

void BM_Gmapp(benchmark::State& state) {
  const std::shared_ptr<const PointCloud> shared = shared_cloud(static_cast<int>(state.range(0)));
  const PointCloud& c = *shared;
  PipelineSettings s;
  s.voxel = static_cast<float>(state.range(1)) * 1e-3f;
  s.min_points = 1;
  s.threads = static_cast<int>(state.range(2));
  Pipeline p(s);
  const std::vector<SensorFrame> frames = {{shared, Motorf(), 0.0}};
  std::size_t out = 0;
  PipelineTimings sum;
  PipelineResult r;  // reused, as VoxelGrid's output cloud is below
  for (auto _ : state) {
    p.run(frames, r);
    out = r.world.size();
    benchmark::DoNotOptimize(r.world.x().data());
    sum.transform += r.timings.transform + r.timings.crop + r.timings.self_filter;
    sum.voxelize += r.timings.voxelize;
    sum.filter += r.timings.filter + r.timings.spheres;
  }
  const double it = static_cast<double>(state.iterations());
  state.counters["transform_crop_ms"] = sum.transform / it;
  state.counters["voxelize_ms"] = sum.voxelize / it;
  state.counters["filter_spheres_ms"] = sum.filter / it;
  state.counters["points"] = static_cast<double>(c.size());
  state.counters["voxels"] = static_cast<double>(out);
}
BENCHMARK(BM_Gmapp)
    ->ArgsProduct({{0, 1}, {10, 20, 40}, {1, 2}})
    ->ArgNames({"random", "voxel_mm", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

#if defined(GMAPP_BENCH_PCL)
void BM_PclVoxelGrid(benchmark::State& state) {
  const PointCloud& c = cloud(static_cast<int>(state.range(0)));
  pcl::PointCloud<pcl::PointXYZ>::Ptr in(new pcl::PointCloud<pcl::PointXYZ>);
  in->resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) (*in)[i] = pcl::PointXYZ(c.x[i], c.y[i], c.z[i]);
  const float leaf = static_cast<float>(state.range(1)) * 1e-3f;
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(in);
  vg.setLeafSize(leaf, leaf, leaf);
  pcl::PointCloud<pcl::PointXYZ> out;
  for (auto _ : state) {
    vg.filter(out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["points"] = static_cast<double>(c.size());
  state.counters["voxels"] = static_cast<double>(out.size());
}
BENCHMARK(BM_PclVoxelGrid)->ArgsProduct({{0, 1}, {10, 20, 40}})->ArgNames({"random", "voxel_mm"})->Unit(benchmark::kMillisecond);
#endif

#if defined(GMAPP_BENCH_OPEN3D)
void BM_Open3dVoxelDownSample(benchmark::State& state) {
  const PointCloud& c = cloud(static_cast<int>(state.range(0)));
  open3d::geometry::PointCloud in;
  in.points_.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) in.points_[i] = Eigen::Vector3d(c.x[i], c.y[i], c.z[i]);
  const double leaf = static_cast<double>(state.range(1)) * 1e-3;
  std::size_t out = 0;
  for (auto _ : state) {
    auto d = in.VoxelDownSample(leaf);
    out = d->points_.size();
    benchmark::DoNotOptimize(d->points_.data());
  }
  state.counters["points"] = static_cast<double>(c.size());
  state.counters["voxels"] = static_cast<double>(out);
}
BENCHMARK(BM_Open3dVoxelDownSample)
    ->ArgsProduct({{0, 1}, {10, 20, 40}})
    ->ArgNames({"random", "voxel_mm"})
    ->Unit(benchmark::kMillisecond);
#endif

}  // namespace

BENCHMARK_MAIN();
