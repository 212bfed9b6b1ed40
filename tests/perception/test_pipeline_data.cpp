// The perception pipeline on real sensor files ($GMAPP_DATA_DIR) and on a synthetic two-camera
// rig with a known scene and a Panda in view (tests/perception/synthetic_rig.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <tuple>

#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/robot/panda.hpp"
#include "../../benchmarks/voxel_methods.hpp"  // the groupings kept only to be compared with the library's
#include "perception/real_files.hpp"
#include "perception/synthetic_rig.hpp"

namespace gmapp::perception {
namespace {

namespace fs = std::filesystem;
using Key3 = std::tuple<int, int, int>;

TEST(PipelineData, VoxelizationMatchesBruteForceOnEveryRealFile) {
  const char* dir = std::getenv("GMAPP_DATA_DIR");
  if (dir == nullptr || *dir == '\0') GTEST_SKIP() << "GMAPP_DATA_DIR is not set (the folder holding real/ and check/)";
  int files = 0;
  {
    for (const fs::path& p : testing::real_sensor_files(dir)) {
      PointCloud cloud;
      if (testing::is_cloud_file(p)) {
        cloud = read_cloud(p.string());
      } else {
        const DepthImage img = read_depth(p.string());
        cloud = back_project(img, testing::nominal_intrinsics(img), 0.001f);
      }
      const std::vector<SensorFrame> frames = {{std::make_shared<const PointCloud>(cloud), Motorf()}};
      ++files;
      for (float voxel : {0.01f, 0.05f}) {
        std::map<Key3, int> ref;
        for (std::size_t i = 0; i < cloud.size(); ++i) {
          const float x = cloud.x[i], y = cloud.y[i], z = cloud.z[i];
          if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
          ++ref[Key3(static_cast<int>(std::floor(x / voxel)), static_cast<int>(std::floor(y / voxel)),
                     static_cast<int>(std::floor(z / voxel)))];
        }
        using bench::VoxelMethod;
        for (VoxelMethod m : {VoxelMethod::radix, VoxelMethod::sort, VoxelMethod::hash}) {
          PipelineSettings s;
          s.voxel = voxel;
          Pipeline pipe(s);
          bench::use_voxel_method(pipe, m);
          const PipelineResult r = pipe.run(frames);
          ASSERT_EQ(r.world.size(), ref.size()) << p << " voxel " << voxel;
          EXPECT_EQ(r.counts.points_in, cloud.size());
          std::size_t j = 0;
          for (const auto& kv : ref) {
            const auto [ix, iy, iz] = kv.first;
            ASSERT_EQ(r.world.x()[j], static_cast<float>((ix + 0.5) * static_cast<double>(voxel))) << p;
            ASSERT_EQ(r.world.y()[j], static_cast<float>((iy + 0.5) * static_cast<double>(voxel))) << p;
            ASSERT_EQ(r.world.z()[j], static_cast<float>((iz + 0.5) * static_cast<double>(voxel))) << p;
            ++j;
          }
        }
      }
      std::printf("[ data     ] %s: %zu points\n", p.filename().string().c_str(), cloud.size());
    }
  }
  EXPECT_GE(files, 10) << "expected the real/ and check/ files under " << dir;
}

TEST(PipelineRig, TwoCamerasRecoverTheSceneAndRemoveThePanda) {
  using namespace testing;
  SyntheticScene scene = table_scene();
  const robot::JointVector q = {0.3, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8};
  const auto arm = robot::posed_spheres(q);
  world::SphereWorld robot_spheres;
  for (const auto& s : arm) {
    scene.balls.push_back({s.centre, s.radius});
    robot_spheres.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
  }
  const auto cams = table_cameras(848, 480);
  const float scale = 0.001f;
  std::array<PointCloud, 2> clouds;
  for (int c = 0; c < 2; ++c)
    clouds[c] = back_project(render(scene, cams[c], scale, RenderNoise{}, 100u + static_cast<unsigned>(c)), cams[c].k, scale);

  PipelineSettings s;
  s.voxel = 0.04f;
  s.crop = {-0.3f, -0.8f, 0.03f, 1.2f, 0.8f, 1.3f};
  s.min_points = 3;
  s.self_margin = 0.02f;
  Pipeline pipe(s);
  pipe.set_robot_spheres(robot_spheres);
  const PipelineResult r = pipe.run({{std::make_shared<const PointCloud>(clouds[0]), cams[0].pose},
                                     {std::make_shared<const PointCloud>(clouds[1]), cams[1].pose}});

  // The true occupancy: voxels holding a surface point of a box on the table that some camera sees.
  std::set<Key3> truth;
  const auto key = [&](const Vec3<float>& p) {
    return Key3(static_cast<int>(std::floor(p.x / s.voxel)), static_cast<int>(std::floor(p.y / s.voxel)),
                static_cast<int>(std::floor(p.z / s.voxel)));
  };
  for (std::size_t b = kFirstObject; b < scene.boxes.size(); ++b)
    for (const Vec3<float>& p : surface_samples(scene.boxes[b], 0.002f)) {
      if (p.z < s.crop[2]) continue;
      if (visible(scene, cams[0], p) || visible(scene, cams[1], p)) truth.insert(key(p));
    }
  std::set<Key3> got;
  for (std::size_t j = 0; j < r.world.size(); ++j) got.insert(key(r.world.centre(j)));
  std::size_t both = 0;
  for (const Key3& k : got) both += truth.count(k);
  const double iou = static_cast<double>(both) / static_cast<double>(got.size() + truth.size() - both);
  std::printf(
      "[ rig      ] points %llu, invalid %llu, cropped %llu, self-filtered %llu, voxels %llu, spheres %llu; "
      "true voxels %zu, IoU %.3f; %.2f ms\n",
      static_cast<unsigned long long>(r.counts.points_in), static_cast<unsigned long long>(r.counts.invalid),
      static_cast<unsigned long long>(r.counts.cropped), static_cast<unsigned long long>(r.counts.self_filtered),
      static_cast<unsigned long long>(r.counts.voxels), static_cast<unsigned long long>(r.counts.spheres), truth.size(), iou,
      r.timings.total);
  EXPECT_GE(iou, 0.8);
  EXPECT_GT(r.counts.self_filtered, 5000u);  // the arm is in view
  // No sphere is left on the arm: every voxel centre lies outside the arm's spheres.
  for (std::size_t j = 0; j < r.world.size(); ++j)
    for (const auto& a : arm) EXPECT_GT(norm(r.world.centre(j) - a.centre), a.radius) << "sphere " << j << " on the arm";
  EXPECT_EQ(r.counts.points_in, 2u * 848u * 480u);
}

}  // namespace
}  // namespace gmapp::perception
