// The CUDA perception pipeline against the CPU pipeline (label gpu): the same counts at every
// stage and the same spheres, bit for bit, on the synthetic two-camera rig (depth frames and
// clouds, with and without a crop box and the self-filter), on clouds whose index box forces the
// radix-sort path, over a persistence sequence, on empty input, and on the real sensor files
// ($GMAPP_DATA_DIR, where present). Without a CUDA device each test is skipped with the reason.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
#include "gmapp/robot/panda.hpp"
#include "perception/real_files.hpp"
#include "perception/synthetic_rig.hpp"
#include "gpu/device_world_check.hpp"

namespace gmapp::perception {
namespace {

namespace fs = std::filesystem;

#define GMAPP_NEED_GPU() \
  if (!exec::cuda_available()) GTEST_SKIP() << "no CUDA device: " << exec::cuda_unavailable_reason()

void expect_same(const PipelineResult& a, const PipelineResult& b, const std::vector<std::uint64_t>& ka,
                 const std::vector<std::uint64_t>& kb, const std::string& what) {
  const PipelineCounts &x = a.counts, &y = b.counts;
  EXPECT_EQ(x.points_in, y.points_in) << what;
  EXPECT_EQ(x.invalid, y.invalid) << what;
  EXPECT_EQ(x.cropped, y.cropped) << what;
  EXPECT_EQ(x.self_filtered, y.self_filtered) << what;
  EXPECT_EQ(x.voxels, y.voxels) << what;
  EXPECT_EQ(x.below_min_points, y.below_min_points) << what;
  EXPECT_EQ(x.not_persistent, y.not_persistent) << what;
  EXPECT_EQ(x.spheres, y.spheres) << what;
  ASSERT_EQ(a.world.size(), b.world.size()) << what;
  EXPECT_EQ(ka, kb) << what;
  const std::size_t n = a.world.size();
  if (n == 0) return;
  EXPECT_EQ(std::memcmp(a.world.x().data(), b.world.x().data(), n * sizeof(float)), 0) << what;
  EXPECT_EQ(std::memcmp(a.world.y().data(), b.world.y().data(), n * sizeof(float)), 0) << what;
  EXPECT_EQ(std::memcmp(a.world.z().data(), b.world.z().data(), n * sizeof(float)), 0) << what;
  for (std::size_t j = 0; j < n; ++j) ASSERT_EQ(a.world.radius(j), b.world.radius(j)) << what << " sphere " << j;
}

// Runs frames through a CPU and a CUDA pipeline of the same settings and compares them.
void compare(PipelineSettings s, const world::SphereWorld* robot, const std::vector<SensorFrame>& frames, const std::string& what,
             std::uint64_t* spheres = nullptr) {
  s.device = PipelineDevice::cpu;
  Pipeline cpu(s);
  s.device = PipelineDevice::cuda;
  Pipeline gpu(s);
  if (robot) {
    cpu.set_robot_spheres(*robot);
    gpu.set_robot_spheres(*robot);
  }
  const PipelineResult a = cpu.run(frames), b = gpu.run(frames);
  expect_same(a, b, cpu.last_keys(), gpu.last_keys(), what);
  std::printf(
      "[ cuda perception ] %-34s points %llu invalid %llu cropped %llu self %llu voxels %llu spheres %llu | "
      "cpu %.2f ms, cuda %.3f ms\n",
      what.c_str(), static_cast<unsigned long long>(b.counts.points_in), static_cast<unsigned long long>(b.counts.invalid),
      static_cast<unsigned long long>(b.counts.cropped), static_cast<unsigned long long>(b.counts.self_filtered),
      static_cast<unsigned long long>(b.counts.voxels), static_cast<unsigned long long>(b.counts.spheres), a.timings.total,
      b.timings.total);
  if (spheres) *spheres = b.counts.spheres;
}

struct Rig {
  std::array<testing::Camera, 2> cams = testing::table_cameras(848, 480);
  std::array<std::shared_ptr<const DepthImage>, 2> depth;
  std::array<std::shared_ptr<const PointCloud>, 2> clouds;
  world::SphereWorld robot;
  explicit Rig(unsigned seed) {
    testing::SyntheticScene scene = testing::table_scene();
    for (const auto& s : robot::posed_spheres(robot::kPandaReady)) {
      scene.balls.push_back({s.centre, s.radius});
      robot.add(s.centre.x, s.centre.y, s.centre.z, s.radius);
    }
    for (int c = 0; c < 2; ++c) {
      depth[c] = std::make_shared<const DepthImage>(
          testing::render(scene, cams[c], 0.001f, testing::RenderNoise{}, seed + static_cast<unsigned>(c)));
      clouds[c] = std::make_shared<const PointCloud>(back_project(*depth[c], cams[c].k, 0.001f));
    }
  }
  std::vector<SensorFrame> depth_frames() const {
    return {{depth[0], cams[0].k, 0.001f, cams[0].pose}, {depth[1], cams[1].k, 0.001f, cams[1].pose}};
  }
  std::vector<SensorFrame> cloud_frames() const { return {{clouds[0], cams[0].pose}, {clouds[1], cams[1].pose}}; }
};

PipelineSettings rig_settings(bool crop) {
  PipelineSettings s;
  s.voxel = 0.02f;
  if (crop) s.crop = {-0.3f, -0.8f, 0.02f, 1.2f, 0.8f, 1.3f};
  s.min_points = 3;
  s.self_margin = 0.02f;
  return s;
}

TEST(CudaPerception, RigDepthAndCloudFramesMatchTheCpu) {
  GMAPP_NEED_GPU();
  const Rig rig(17u);
  std::uint64_t spheres = 0;
  compare(rig_settings(true), &rig.robot, rig.depth_frames(), "rig depth, crop, self-filter", &spheres);
  EXPECT_GT(spheres, 500u);
  compare(rig_settings(true), &rig.robot, rig.cloud_frames(), "rig clouds, crop, self-filter");
  compare(rig_settings(false), &rig.robot, rig.depth_frames(), "rig depth, no crop");
  compare(rig_settings(false), nullptr, rig.depth_frames(), "rig depth, no crop, no robot");
  PipelineSettings fine = rig_settings(false);
  fine.voxel = 0.005f;
  fine.min_points = 1;
  compare(fine, &rig.robot, rig.depth_frames(), "rig depth, 5 mm voxels");
}

TEST(CudaPerception, WideCloudTakesTheSortPathAndMatches) {
  GMAPP_NEED_GPU();
  // Points spread over 2 km at 1 cm voxels: far too many cells for a dense count.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1000.0f, 1000.0f), small(-0.05f, 0.05f);
  auto c = std::make_shared<PointCloud>();
  for (int i = 0; i < 200000; ++i) {
    if (i % 3 == 0) {
      c->push_back(small(rng), small(rng), small(rng));  // a dense clump: voxels with many points
    } else {
      c->push_back(u(rng), u(rng), u(rng) * 0.01f);
    }
  }
  c->push_back(std::nanf(""), 1.0f, 2.0f);
  c->push_back(5000.0f, 0.0f, std::numeric_limits<float>::infinity());
  c->push_back(20000.0f, 0.0f, 0.0f);  // beyond the key's index range at 1 cm: counted as cropped
  PipelineSettings s;
  s.voxel = 0.01f;
  s.min_points = 2;
  compare(s, nullptr, {{c, Motorf(Rotor<float>::from_rotation_vector({0.1f, -0.2f, 0.3f}), {1.0f, 2.0f, 3.0f})}},
          "2 km cloud, 1 cm voxels (sort)");
  s.min_points = 1;
  compare(s, nullptr, {{c, Motorf()}}, "2 km cloud, min 1 (sort)");
}

TEST(CudaPerception, PersistenceOverASequenceMatches) {
  GMAPP_NEED_GPU();
  PipelineSettings s = rig_settings(true);
  s.persistence = 3;
  s.min_points = 2;
  Pipeline cpu(s);
  s.device = PipelineDevice::cuda;
  Pipeline gpu(s);
  std::uint64_t persistent = 0;
  for (unsigned f = 0; f < 6; ++f) {
    const Rig rig(40u + 2 * f);  // new noise and dropouts every frame
    cpu.set_robot_spheres(rig.robot);
    gpu.set_robot_spheres(rig.robot);
    const auto frames = rig.depth_frames();
    const PipelineResult a = cpu.run(frames), b = gpu.run(frames);
    expect_same(a, b, cpu.last_keys(), gpu.last_keys(), "persistence frame " + std::to_string(f));
    if (f < 2) {
      EXPECT_EQ(b.counts.spheres, 0u) << "frame " << f << ": too few earlier frames";
    } else {
      persistent += b.counts.spheres;
      EXPECT_GT(b.counts.not_persistent, 0u) << "frame " << f;
    }
  }
  EXPECT_GT(persistent, 0u);
  // reset() forgets the history on both.
  cpu.reset();
  gpu.reset();
  const Rig rig(99u);
  const PipelineResult a = cpu.run(rig.depth_frames()), b = gpu.run(rig.depth_frames());
  expect_same(a, b, cpu.last_keys(), gpu.last_keys(), "after reset");
  EXPECT_EQ(b.counts.spheres, 0u);
}

TEST(CudaPerception, EmptyAndInvalidInput) {
  GMAPP_NEED_GPU();
  const auto none = std::make_shared<const PointCloud>();
  auto nan = std::make_shared<PointCloud>();
  for (int i = 0; i < 1000; ++i) nan->push_back(std::nanf(""), 0.0f, 0.0f);
  auto zeros = std::make_shared<DepthImage>();
  zeros->width = 64;
  zeros->height = 48;
  zeros->data.assign(64 * 48, 0);
  compare(PipelineSettings{}, nullptr, {}, "no frames");
  compare(PipelineSettings{}, nullptr, {{none, Motorf()}}, "an empty cloud");
  compare(PipelineSettings{}, nullptr, {{nan, Motorf()}}, "all NaN");
  compare(PipelineSettings{}, nullptr, {{zeros, Intrinsics{50, 50, 32, 24}, 0.001f, Motorf()}}, "all-zero depth");
  PipelineSettings p;
  p.persistence = 2;
  compare(p, nullptr, {{nan, Motorf()}}, "all NaN, persistence 2");
}

TEST(CudaPerception, BadSettingsAndFramesAreRejected) {
  GMAPP_NEED_GPU();
  PipelineSettings s;
  s.device = PipelineDevice::cuda;
  s.persistence = 100;
  Pipeline p(s);
  auto c = std::make_shared<PointCloud>();
  c->push_back(0.0f, 0.0f, 0.0f);
  EXPECT_THROW(p.run({{c, Motorf()}}), Error);
  s.persistence = 1;
  Pipeline q(s);
  std::vector<SensorFrame> many(17, SensorFrame(c, Motorf()));
  try {
    q.run(many);
    ADD_FAILURE() << "17 frames accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("at most 16 sensors"), std::string::npos) << e.what();
  }
  // A bad frame is refused before anything reaches the device, and the pipeline still works after.
  auto d = std::make_shared<DepthImage>();
  d->width = 4;
  d->height = 4;
  d->data.assign(16, 1000);
  EXPECT_THROW(q.run({{d, Intrinsics{0, 50, 2, 2}, 0.001f, Motorf()}}), Error);
  const PipelineResult r = q.run({{d, Intrinsics{50, 50, 2, 2}, 0.001f, Motorf()}});
  EXPECT_EQ(r.counts.points_in, 16u);
  EXPECT_GT(r.counts.spheres, 0u);
}

TEST(CudaPerception, RealFilesMatchTheCpu) {
  GMAPP_NEED_GPU();
  const char* dir = std::getenv("GMAPP_DATA_DIR");
  if (dir == nullptr || *dir == '\0') GTEST_SKIP() << "GMAPP_DATA_DIR is not set (the folder holding real/ and check/)";
  int files = 0;
  {
    for (const fs::path& path : testing::real_sensor_files(dir)) {
      std::vector<SensorFrame> frames;
      try {
        if (testing::is_cloud_file(path)) {
          frames.emplace_back(std::make_shared<const PointCloud>(read_cloud(path.string())), Motorf());
        } else {
          const auto img = std::make_shared<const DepthImage>(read_depth(path.string()));
          frames.emplace_back(img, testing::nominal_intrinsics(*img), 0.001f, Motorf());
        }
      } catch (const Error& e) {
        // This build may lack a decoder (the GPU machine has no libtiff or liblzf): say so.
        const std::string why = e.what();
        if (why.find("built without") == std::string::npos) throw;
        std::printf("[ cuda perception ] %s: not read here (%s)\n", path.filename().c_str(), why.c_str());
        continue;
      }
      ++files;
      for (float voxel : {0.01f, 0.05f}) {
        PipelineSettings s;
        s.voxel = voxel;
        s.min_points = 2;
        compare(s, nullptr, frames, path.filename().string() + " @" + std::to_string(voxel).substr(0, 4));
      }
    }
  }
  EXPECT_GT(files, 5);
}

}  // namespace
}  // namespace gmapp::perception

namespace gmapp::perception {
namespace {

// The pipeline's device world is the host snapshot of its spheres, bit for bit; without the host
// copy the counts are the same and the world comes back empty; a result nobody else holds is
// refilled in place, one a planner holds is not touched.
TEST(CudaPerception, DeviceWorldIsTheSnapshotOfItsSpheres) {
  GMAPP_NEED_GPU();
  const Rig rig(23u);
  for (bool crop : {true, false}) {
    PipelineSettings s = rig_settings(crop);
    s.device = PipelineDevice::cuda;
    s.device_world = true;
    Pipeline p(s);
    p.set_robot_spheres(rig.robot);
    PipelineResult r;
    p.run(rig.depth_frames(), r);
    ASSERT_TRUE(r.device_world);
    ASSERT_GT(r.world.size(), 100u);
    EXPECT_GT(r.timings.device_world, 0.0);
    test::expect_same_snapshot(r.device_world->download(), *world::make_snapshot(r.world), crop ? "rig, crop" : "rig, no crop");
    const world::SphereWorld depth_world = r.world;
    const world::DeviceSnapshot* first = r.device_world.get();
    const std::uint64_t id = r.device_world->id();
    p.run(rig.depth_frames(), r);  // nobody else holds it: refilled in place, with a new id
    EXPECT_EQ(r.device_world.get(), first);
    EXPECT_NE(r.device_world->id(), id);
    const world::DeviceSnapshotPtr held = r.device_world;  // a planner's copy
    const world::DeviceSnapshotCopy before = held->download();
    p.run(rig.cloud_frames(), r);
    EXPECT_NE(r.device_world.get(), held.get());
    EXPECT_EQ(held->download().x, before.x) << "a held snapshot must not change";

    {  // the host world refilled in the result's own arrays
      PipelineSettings h = s;
      h.device_world = false;
      Pipeline ph(h);
      ph.set_robot_spheres(rig.robot);
      PipelineResult rh;
      ph.run(rig.depth_frames(), rh);
      const float* x0 = rh.world.x().data();
      const std::vector<float> xs = rh.world.x();
      ph.run(rig.depth_frames(), rh);
      EXPECT_EQ(rh.world.x().data(), x0) << "the same memory";
      EXPECT_EQ(rh.world.x(), xs) << "the same answer";
    }
    PipelineSettings d = s;
    d.host_world = false;
    Pipeline q(d);
    q.set_robot_spheres(rig.robot);
    PipelineResult e;
    q.run(rig.depth_frames(), e);
    EXPECT_EQ(e.world.size(), 0u);
    EXPECT_EQ(e.counts.spheres, depth_world.size());
    test::expect_same_snapshot(e.device_world->download(), *world::make_snapshot(depth_world), "rig, device only");
  }
}

}  // namespace
}  // namespace gmapp::perception
