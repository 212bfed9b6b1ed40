// gmapp/world/snapshot.hpp — an immutable, prepared sphere world: what every backend reads.
//
// A snapshot holds the grid-sorted SoA spheres, the cell list and, per sphere, the offset to its
// nearest other sphere centre (the obstacle heuristics' p_nn − p_O, computed once per world, not per
// query). Planner and force engine hold it by shared_ptr<const WorldSnapshot>: a world update is a
// new snapshot, so a plan never mixes two worlds.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "gmapp/world/grid_index.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

struct SnapshotOptions {
  float cell_size = 0.14f;  ///< grid cell edge, m
  bool nearest_neighbours = true;  ///< compute p_nn − p_O (needed by obstacle, goal_obstacle)
  /// Threads for the nearest-neighbour search (1 = the caller's only, 0 = one a hardware thread);
  /// every count gives the same offsets.
  int threads = 1;
};

class WorldSnapshot {
 public:
  explicit WorldSnapshot(const SphereWorld& w, const SnapshotOptions& opt = {});

  const GridIndex& grid() const { return grid_; }
  std::size_t size() const { return grid_.size(); }
  bool has_neighbours() const { return has_nn_; }
  /// Nearest-neighbour offsets in sorted order, padded like the grid arrays (zero when none).
  const float* nn_x() const { return nn_x_.data(); }
  const float* nn_y() const { return nn_y_.data(); }
  const float* nn_z() const { return nn_z_.data(); }
  /// A number unique to this snapshot within the process (device mirrors key their uploads on it).
  std::uint64_t id() const { return id_; }

 private:
  GridIndex grid_;
  std::vector<float> nn_x_, nn_y_, nn_z_;
  bool has_nn_ = false;
  std::uint64_t id_ = 0;
};

/// A new snapshot id (WorldSnapshot and DeviceSnapshot draw from the same counter).
std::uint64_t new_snapshot_id();

using SnapshotPtr = std::shared_ptr<const WorldSnapshot>;
inline SnapshotPtr make_snapshot(const SphereWorld& w, const SnapshotOptions& opt = {}) {
  return std::make_shared<const WorldSnapshot>(w, opt);
}

}  // namespace gmapp::world
