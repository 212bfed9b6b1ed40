// SphereWorld validation, primitive sampling, GridIndex exactness, nearest-neighbour offsets.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/world/device_snapshot.hpp"
#include "gmapp/world/primitives.hpp"
#include "gmapp/world/snapshot.hpp"
#include "support.hpp"

namespace gmapp::world {
namespace {

TEST(SphereWorld, RejectsBadSpheresNamingTheIndex) {
  SphereWorld w;
  w.add(0, 0, 0, 0.1f);
  try {
    w.add(std::numeric_limits<float>::quiet_NaN(), 0, 0, 0.1f);
    FAIL() << "NaN centre accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sphere 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(w.add(0, 0, 0, 0.0f), Error);
  EXPECT_THROW(w.add(0, 0, 0, -1.0f), Error);
  EXPECT_THROW(w.add(0, std::numeric_limits<float>::infinity(), 0, 1.0f), Error);
  EXPECT_EQ(w.size(), 1u) << "a rejected sphere must not be added";
  EXPECT_THROW(SphereWorld({0.f}, {0.f, 1.f}, {0.f}, {1.f}), Error);
  // The array constructor checks every sphere and names the first bad one.
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  struct Bad {
    std::vector<float> x, y, z, r;
    const char* words;
  } cases[] = {{{0, 1, nan, 3}, {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 1, 1, 1}, "sphere 2: centre is not finite"},
               {{0, 1, 2, 3}, {0, 0, 0, -inf}, {0, 0, 0, 0}, {1, 1, 1, 1}, "sphere 3: centre is not finite"},
               {{0, 1, 2, 3}, {0, 0, 0, 0}, {0, inf, 0, 0}, {1, 1, 1, 1}, "sphere 1: centre is not finite"},
               {{0, 1, 2, 3}, {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 1, 1}, "sphere 1: radius must be finite and > 0"},
               {{0, 1, 2, 3}, {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 1, -2, nan}, "sphere 2: radius must be finite and > 0"},
               {{0, 1, 2, 3}, {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 1, 1, nan}, "sphere 3: radius must be finite and > 0"},
               {{0, 1, 2, 3}, {0, 0, 0, 0}, {0, 0, 0, 0}, {inf, 1, 1, 1}, "sphere 0: radius must be finite and > 0"}};
  for (const Bad& b : cases) {
    try {
      SphereWorld bad(b.x, b.y, b.z, b.r);
      ADD_FAILURE() << "accepted: " << b.words;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(b.words), std::string::npos) << e.what();
    }
  }
  const SphereWorld good({0, 1, 2}, {0, 0, 0}, {0, 0, 0}, {0.1f, 0.7f, 0.2f});
  EXPECT_EQ(good.max_radius(), 0.7f);
}

TEST(Primitives, BoxSamplesTheLattice) {
  Box b;
  b.size = {1.0f, 1.0f, 0.16f};
  const SphereWorld w = sample(b, 0.02f);
  // 25 × 25 cells of 0.04 m, 4 layers: the paper scenes' wall.
  EXPECT_EQ(w.size(), 25u * 25u * 4u);
  float zmax = -1;
  for (std::size_t i = 0; i < w.size(); ++i) zmax = std::max(zmax, w.z()[i]);
  EXPECT_NEAR(zmax, 0.06f, 1e-6f);
  EXPECT_FLOAT_EQ(w.radius(0), 0.02f);
  // A box thinner than the lattice still gets one layer.
  b.size = {0.2f, 0.2f, 0.001f};
  EXPECT_EQ(sample(b, 0.02f).size(), 25u);
}

TEST(Primitives, RotatedBoxKeepsItsShape) {
  Box b;
  b.size = {0.4f, 0.2f, 0.04f};
  b.pose = Motorf(Rotor<float>::from_rotation_vector({0, 0, 1.5707963f}), {1, 2, 3});
  const SphereWorld w = sample(b, 0.02f);
  EXPECT_EQ(w.size(), 10u * 5u);
  for (std::size_t i = 0; i < w.size(); ++i) {
    EXPECT_LE(std::fabs(w.x()[i] - 1.0f), 0.1f + 1e-5f);  // the long axis now runs along y
    EXPECT_LE(std::fabs(w.y()[i] - 2.0f), 0.2f + 1e-5f);
  }
}

TEST(Primitives, SphereAndCylinderStayInside) {
  const SphereWorld s = sample(Sphere{{0, 0, 0}, 0.2f}, 0.02f);
  EXPECT_GT(s.size(), 100u);
  for (std::size_t i = 0; i < s.size(); ++i) EXPECT_LE(norm(s.centre(i)), 0.2f + 1e-5f);
  Cylinder c;
  c.radius = 0.1f;
  c.height = 0.4f;
  const SphereWorld cw = sample(c, 0.02f);
  EXPECT_GT(cw.size(), 10u * 20u);
  for (std::size_t i = 0; i < cw.size(); ++i) {
    EXPECT_LE(std::hypot(cw.x()[i], cw.y()[i]), 0.1f + 1e-5f);
    EXPECT_LE(std::fabs(cw.z()[i]), 0.2f);
  }
  EXPECT_THROW(sample(Sphere{{0, 0, 0}, -1.0f}, 0.02f), Error);
  EXPECT_THROW(sample(c, 0.0f), Error);
  c.height = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(sample(c, 0.02f), Error);
}

std::vector<std::uint32_t> brute_query(const SphereWorld& w, const Vec3<float>& p, float radius) {
  std::vector<std::uint32_t> out;
  for (std::size_t i = 0; i < w.size(); ++i) {
    const float dx = w.x()[i] - p.x, dy = w.y()[i] - p.y, dz = w.z()[i] - p.z;
    if (std::sqrt(dx * dx + dy * dy + dz * dz) - w.r()[i] <= radius) out.push_back(static_cast<std::uint32_t>(i));
  }
  return out;
}

// Without a usable GPU (CI, this build's CPU tests) a device snapshot cannot be made: a clear
// error, and a CPU planner refuses a null one. (With a GPU: tests/gpu/test_device_world.cpp.)
TEST(DeviceSnapshot, WithoutAGpuTheErrorSaysWhy) {
  SphereWorld w;
  w.add(0, 0, 0, 0.1f);
  if (exec::cuda_available()) GTEST_SKIP() << "a GPU is present: the GPU tests cover the device snapshot";
  try {
    (void)make_device_snapshot(w);
    ADD_FAILURE() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("device snapshot: "), std::string::npos) << e.what();
  }
  planner::Planner cpu(planner::multi_ensemble(), planner::PlannerSettings{}, exec::cpu_grid);
  EXPECT_THROW(cpu.set_world(DeviceSnapshotPtr{}), Error);
}

TEST(GridIndex, QueryEqualsBruteForce) {
  std::mt19937 rng(7);
  for (std::size_t n : {0u, 1u, 2u, 17u, 1000u, 20000u}) {
    const SphereWorld w = test::random_world(n, static_cast<std::uint32_t>(n) + 1);
    for (float cell : {0.05f, 0.1f, 0.37f}) {
      const GridIndex g(w, cell);
      EXPECT_EQ(g.size(), n);
      EXPECT_EQ(g.padded_size() % GridIndex::kPad, 0u);
      EXPECT_GE(g.padded_size(), n + GridIndex::kPad);
      std::uniform_real_distribution<float> u(-1.3f, 1.3f), r(0.0f, 0.7f);
      for (int k = 0; k < 40; ++k) {
        const Vec3<float> p(u(rng), u(rng), u(rng));
        const float rad = r(rng);
        EXPECT_EQ(g.query(p, rad), brute_query(w, p, rad)) << "n=" << n << " cell=" << cell;
      }
    }
  }
}

TEST(GridIndex, SortedArraysArePermutationOfTheWorld) {
  const SphereWorld w = test::random_world(5000, 3);
  const GridIndex g(w, 0.1f);
  std::vector<std::uint32_t> idx = g.original_index();
  for (std::size_t k = 0; k < g.size(); ++k) {
    EXPECT_EQ(g.x()[k], w.x()[idx[k]]);
    EXPECT_EQ(g.r()[k], w.r()[idx[k]]);
  }
  std::sort(idx.begin(), idx.end());
  for (std::size_t k = 0; k < idx.size(); ++k) ASSERT_EQ(idx[k], k);
  for (std::size_t k = g.size(); k < g.padded_size(); ++k) {
    EXPECT_EQ(g.r()[k], 0.0f);
    EXPECT_EQ(g.x()[k], GridIndex::kFar);
  }
}

TEST(GridIndex, SparseWorldGetsBoundedCells) {
  SphereWorld w;
  w.add(0, 0, 0, 0.1f);
  w.add(500, 300, -200, 0.1f);
  const GridIndex g(w, 0.01f);
  const double cells = double(g.nx()) * g.ny() * g.nz();
  EXPECT_LE(cells, 65536.0 * 1.001);
  EXPECT_EQ(g.query({500, 300, -200}, 0.05f), std::vector<std::uint32_t>{1});
  EXPECT_EQ(g.query({0, 0, 0}, 1000.0f).size(), 2u);
  EXPECT_THROW(GridIndex(w, 0.0f), Error);
  EXPECT_THROW(GridIndex(w, std::numeric_limits<float>::quiet_NaN()), Error);
}

TEST(Snapshot, NearestNeighbourOffsetsEqualBruteForce) {
  for (std::size_t n : {1u, 2u, 300u, 4000u}) {
    SphereWorld w = test::random_world(n, 11 + static_cast<std::uint32_t>(n));
    if (n == 300) w.add(w.x()[0], w.y()[0], w.z()[0], 0.03f);  // a coincident pair
    const WorldSnapshot s(w, {0.08f, true});
    const GridIndex& g = s.grid();
    for (std::size_t k = 0; k < g.size(); ++k) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j < g.size(); ++j) {
        if (j == k) continue;
        const double dx = double(g.x()[j]) - g.x()[k], dy = double(g.y()[j]) - g.y()[k], dz = double(g.z()[j]) - g.z()[k];
        best = std::min(best, dx * dx + dy * dy + dz * dz);
      }
      const double got =
          double(s.nn_x()[k]) * s.nn_x()[k] + double(s.nn_y()[k]) * s.nn_y()[k] + double(s.nn_z()[k]) * s.nn_z()[k];
      if (g.size() == 1) {
        EXPECT_EQ(got, 0.0);
      } else {
        EXPECT_NEAR(std::sqrt(got), std::sqrt(best), 1e-6) << "n=" << n << " k=" << k;
      }
    }
  }
}

TEST(Snapshot, NearestNeighbourThreadsGiveTheSameOffsets) {
  const SphereWorld w = test::random_world(20000, 5);
  SnapshotOptions one{0.08f, true, 1}, three{0.08f, true, 3}, all{0.08f, true, 0};
  const WorldSnapshot a(w, one), b(w, three), c(w, all);
  ASSERT_TRUE(a.has_neighbours());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a.nn_x()[k], b.nn_x()[k]) << k;
    ASSERT_EQ(a.nn_y()[k], b.nn_y()[k]) << k;
    ASSERT_EQ(a.nn_z()[k], c.nn_z()[k]) << k;
  }
  SnapshotOptions bad;
  bad.threads = -1;
  EXPECT_THROW(WorldSnapshot(w, bad), Error);
}

TEST(Snapshot, IdsAreUnique) {
  const SphereWorld w = test::random_world(10, 1);
  EXPECT_NE(make_snapshot(w)->id(), make_snapshot(w)->id());
}

}  // namespace
}  // namespace gmapp::world
