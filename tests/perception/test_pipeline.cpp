// The CPU perception pipeline (voxelization against a brute-force reference, stage counts,
// filters) and FrameSync.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <tuple>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/perception/io.hpp"
#include "gmapp/perception/pipeline.hpp"
// The voxel groupings kept only to be compared (benchmarks/) and the pipeline's internal hooks
// (src/perception/, not installed).
#include "../../benchmarks/voxel_methods.hpp"

namespace gmapp::perception {
namespace {

using Key3 = std::tuple<int, int, int>;

// floor(p / voxel) per axis in float, counted in a std::map (lexicographic = key order).
std::map<Key3, int> reference_voxels(const std::vector<const PointCloud*>& clouds, float voxel) {
  std::map<Key3, int> m;
  for (const PointCloud* c : clouds)
    for (std::size_t i = 0; i < c->size(); ++i) {
      const float x = c->x[i], y = c->y[i], z = c->z[i];
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
      ++m[Key3(static_cast<int>(std::floor(x / voxel)), static_cast<int>(std::floor(y / voxel)),
               static_cast<int>(std::floor(z / voxel)))];
    }
  return m;
}

void expect_world_matches(const PipelineResult& r, const std::map<Key3, int>& ref, float voxel, int min_points,
                          const char* what) {
  std::vector<Key3> want;
  for (const auto& [k, n] : ref)
    if (n >= min_points) want.push_back(k);
  ASSERT_EQ(r.world.size(), want.size()) << what;
  EXPECT_EQ(r.counts.voxels, ref.size()) << what;
  EXPECT_EQ(r.counts.spheres, want.size()) << what;
  for (std::size_t j = 0; j < want.size(); ++j) {
    const auto [ix, iy, iz] = want[j];
    ASSERT_EQ(r.world.x()[j], static_cast<float>((ix + 0.5) * static_cast<double>(voxel))) << what << " sphere " << j;
    ASSERT_EQ(r.world.y()[j], static_cast<float>((iy + 0.5) * static_cast<double>(voxel))) << what << " sphere " << j;
    ASSERT_EQ(r.world.z()[j], static_cast<float>((iz + 0.5) * static_cast<double>(voxel))) << what << " sphere " << j;
    ASSERT_EQ(r.world.r()[j], voxel * 0.5f);
  }
}

PointCloud random_cloud(std::size_t n, std::uint32_t seed, float extent) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.0f, extent);
  std::uniform_real_distribution<float> u(-extent, extent);
  PointCloud c;
  c.height = 1;
  c.width = static_cast<std::uint32_t>(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (i % 3 == 0)
      c.push_back(g(rng), g(rng), g(rng));  // dense clusters near the origin
    else
      c.push_back(u(rng), u(rng), u(rng));
  }
  return c;
}

// A frame's own copy of a cloud or depth image.
std::shared_ptr<const PointCloud> share(const PointCloud& c) { return std::make_shared<const PointCloud>(c); }
std::shared_ptr<const DepthImage> share(const DepthImage& d) { return std::make_shared<const DepthImage>(d); }

// The library's voxel grouping (radix) and the two kept in benchmarks/ only to be compared with it.
using bench::VoxelMethod;
const VoxelMethod kMethods[] = {VoxelMethod::radix, VoxelMethod::sort, VoxelMethod::hash};
const char* method_name(VoxelMethod m) { return bench::voxel_method_name(m); }

TEST(PipelineVoxel, KeyRoundTrip) {
  for (std::int32_t v : {-kVoxelIndexBias, -1, 0, 1, kVoxelIndexBias - 1}) {
    const auto idx = voxel_index(voxel_key(v, -v - 1, 7));
    EXPECT_EQ(idx[0], v);
    EXPECT_EQ(idx[1], -v - 1);
    EXPECT_EQ(idx[2], 7);
  }
  EXPECT_LT(voxel_key(-1, 5, 5), voxel_key(0, -5, -5));  // x is the most significant
  EXPECT_LT(voxel_key(0, -1, 5), voxel_key(0, 0, -5));
}

TEST(PipelineVoxel, MatchesBruteForceOnRandomClouds) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const PointCloud a = random_cloud(40000, seed, 0.8f), b = random_cloud(25000, seed + 100, 2.5f);
    const std::vector<SensorFrame> frames = {{share(a), Motorf()}, {share(b), Motorf()}};
    for (float voxel : {0.013f, 0.04f, 0.25f}) {
      const auto ref = reference_voxels({&a, &b}, voxel);
      for (VoxelMethod m : kMethods) {
        for (int min_points : {1, 3}) {
          PipelineSettings s;
          s.voxel = voxel;
          s.min_points = min_points;
          Pipeline p(s);
          bench::use_voxel_method(p, m);
          const auto r = p.run(frames);
          EXPECT_EQ(r.counts.points_in, a.size() + b.size());
          EXPECT_EQ(r.counts.invalid + r.counts.cropped + r.counts.self_filtered, 0u);
          std::uint64_t below = 0;
          for (const auto& kv : ref) below += kv.second < min_points;
          EXPECT_EQ(r.counts.below_min_points, below);
          expect_world_matches(r, ref, voxel, min_points, method_name(m));
          EXPECT_EQ(p.last_keys().size(), r.world.size());
        }
      }
    }
  }
}

// A raster over a wavy surface (consecutive points in nearby voxels, as from a depth image) with
// min_points 1 takes the occupancy bitmap; a random cloud of the same box and the same points in
// shuffled order sort instead. All give the brute-force voxels, with any number of threads.
TEST(PipelineVoxel, CoherentCloudTakesTheOccupancyBitmapAndMatches) {
  PointCloud raster;
  for (int v = 0; v < 220; ++v)
    for (int u = 0; u < 300; ++u) {
      raster.x.push_back(-0.4f + 0.004f * static_cast<float>(u));
      raster.y.push_back(0.1f + 0.0037f * static_cast<float>(v));
      raster.z.push_back(0.3f * std::sin(0.02f * static_cast<float>(u)) + 0.2f * std::cos(0.03f * static_cast<float>(v)));
    }
  PointCloud shuffled = raster;
  std::mt19937 rng(5);
  for (std::size_t i = shuffled.size() - 1; i > 0; --i) {
    const std::size_t j = std::uniform_int_distribution<std::size_t>(0, i)(rng);
    std::swap(shuffled.x[i], shuffled.x[j]);
    std::swap(shuffled.y[i], shuffled.y[j]);
    std::swap(shuffled.z[i], shuffled.z[j]);
  }
  const float voxel = 0.01f;
  for (int min_points : {1, 2}) {
    for (const PointCloud* c : {&raster, &shuffled}) {
      const auto ref = reference_voxels({c}, voxel);
      const std::vector<SensorFrame> frames = {{share(*c), Motorf()}};
      std::vector<std::uint64_t> keys1;
      for (int threads : {1, 2, 3, 5}) {  // 5: more threads than set bits (at most 4 do)
        PipelineSettings s;
        s.voxel = voxel;
        s.min_points = min_points;
        s.threads = threads;
        Pipeline p(s);
        PipelineResult r;
        for (int run = 0; run < 2; ++run) {  // the bitmap must be clean again for the second run
          p.run(frames, r);
          const std::string what = std::string(c == &raster ? "raster" : "shuffled") + " min_points " +
                                   std::to_string(min_points) + " threads " + std::to_string(threads);
          const bool want_bitmap = c == &raster && min_points == 1;
          EXPECT_STREQ(detail::last_voxel_path(p), want_bitmap ? "bitmap" : "radix32") << what;
          expect_world_matches(r, ref, voxel, min_points, what.c_str());
          if (threads == 1 && run == 0) keys1 = p.last_keys();
          EXPECT_EQ(p.last_keys(), keys1) << what;
        }
      }
    }
  }
}

TEST(PipelineVoxel, BoundariesAndNegativeCoordinates) {
  // Points exactly on voxel faces (multiples of the voxel edge) belong to the voxel above: floor.
  PointCloud c;
  const float v = 0.25f;  // exact in binary, so k·v is exact
  for (int i = -4; i <= 4; ++i) c.push_back(static_cast<float>(i) * v, -static_cast<float>(i) * v, 0.0f);
  c.push_back(-1e-7f, -1e-7f, -1e-7f);
  const auto ref = reference_voxels({&c}, v);
  for (VoxelMethod m : kMethods) {
    PipelineSettings s;
    s.voxel = v;
    Pipeline p(s);
    bench::use_voxel_method(p, m);
    expect_world_matches(p.run({{share(c), Motorf()}}), ref, v, 1, method_name(m));
  }
  EXPECT_EQ(ref.count(Key3(-1, -1, -1)), 1u);
  EXPECT_EQ(ref.count(Key3(4, -4, 0)), 1u);
}

TEST(PipelineVoxel, WideIndexRangeUsesAllKeyBits) {
  // The radix path must cope with a cloud spanning the whole index range (many digit passes).
  PointCloud c;
  const float v = 1.0f;
  for (float x : {-1048576.0f, -3.5f, 0.5f, 1048575.0f})
    for (float y : {-1048000.0f, 2.0f, 1048575.0f}) c.push_back(x, y, -x - 1.0f);
  c.push_back(1048576.0f, 0, 0);  // index 2^20: beyond the key range → cropped
  c.push_back(-2.0e6f, 0, 0);
  const auto ref = [&] {
    PointCloud in;
    for (std::size_t i = 0; i + 2 < c.size(); ++i) in.push_back(c.x[i], c.y[i], c.z[i]);
    return reference_voxels({&in}, v);
  }();
  for (VoxelMethod m : kMethods) {
    PipelineSettings s;
    s.voxel = v;
    Pipeline p(s);
    bench::use_voxel_method(p, m);
    const auto r = p.run({{share(c), Motorf()}});
    EXPECT_EQ(r.counts.cropped, 2u) << method_name(m);
    expect_world_matches(r, ref, v, 1, method_name(m));
  }
}

TEST(PipelineVoxel, ExtrinsicsTransformIntoTheBaseFrame) {
  // A half turn about z and a shift: (x, y, z) → (−x + 1, −y + 2, z + 3), exact in float (the
  // rotation matrix is exactly diag(−1, −1, 1)).
  const PointCloud a = random_cloud(20000, 9, 0.5f), b = random_cloud(10000, 10, 0.5f);
  const Motorf e(Rotor<float>(0, 0, 0, 1), {1.0f, 2.0f, 3.0f});
  const Motorf f = Motorf::from_translation({-0.5f, 0.25f, 0.0f});
  PointCloud expected;
  for (std::size_t i = 0; i < a.size(); ++i) expected.push_back(-a.x[i] + 1.0f, -a.y[i] + 2.0f, a.z[i] + 3.0f);
  for (std::size_t i = 0; i < b.size(); ++i) expected.push_back(b.x[i] - 0.5f, b.y[i] + 0.25f, b.z[i] + 0.0f);
  PipelineSettings s;
  s.voxel = 0.05f;
  Pipeline p(s);
  expect_world_matches(p.run({{share(a), e}, {share(b), f}}), reference_voxels({&expected}, s.voxel), s.voxel, 1, "extrinsics");
}

TEST(PipelineCounts, InvalidCropSelfFilterExact) {
  PointCloud c;
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  // 3 invalid points
  c.push_back(nan, 0, 0);
  c.push_back(0, inf, 0);
  c.push_back(0, 0, -inf);
  // 4 outside the crop box [-1, 1]^2 × [0, 1]
  c.push_back(1.5f, 0, 0.5f);
  c.push_back(0, -1.01f, 0.5f);
  c.push_back(0, 0, -0.1f);
  c.push_back(0, 0, 1.2f);
  // 5 inside the robot sphere at (0.5, 0.5, 0.5) r = 0.1 grown by 0.05 (|d| < 0.15)
  c.push_back(0.5f, 0.5f, 0.5f);
  c.push_back(0.6f, 0.5f, 0.5f);
  c.push_back(0.5f, 0.36f, 0.5f);
  c.push_back(0.59f, 0.59f, 0.55f);
  c.push_back(0.5f, 0.5f, 0.64f);
  // 2 just outside it, 1 inside the second sphere at (-0.5, 0, 0.5) r = 0.05
  c.push_back(0.5f, 0.5f, 0.66f);
  c.push_back(0.62f, 0.62f, 0.5f);
  c.push_back(-0.5f, 0.02f, 0.52f);
  // 6 more kept: 3 in one voxel of 0.1, and points at the crop corner (the bounds are inclusive)
  for (int i = 0; i < 3; ++i) c.push_back(-0.95f, -0.95f, 0.05f + 0.01f * static_cast<float>(i));
  c.push_back(1.0f, 1.0f, 1.0f);
  c.push_back(0.99f, 0.99f, 0.99f);
  c.push_back(0.95f, 0.95f, 0.95f);
  PipelineSettings s;
  s.voxel = 0.1f;
  s.crop = {-1, -1, 0, 1, 1, 1};
  s.self_margin = 0.05f;
  world::SphereWorld robot;
  robot.add(0.5f, 0.5f, 0.5f, 0.1f);
  robot.add(-0.5f, 0.0f, 0.5f, 0.05f);
  for (VoxelMethod m : kMethods) {
    Pipeline p(s);
    bench::use_voxel_method(p, m);
    p.set_robot_spheres(robot);
    const auto r = p.run({{share(c), Motorf()}});
    EXPECT_EQ(r.counts.points_in, c.size());
    EXPECT_EQ(r.counts.invalid, 3u);
    EXPECT_EQ(r.counts.cropped, 4u);
    EXPECT_EQ(r.counts.self_filtered, 6u);
    const std::uint64_t kept = r.counts.points_in - r.counts.invalid - r.counts.cropped - r.counts.self_filtered;
    EXPECT_EQ(kept, 8u);
    EXPECT_EQ(r.counts.voxels, 5u);  // (5,5,6) (6,6,5) (-10,-10,0) (10,10,10) (9,9,9)
    EXPECT_EQ(r.counts.spheres, 5u);
    // Without the robot the self-filter removes nothing.
    Pipeline q(s);
    EXPECT_EQ(q.run({{share(c), Motorf()}}).counts.self_filtered, 0u);
  }
}

TEST(PipelineCounts, SelfFilterMatchesBruteForceWithManySpheres) {
  // A grid-accelerated self-filter must remove exactly the points some grown sphere contains.
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.6f, 0.6f), ur(0.02f, 0.12f);
  world::SphereWorld robot;
  for (int i = 0; i < 60; ++i) robot.add(u(rng), u(rng), u(rng), ur(rng));
  const PointCloud c = random_cloud(50000, 11, 0.7f);
  const float margin = 0.03f;
  std::uint64_t inside = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    bool in = false;
    for (std::size_t j = 0; j < robot.size() && !in; ++j) {
      const float dx = c.x[i] - robot.x()[j], dy = c.y[i] - robot.y()[j], dz = c.z[i] - robot.z()[j];
      const float R = robot.r()[j] + margin;
      in = dx * dx + dy * dy + dz * dz <= R * R;
    }
    inside += in;
  }
  PipelineSettings s;
  s.self_margin = margin;
  Pipeline p(s);
  p.set_robot_spheres(robot);
  const auto r = p.run({{share(c), Motorf()}});
  EXPECT_GT(inside, 1000u);
  EXPECT_EQ(r.counts.self_filtered, inside);
}

TEST(PipelineFilter, MinPoints) {
  PointCloud c;
  for (int n = 1; n <= 5; ++n)
    for (int i = 0; i < n; ++i) c.push_back(0.1f * static_cast<float>(n) + 0.05f, 0.05f, 0.05f);
  PipelineSettings s;
  s.voxel = 0.1f;
  for (int mp = 1; mp <= 6; ++mp) {
    s.min_points = mp;
    Pipeline p(s);
    const auto r = p.run({{share(c), Motorf()}});
    EXPECT_EQ(r.counts.voxels, 5u);
    EXPECT_EQ(r.counts.spheres, static_cast<std::uint64_t>(std::max(0, 6 - mp))) << "min_points " << mp;
    EXPECT_EQ(r.counts.below_min_points, static_cast<std::uint64_t>(std::min(5, mp - 1)));
  }
}

TEST(PipelineFilter, Persistence) {
  // Voxel A is seen in every frame, B in frames 0, 1, 3, 4, 5, C only in frame 2.
  PointCloud a, ab, ac;
  a.push_back(0.05f, 0.05f, 0.05f);
  ab = a;
  ab.push_back(0.25f, 0.05f, 0.05f);
  ac = a;
  ac.push_back(0.45f, 0.05f, 0.05f);
  const std::shared_ptr<const PointCloud> seq[] = {share(ab), share(ab), share(ac), share(ab), share(ab), share(ab)};
  PipelineSettings s;
  s.voxel = 0.1f;
  s.persistence = 3;
  Pipeline p(s);
  const std::uint64_t want[] = {0, 0, 1, 1, 1, 2};  // spheres per frame
  for (int f = 0; f < 6; ++f) {
    const auto r = p.run({{seq[f], Motorf()}});
    EXPECT_EQ(r.counts.spheres, want[f]) << "frame " << f;
    EXPECT_EQ(r.counts.not_persistent, r.counts.voxels - r.counts.spheres) << "frame " << f;
    if (f == 2) {
      EXPECT_EQ(r.world.x()[0], 0.05f);
    }
  }
  p.reset();
  EXPECT_EQ(p.run({{share(ab), Motorf()}}).counts.spheres, 0u);
  // persistence 1 is this frame only.
  s.persistence = 1;
  Pipeline q(s);
  EXPECT_EQ(q.run({{share(ac), Motorf()}}).counts.spheres, 2u);
  EXPECT_EQ(q.run({{share(ab), Motorf()}}).counts.spheres, 2u);
}

TEST(PipelineFilter, PersistenceCountsOnlyVoxelsWithEnoughPoints) {
  PointCloud one, two;
  one.push_back(0.05f, 0.05f, 0.05f);
  two = one;
  two.push_back(0.06f, 0.05f, 0.05f);
  PipelineSettings s;
  s.voxel = 0.1f;
  s.persistence = 2;
  s.min_points = 2;
  Pipeline p(s);
  EXPECT_EQ(p.run({{share(two), Motorf()}}).counts.spheres, 0u);
  EXPECT_EQ(p.run({{share(one), Motorf()}}).counts.spheres, 0u);  // too few points this frame
  EXPECT_EQ(p.run({{share(two), Motorf()}}).counts.spheres, 0u);  // the frame before did not count
  EXPECT_EQ(p.run({{share(two), Motorf()}}).counts.spheres, 1u);
}

TEST(PipelineSettings, BadSettingsThrow) {
  auto throws = [](PipelineSettings s, const char* needle) {
    try {
      Pipeline p(s);
      ADD_FAILURE() << "no throw for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  PipelineSettings s;
  s.voxel = 0;
  throws(s, "voxel must be");
  s.voxel = std::numeric_limits<float>::quiet_NaN();
  throws(s, "voxel must be");
  s = {};
  s.crop = {0, 0, 1, 1, 1, 0};
  throws(s, "zmin (1) is greater than zmax (0)");
  s = {};
  s.crop[0] = std::numeric_limits<float>::quiet_NaN();
  throws(s, "crop x bound is NaN");
  s = {};
  s.min_points = 0;
  throws(s, "min_points must be >= 1");
  s = {};
  s.persistence = 0;
  throws(s, "persistence must be in [1, 1000]");
  s = {};
  s.self_margin = -0.1f;
  throws(s, "self_margin");
  s = {};
  s.device_world = true;  // the CPU pipeline's world is on the host
  throws(s, "device_world needs device cuda");
  s = {};
  s.host_world = false;
  throws(s, "host_world off needs device_world on");
  s = {};
  s.device_cell = -1.0f;
  throws(s, "device_cell must be");
  EXPECT_NO_THROW(Pipeline(PipelineSettings{}));
}

TEST(PipelineSettings, BadFramesThrow) {
  Pipeline p;
  EXPECT_THROW(p.run({{nullptr, Motorf()}}), Error);
  PointCloud c;
  c.push_back(0, 0, 0);
  Motorf bad;
  bad.rotor = Rotor<float>(2, 0, 0, 0);
  EXPECT_THROW(p.run({{share(c), bad}}), Error);
  bad.rotor = Rotor<float>();
  bad.translation.x = std::numeric_limits<float>::infinity();
  EXPECT_THROW(p.run({{share(c), bad}}), Error);
  // No frames at all: an empty world.
  const auto r = p.run({});
  EXPECT_EQ(r.counts.points_in, 0u);
  EXPECT_TRUE(r.world.empty());
}

// A depth frame goes through the same back-projection as back_project(): the pipeline's counts and
// voxels are those of the back-projected cloud.
TEST(PipelineDepth, DepthFramesEqualTheirBackProjectedClouds) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> raw(0, 4000);
  DepthImage d;
  d.width = 97;
  d.height = 61;
  d.data.resize(97 * 61);
  for (auto& v : d.data) v = static_cast<std::uint16_t>(raw(rng) < 400 ? 0 : raw(rng));
  const Intrinsics k{70.0f, 72.0f, 48.3f, 30.1f};
  const Motorf pose(Rotor<float>::from_rotation_vector({0.3f, -1.2f, 0.4f}), {0.5f, -0.2f, 1.1f});
  const PointCloud c = back_project(d, k, 0.001f);
  PipelineSettings s;
  s.voxel = 0.03f;
  s.crop = {-1.0f, -2.0f, -0.5f, 2.0f, 1.0f, 3.0f};
  s.min_points = 2;
  Pipeline a(s), b(s);
  world::SphereWorld robot;
  robot.add(0.5f, -0.2f, 1.5f, 0.3f);
  a.set_robot_spheres(robot);
  b.set_robot_spheres(robot);
  const PipelineResult rd = a.run({{share(d), k, 0.001f, pose}}), rc = b.run({{share(c), pose}});
  EXPECT_EQ(rd.counts.points_in, rc.counts.points_in);
  EXPECT_EQ(rd.counts.invalid, rc.counts.invalid);
  EXPECT_GT(rd.counts.invalid, 0u);
  EXPECT_EQ(rd.counts.cropped, rc.counts.cropped);
  EXPECT_EQ(rd.counts.self_filtered, rc.counts.self_filtered);
  EXPECT_GT(rd.counts.self_filtered, 0u);
  EXPECT_EQ(rd.counts.voxels, rc.counts.voxels);
  EXPECT_EQ(rd.counts.spheres, rc.counts.spheres);
  EXPECT_GT(rd.counts.spheres, 10u);
  EXPECT_EQ(a.last_keys(), b.last_keys());
}

TEST(PipelineDepth, BadDepthFramesThrow) {
  Pipeline p;
  DepthImage d;
  d.width = 4;
  d.height = 3;
  d.data.assign(12, 500);
  PointCloud c;
  c.push_back(0, 0, 0);
  const Intrinsics k{50, 50, 2, 1.5f};
  auto throws = [&](SensorFrame f, const char* needle) {
    try {
      p.run({SensorFrame(share(c), Motorf()), f});
      ADD_FAILURE() << "no throw for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
    }
  };
  SensorFrame both(share(d), k, 0.001f, Motorf());
  both.cloud = share(c);
  throws(both, "both a cloud and a depth image");
  throws(SensorFrame(), "neither a cloud nor a depth image");
  throws(SensorFrame(share(d), Intrinsics{0, 50, 2, 1}, 0.001f, Motorf()), "fx and fy must be finite and > 0");
  throws(SensorFrame(share(d), Intrinsics{50, 50, std::nanf(""), 1}, 0.001f, Motorf()), "cx and cy must be finite");
  throws(SensorFrame(share(d), k, 0.0f, Motorf()), "depth scale must be finite and > 0");
  throws(SensorFrame(share(d), k, std::numeric_limits<float>::infinity(), Motorf()), "depth scale must be finite and > 0");
  DepthImage short_image = d;
  short_image.data.resize(11);
  throws(SensorFrame(share(short_image), k, 0.001f, Motorf()), "holds 11 values, not 4 x 3");
  // The pipeline is unharmed: a good pair still runs.
  const PipelineResult r = p.run({SensorFrame(share(c), Motorf()), SensorFrame(share(d), k, 0.001f, Motorf())});
  EXPECT_EQ(r.counts.points_in, 13u);
  EXPECT_GT(r.counts.spheres, 0u);
}

TEST(PipelineDepth, DeviceCudaWithoutAGpuSaysWhy) {
  if (exec::cuda_available()) GTEST_SKIP() << "this machine has a CUDA device (tests/gpu covers the CUDA pipeline)";
  PipelineSettings s;
  s.device = PipelineDevice::cuda;
  try {
    Pipeline p(s);
    ADD_FAILURE() << "device cuda accepted without a GPU";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("perception: device cuda: "), std::string::npos) << e.what();
  }
}

// Threads split the points into segments; any number gives the one-thread result: every count and
// every key, for every voxel method (radix: the dense path at a coarse voxel, the sorted 32-bit
// path at a fine one), with crop, self-filter, invalid points, out-of-range points, a depth frame
// and persistence.
TEST(PipelineThreads, AnyNumberGivesTheOneThreadResult) {
  PointCloud a = random_cloud(30011, 7, 1.5f), b = random_cloud(12345, 8, 3.0f);
  a.x[5] = std::numeric_limits<float>::quiet_NaN();
  b.z[17] = std::numeric_limits<float>::infinity();
  b.x[99] = 5.0e6f;  // beyond the key's index range at these voxels
  DepthImage d;
  d.width = 53;
  d.height = 41;
  d.data.resize(53 * 41);
  for (std::size_t i = 0; i < d.data.size(); ++i) d.data[i] = static_cast<std::uint16_t>(i % 7 == 0 ? 0 : 500 + (i * 37) % 3000);
  world::SphereWorld robot;
  robot.add(0.2f, 0.1f, 0.0f, 0.4f);
  robot.add(-0.5f, 0.3f, 0.2f, 0.25f);
  const std::vector<SensorFrame> frames = {
      {share(a), Motorf()},
      {share(d), Intrinsics{40, 40, 26, 20}, 0.001f, Motorf::from_translation({0.1f, 0, 0})},
      {share(b), Motorf(Rotor<float>::from_rotation_vector({0.2f, 0.1f, -0.3f}), {0.3f, 0, 0})}};
  // Voxels of 11 mm (radix sort), 6 cm (with min_points 1: the occupancy bitmap) and 30 cm (dense counts).
  for (VoxelMethod m : kMethods)
    for (float voxel : {0.011f, 0.06f, 0.3f})
      for (int min_points : {1, 2}) {
        PipelineSettings s;
        s.voxel = voxel;
        s.min_points = min_points;
        s.persistence = 2;
        s.crop = {-2.0f, -2.5f, -2.0f, 2.0f, 2.0f, 1e7f};
        std::vector<Pipeline> pipes;
        for (int threads : {1, 2, 3, 5}) {
          s.threads = threads;
          pipes.emplace_back(s);
          bench::use_voxel_method(pipes.back(), m);
          pipes.back().set_robot_spheres(robot);
        }
        for (int frame = 0; frame < 2; ++frame) {
          const PipelineResult ref = pipes[0].run(frames);
          EXPECT_GT(ref.counts.self_filtered, 0u);
          EXPECT_GT(ref.counts.invalid, 0u);
          if (frame == 1) {
            EXPECT_GT(ref.counts.spheres, 0u);
          }
          for (std::size_t k = 1; k < pipes.size(); ++k) {
            const PipelineResult r = pipes[k].run(frames);
            const std::string what =
                std::string(method_name(m)) + " voxel " + std::to_string(voxel) + " pipe " + std::to_string(k);
            EXPECT_EQ(r.counts.points_in, ref.counts.points_in) << what;
            EXPECT_EQ(r.counts.invalid, ref.counts.invalid) << what;
            EXPECT_EQ(r.counts.cropped, ref.counts.cropped) << what;
            EXPECT_EQ(r.counts.self_filtered, ref.counts.self_filtered) << what;
            EXPECT_EQ(r.counts.voxels, ref.counts.voxels) << what;
            EXPECT_EQ(r.counts.below_min_points, ref.counts.below_min_points) << what;
            EXPECT_EQ(r.counts.not_persistent, ref.counts.not_persistent) << what;
            EXPECT_EQ(pipes[k].last_keys(), pipes[0].last_keys()) << what;
          }
        }
      }
  PipelineSettings bad;
  bad.threads = -1;
  EXPECT_THROW(Pipeline{bad}, Error);
  bad.threads = 257;
  EXPECT_THROW(Pipeline{bad}, Error);
}

// run(frames, out) refills the caller's result: the same answer as run(frames), in the same memory
// once warm.
TEST(PipelineReuse, RunIntoTheSameResultReusesItsMemory) {
  const PointCloud a = random_cloud(20000, 11, 1.0f);
  const std::vector<SensorFrame> frames = {{share(a), Motorf()}};
  PipelineSettings s;
  s.voxel = 0.05f;
  Pipeline p(s), q(s);
  PipelineResult out;
  p.run(frames, out);
  const PipelineResult want = q.run(frames);
  ASSERT_GT(want.world.size(), 100u);
  const float* x0 = out.world.x().data();
  for (int k = 0; k < 3; ++k) {
    p.run(frames, out);
    EXPECT_EQ(out.world.x().data(), x0) << "run " << k << " reallocated the world";
    EXPECT_EQ(out.world.x(), want.world.x());
    EXPECT_EQ(out.world.y(), want.world.y());
    EXPECT_EQ(out.world.z(), want.world.z());
    EXPECT_EQ(out.world.r(), want.world.r());
    EXPECT_EQ(out.counts.spheres, want.counts.spheres);
    EXPECT_EQ(out.counts.points_in, want.counts.points_in);
  }
  // A smaller frame into the same result: the counts are this frame's, not accumulated.
  PointCloud b;
  b.push_back(0.01f, 0.01f, 0.01f);
  p.run({{share(b), Motorf()}}, out);
  EXPECT_EQ(out.counts.points_in, 1u);
  EXPECT_EQ(out.world.size(), 1u);
  EXPECT_EQ(out.world.max_radius(), 0.025f);
}

// --- FrameSync -----------------------------------------------------------------------------------

PointCloud tagged(float v) {
  PointCloud c;
  c.push_back(v, 0, 0);
  return c;
}

TEST(FrameSync, FusesOnlyWithinTolerance) {
  FrameSync fs(2, 0.010, 0.5);
  std::vector<SensorFrame> out;
  EXPECT_FALSE(fs.pop(out));
  fs.push(0, tagged(1), Motorf(), 1.000);
  EXPECT_FALSE(fs.pop(out));  // sensor 1 has nothing yet
  fs.push(1, tagged(2), Motorf::from_translation({0, 1, 0}), 1.030);
  EXPECT_FALSE(fs.pop(out));  // 30 ms apart
  fs.push(0, tagged(3), Motorf(), 1.035);  // replaces sensor 0's frame
  EXPECT_EQ(fs.replaced(), 1u);
  ASSERT_TRUE(fs.pop(out));
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].cloud->x[0], 3.0f);
  EXPECT_EQ(out[1].cloud->x[0], 2.0f);
  EXPECT_EQ(out[1].extrinsics.translation.y, 1.0f);
  EXPECT_DOUBLE_EQ(out[0].stamp, 1.035);
  EXPECT_FALSE(fs.pop(out));  // consumed
  EXPECT_EQ(out.size(), 2u);  // out stays as it was
  EXPECT_EQ(fs.dropped(), 0u);
}

TEST(FrameSync, ExactToleranceFuses) {
  FrameSync fs(3, 0.02, 1.0);
  fs.push(0, tagged(0), Motorf(), 0.0);
  fs.push(1, tagged(0), Motorf(), 0.01);
  fs.push(2, tagged(0), Motorf(), 0.015625);
  std::vector<SensorFrame> out;
  EXPECT_TRUE(fs.pop(out));
  FrameSync zero(1, 0.0, 1.0);
  zero.push(0, tagged(0), Motorf(), 5.0);
  EXPECT_TRUE(zero.pop(out));
  EXPECT_EQ(out.size(), 1u);
}

TEST(FrameSync, TimeoutDropsAndCounts) {
  FrameSync fs(2, 0.01, 0.1);
  std::vector<SensorFrame> out;
  fs.push(1, tagged(1), Motorf(), 10.0);
  fs.push(0, tagged(0), Motorf(), 10.05);  // within the timeout: sensor 1's frame stays
  EXPECT_EQ(fs.dropped(), 0u);
  fs.push(0, tagged(0), Motorf(), 10.2);  // sensor 1's frame is now 0.2 s old: dropped
  EXPECT_EQ(fs.dropped(), 1u);
  EXPECT_EQ(fs.replaced(), 1u);
  fs.push(1, tagged(1), Motorf(), 10.05);  // too old on arrival
  EXPECT_EQ(fs.dropped(), 2u);
  EXPECT_FALSE(fs.pop(out));
  fs.push(0, tagged(0), Motorf(), 10.1);  // older than the stored frame of sensor 0: dropped
  EXPECT_EQ(fs.dropped(), 3u);
  fs.push(1, tagged(1), Motorf(), 10.205);
  ASSERT_TRUE(fs.pop(out));
  EXPECT_DOUBLE_EQ(out[0].stamp, 10.2);
  EXPECT_DOUBLE_EQ(out[1].stamp, 10.205);
}

TEST(FrameSync, PoppedCloudsOutliveLaterPushes) {
  FrameSync fs(1, 0.0, 1.0);
  std::vector<SensorFrame> out;
  fs.push(0, tagged(7), Motorf(), 1.0);
  ASSERT_TRUE(fs.pop(out));
  fs.push(0, tagged(8), Motorf(), 1.1);  // stored in the slot, not where `out` points
  EXPECT_EQ(out[0].cloud->x[0], 7.0f);
  Pipeline p;
  EXPECT_EQ(p.run(out).counts.points_in, 1u);
}

// A shared cloud is stored and handed on as it is: the popped frame holds the same cloud, no copy.
TEST(FrameSync, SharedCloudsAreNotCopied) {
  FrameSync fs(1, 0.0, 1.0);
  const auto cloud = std::make_shared<const PointCloud>(tagged(4));
  fs.push(0, cloud, Motorf(), 2.0);
  std::vector<SensorFrame> out;
  ASSERT_TRUE(fs.pop(out));
  EXPECT_EQ(out[0].cloud.get(), cloud.get());
  EXPECT_THROW(fs.push(0, std::shared_ptr<const PointCloud>(), Motorf(), 3.0), Error);
}

TEST(FrameSync, BadArgumentsThrow) {
  EXPECT_THROW(FrameSync(0, 0.01, 1.0), Error);
  EXPECT_THROW(FrameSync(1, -0.01, 1.0), Error);
  EXPECT_THROW(FrameSync(1, std::nan(""), 1.0), Error);
  EXPECT_THROW(FrameSync(1, 0.01, 0.0), Error);
  FrameSync fs(2, 0.01, 1.0);
  EXPECT_THROW(fs.push(2, tagged(0), Motorf(), 0.0), Error);
  EXPECT_THROW(fs.push(-1, tagged(0), Motorf(), 0.0), Error);
  EXPECT_THROW(fs.push(0, tagged(0), Motorf(), std::nan("")), Error);
  EXPECT_THROW(fs.push(0, tagged(0), Motorf(), std::numeric_limits<double>::infinity()), Error);
}

}  // namespace
}  // namespace gmapp::perception
