// gmapp/world/device_snapshot.hpp — a world snapshot that lives in GPU memory.
//
// The same prepared world as WorldSnapshot (spheres counting-sorted by grid cell and by x within a
// cell, the cell list, nearest-neighbour offsets), built on the GPU from spheres already there —
// the CUDA perception pipeline's output (PipelineSettings::device_world) — so that a sensor frame
// reaches the planner's CUDA rollouts with no copy of the world through the host. Built by the
// same functions as the host snapshot (grid_shape, grid_cell_of, grid_nearest_other), so its arrays
// equal WorldSnapshot's bit for bit. Only exec::cuda planners read it (Planner::set_world).
//
//   auto dev = world::make_device_snapshot(w);   // or PipelineResult::device_world
//   planner.set_world(dev);
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "gmapp/world/grid_index.hpp"
#include "gmapp/world/snapshot.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

/// A device snapshot's arrays copied back to the host (tests, debugging), in sorted order.
struct DeviceSnapshotCopy {
  GridShape shape;
  float max_radius = 0.0f;
  std::vector<float> x, y, z, r;  ///< size() entries
  std::vector<float> nn_x, nn_y, nn_z;  ///< size() entries; zero without neighbours
  std::vector<std::uint32_t> cell_start;  ///< nx·ny·nz + 1 entries
  std::vector<std::uint32_t> original_index;  ///< sorted k -> index in the source spheres
};

namespace detail {
struct DeviceSnapshotAccess;  ///< the CUDA backend's way to the device buffers (cuda/common.cuh)
}  // namespace detail

class DeviceSnapshot {
 public:
  struct Impl;  ///< device buffers (cuda/); opaque to host code
  explicit DeviceSnapshot(std::unique_ptr<Impl> impl);
  ~DeviceSnapshot();
  DeviceSnapshot(const DeviceSnapshot&) = delete;
  DeviceSnapshot& operator=(const DeviceSnapshot&) = delete;

  std::size_t size() const;
  bool has_neighbours() const;
  /// Unique within the process, like WorldSnapshot::id() (a refilled snapshot gets a new one).
  std::uint64_t id() const;
  /// Copies every array back (synchronises with the build).
  DeviceSnapshotCopy download() const;

 private:
  friend struct detail::DeviceSnapshotAccess;
  std::unique_ptr<Impl> impl_;
};

using DeviceSnapshotPtr = std::shared_ptr<const DeviceSnapshot>;

/// Uploads w's spheres and builds the snapshot on the GPU. Throws gmapp::Error without a usable
/// GPU or in a build without CUDA.
DeviceSnapshotPtr make_device_snapshot(const SphereWorld& w, const SnapshotOptions& opt = {});

}  // namespace gmapp::world
