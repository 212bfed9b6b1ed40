// gmapp/perception/pipeline.hpp — sensor clouds to the sphere world (paper: "Perception Pipeline").
//
//   transform (extrinsics) → merge → crop to the workspace box → self-filter (robot spheres + margin)
//   → voxelize at 2·r_O (index floor(p / voxel) in the base frame) → filter voxels (minimum points;
//   temporal persistence) → voxel centres → SphereWorld
//
// Invalid points (NaN, ±inf; depth 0 is already NaN after back-projection) are dropped and counted.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include "gmapp/perception/point_cloud.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::perception {

struct PipelineSettings {
  float voxel = 0.04f;  ///< voxel edge = 2·r_O, m; the spheres get radius voxel/2
  std::array<float, 6> crop{-1e30f, -1e30f, -1e30f, 1e30f, 1e30f, 1e30f};  ///< xmin, ymin, zmin, xmax, ymax, zmax (base frame)
  int min_points = 1;      ///< a voxel needs at least this many points in the frame
  int persistence = 1;     ///< ... and to have been occupied in this many of the last frames (1 = this frame only)
  float self_margin = 0.02f;  ///< self-filter margin added to each robot sphere's radius, m
};

/// Counts at every stage of one run.
struct PipelineCounts {
  std::uint64_t points_in = 0, invalid = 0, cropped = 0, self_filtered = 0, voxels = 0, spheres = 0;
};
/// Wall time of each stage, ms.
struct PipelineTimings {
  double transform = 0, crop = 0, self_filter = 0, voxelize = 0, filter = 0, spheres = 0, total = 0;
};

struct PipelineResult {
  world::SphereWorld world;
  PipelineCounts counts;
  PipelineTimings timings;
};

/// A cloud and the pose of its sensor in the robot base frame.
struct SensorFrame {
  const PointCloud* cloud = nullptr;
  Motorf extrinsics;
  double stamp = 0.0;  ///< s
};

class Pipeline {
 public:
  /// Throws gmapp::Error on invalid settings (voxel <= 0 or not finite, crop min > max, min_points < 1,
  /// persistence < 1).
  explicit Pipeline(const PipelineSettings& s = {});
  /// The robot's collision spheres (x, y, z, r in the base frame) for the self-filter; empty = none.
  void set_robot_spheres(world::SphereWorld spheres);
  /// One fused frame: all sensors' clouds through every stage.
  PipelineResult run(const std::vector<SensorFrame>& frames);
  const PipelineSettings& settings() const { return settings_; }

 private:
  PipelineSettings settings_;
  world::SphereWorld robot_;
  std::deque<std::vector<std::uint64_t>> history_;  ///< occupied voxel keys of the last frames (sorted)
};

/// The latest frame per sensor; a fused set is emitted only from frames within `tolerance` seconds
/// of each other, and frames older than `timeout` (relative to the newest) are dropped and counted.
class FrameSync {
 public:
  FrameSync(int sensors, double tolerance, double timeout);
  /// Stores (replaces) sensor i's latest frame. Throws on a bad index or a non-finite stamp.
  void push(int sensor, const PointCloud& cloud, const Motorf& extrinsics, double stamp);
  /// True and the fused set when every sensor has a frame and all lie within the tolerance; the
  /// frames are then consumed.
  bool pop(std::vector<SensorFrame>& out);
  std::uint64_t dropped() const { return dropped_; }

 private:
  struct Slot {
    bool valid = false;
    PointCloud cloud;
    Motorf extrinsics;
    double stamp = 0;
  };
  std::vector<Slot> slots_, taken_;
  double tolerance_, timeout_;
  std::uint64_t dropped_ = 0;
};

}  // namespace gmapp::perception
