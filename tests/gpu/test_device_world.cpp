// The world built on the GPU (world::make_device_snapshot, the perception pipeline's device_world)
// against the host WorldSnapshot of the same spheres, and the planner reading it (label gpu).
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <string>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/exec/policy.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/world/device_snapshot.hpp"
#include "gpu/device_world_check.hpp"
#include "support.hpp"

namespace gmapp::world {
namespace {

#define GMAPP_NEED_GPU() \
  if (!exec::cuda_available()) GTEST_SKIP() << "no CUDA device: " << exec::cuda_unavailable_reason()

// Voxel centres of a box's surface: a lattice where every sphere has several nearest neighbours at
// the same distance (the tie rule decides), as the perception pipeline makes them.
SphereWorld lattice(int nx, int ny, int nz, float v) {
  SphereWorld w;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1)
          w.add((static_cast<float>(i) + 0.5f) * v - 0.7f, (static_cast<float>(j) + 0.5f) * v + 0.1f,
                (static_cast<float>(k) + 0.5f) * v, 0.5f * v);
  return w;
}

TEST(DeviceSnapshot, EqualsTheHostSnapshotBitForBit) {
  GMAPP_NEED_GPU();
  std::vector<std::pair<std::string, SphereWorld>> worlds;
  worlds.push_back({"empty", SphereWorld{}});
  SphereWorld one;
  one.add(0.3f, -0.2f, 1.0f, 0.05f);
  worlds.push_back({"one sphere", one});
  SphereWorld two = one;
  two.add(-0.0f, 0.0f, 0.0f, 0.02f);  // -0: the host's sort compares floats
  two.add(0.0f, 0.0f, 0.0f, 0.02f);  // a duplicate centre
  worlds.push_back({"duplicates and -0", two});
  SphereWorld zeros;  // +0 before -0: the lower corner is -0 or +0 depending on the order
  zeros.add(0.0f, 0.0f, 0.0f, 0.02f);
  zeros.add(-0.0f, -0.0f, -0.0f, 0.02f);
  zeros.add(0.1f, 0.2f, 0.3f, 0.02f);
  worlds.push_back({"+0 then -0", zeros});
  for (std::size_t n : {33u, 1000u, 100003u})
    worlds.push_back({"random " + std::to_string(n), test::random_world(n, static_cast<std::uint32_t>(n) + 3)});
  worlds.push_back({"lattice", lattice(60, 40, 30, 0.02f)});
  SphereWorld sparse = test::random_world(500, 9, 0.5f);
  sparse.add(80.0f, -40.0f, 3.0f, 0.02f);  // far away: the grid's cells grow
  worlds.push_back({"sparse", sparse});
  for (const auto& [name, w] : worlds) {
    for (bool nn : {true, false}) {
      SnapshotOptions opt;
      opt.nearest_neighbours = nn;
      const SnapshotPtr host = make_snapshot(w, opt);
      const DeviceSnapshotPtr dev = make_device_snapshot(w, opt);
      EXPECT_EQ(dev->size(), w.size());
      EXPECT_EQ(dev->has_neighbours(), nn);
      EXPECT_NE(dev->id(), host->id());
      test::expect_same_snapshot(dev->download(), *host, name + (nn ? "" : ", no neighbours"));
    }
  }
}

// The planner over a world built on the device plans what it plans over the host's snapshot of
// the same spheres, bit for bit, and back. `steps`: 200 (the planner's default) or a few, the
// variant compute-sanitizer's racecheck can finish (the snapshot's build and the rollouts' reads
// of it are the same; only the number of steps differs).
void expect_device_world_plans_as_host(int steps) {
  for (const char* name : {"trap", "complex"}) {
    const eval::Scene scene = eval::builtin_scene(name);
    const SphereWorld w = eval::sample_scene(scene, 0.0f);
    planner::PlannerSettings ps;
    ps.steps = steps;
    planner::Planner gpu(planner::multi_ensemble(), ps, exec::cuda);
    planner::AgentState s;
    s.pose = scene.start;
    gpu.set_world(make_snapshot(w));
    const planner::PlanResult a = gpu.plan(s, scene.goal);
    gpu.set_world(make_device_snapshot(w));
    const planner::PlanResult b = gpu.plan(s, scene.goal);
    ASSERT_EQ(a.rollouts.poses.size(), b.rollouts.poses.size());
    EXPECT_EQ(std::memcmp(a.rollouts.poses.data(), b.rollouts.poses.data(), a.rollouts.poses.size() * sizeof(Motorf)), 0) << name;
    EXPECT_EQ(std::memcmp(a.rollouts.clearance.data(), b.rollouts.clearance.data(), a.rollouts.clearance.size() * sizeof(float)),
              0)
        << name;
    EXPECT_EQ(a.best, b.best) << name;
    gpu.set_world(make_snapshot(w));  // and back to a host world
    const planner::PlanResult c = gpu.plan(s, scene.goal);
    EXPECT_EQ(std::memcmp(a.rollouts.poses.data(), c.rollouts.poses.data(), a.rollouts.poses.size() * sizeof(Motorf)), 0) << name;
  }
}

TEST(DeviceSnapshot, PlannerReadsItAsTheHostSnapshot) {
  GMAPP_NEED_GPU();
  expect_device_world_plans_as_host(200);
}

TEST(DeviceSnapshot, PlannerReadsItAsTheHostSnapshotInFewSteps) {
  GMAPP_NEED_GPU();
  expect_device_world_plans_as_host(4);
}

TEST(DeviceSnapshot, BadUseIsRejected) {
  GMAPP_NEED_GPU();
  SphereWorld w;
  w.add(0, 0, 0, 0.1f);
  SnapshotOptions bad;
  bad.cell_size = 0.0f;
  EXPECT_THROW(make_device_snapshot(w, bad), Error);
  const DeviceSnapshotPtr dev = make_device_snapshot(w);
  planner::PlannerSettings ps;
  planner::Planner cpu(planner::multi_ensemble(), ps, exec::cpu_grid);
  EXPECT_THROW(cpu.set_world(dev), Error);  // only the GPU rollouts read device memory
  planner::Planner gpu(planner::multi_ensemble(), ps, exec::cuda);
  EXPECT_THROW(gpu.set_world(DeviceSnapshotPtr{}), Error);
  EXPECT_THROW(gpu.plan(planner::AgentState{}, Motorf::from_translation({1, 0, 0})), Error);  // no world yet
  gpu.set_world(dev);
  EXPECT_NO_THROW(gpu.plan(planner::AgentState{}, Motorf::from_translation({1, 0, 0})));
}

}  // namespace
}  // namespace gmapp::world
