// gmapp/perception/pipeline.hpp — sensor clouds to the sphere world (paper: "Perception Pipeline").
//
//   transform (extrinsics) → merge → crop to the workspace box → self-filter (robot spheres + margin)
//   → voxelize at 2·r_O (index floor(p / voxel) in the base frame) → filter voxels (minimum points;
//   temporal persistence) → voxel centres → SphereWorld
//
// Invalid points (NaN, ±inf; depth 0 is already NaN after back-projection) are dropped and counted.
// Conventions and formulas: docs/perception.md.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/perception/io.hpp"
#include "gmapp/perception/point_cloud.hpp"
#include "gmapp/world/device_snapshot.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::perception {

/// Where the pipeline runs. Both give the same counts and the same spheres, bit for bit.
enum class PipelineDevice {
  cpu,
  cuda,  ///< the CUDA pipeline (cuda/perception.cu): needs a build with GMAPP_WITH_CUDA and a GPU
};

struct PipelineSettings {
  float voxel = 0.04f;  ///< voxel edge = 2·r_O, m; the spheres get radius voxel/2
  std::array<float, 6> crop{-1e30f, -1e30f, -1e30f,
                            1e30f,  1e30f,  1e30f};  ///< xmin, ymin, zmin, xmax, ymax, zmax (base frame, inclusive)
  int min_points = 1;  ///< a voxel needs at least this many points in the frame
  int persistence =
      1;  ///< ... and to have been occupied in each of the last this-many frames, this one included (1 = this frame only; at most 1000)
  float self_margin = 0.02f;  ///< self-filter margin added to each robot sphere's radius, m
  PipelineDevice device = PipelineDevice::cpu;
  /// CPU threads (the caller's included) for the per-point stages and the radix sort: 1 (default),
  /// up to 256, or 0 for one a hardware thread. Any number gives the same result.
  int threads = 1;
  /// CUDA pipeline only: also build the planner's world on the device (PipelineResult::device_world:
  /// grid index and neighbour offsets made there from the spheres, which never leave the GPU).
  bool device_world = false;
  /// With device_world: also copy the spheres back into PipelineResult::world (false: the host
  /// world stays empty and only the counts come back).
  bool host_world = true;
  /// The device world's grid cell edge, m (as world::SnapshotOptions::cell_size).
  float device_cell = 0.14f;
};
/// Throws gmapp::Error naming the field and the problem.
void validate(const PipelineSettings& s);

/// Counts at every stage of one run. points_in = invalid + cropped + self_filtered + the points
/// that were voxelized; voxels = below_min_points + not_persistent + spheres.
struct PipelineCounts {
  std::uint64_t points_in = 0;  ///< all points of all clouds
  std::uint64_t invalid = 0;  ///< non-finite after the transform (NaN, ±inf)
  std::uint64_t cropped = 0;  ///< outside the crop box (or beyond the voxel index range ±2^20)
  std::uint64_t self_filtered = 0;  ///< inside a robot sphere grown by the margin
  std::uint64_t voxels = 0;  ///< distinct occupied voxels before the voxel filters
  std::uint64_t below_min_points = 0;  ///< voxels with fewer than min_points points
  std::uint64_t not_persistent = 0;  ///< voxels (with enough points) not occupied in all of the last `persistence` frames
  std::uint64_t spheres = 0;  ///< spheres in the world
};
/// Wall time of each stage, ms (steady_clock). transform includes the back-projection of depth
/// frames, the merge and the invalid-point drop; filter is min_points and persistence; total is the
/// whole run. On the CUDA pipeline (CUDA events) transform is the upload and the one kernel that
/// also crops and self-filters (crop and self_filter are then 0), and spheres includes the copy of
/// the result to the host.
struct PipelineTimings {
  double transform = 0, crop = 0, self_filter = 0, voxelize = 0, filter = 0, spheres = 0, total = 0;
  double device_world = 0;  ///< building the device world (device_world on), within total
};

struct PipelineResult {
  world::SphereWorld world;
  /// With PipelineSettings::device_world: the world in GPU memory, ready for Planner::set_world.
  /// Refilled in place by the next run when nobody else holds it (no allocation once warm).
  world::DeviceSnapshotPtr device_world;
  PipelineCounts counts;
  PipelineTimings timings;
};

/// A cloud, or a depth image with its intrinsics, and the pose of its sensor in the robot base frame.
/// Exactly one of cloud and depth is set. The frame shares the cloud or image (no copy): it stays
/// valid as long as a frame holds it. A depth frame is back-projected inside the pipeline (on the
/// device for the CUDA pipeline, which then uploads 2 bytes a pixel instead of 12).
struct SensorFrame {
  SensorFrame() = default;
  SensorFrame(std::shared_ptr<const PointCloud> c, const Motorf& e, double t = 0.0)
      : cloud(std::move(c)), extrinsics(e), stamp(t) {}
  SensorFrame(std::shared_ptr<const DepthImage> d, const Intrinsics& k, float scale, const Motorf& e, double t = 0.0)
      : extrinsics(e), stamp(t), depth(std::move(d)), intrinsics(k), depth_scale(scale) {}

  std::shared_ptr<const PointCloud> cloud;
  Motorf extrinsics;
  double stamp = 0.0;  ///< s
  std::shared_ptr<const DepthImage> depth;
  Intrinsics intrinsics;  ///< depth frames: pinhole intrinsics
  float depth_scale = 0.0f;  ///< depth frames: metres per raw unit (> 0)
};

namespace detail {
struct PipelineAccess;
}

/// Voxel index (floor(p / voxel), computed in float) packed into 64 bits: 21 bits per axis, biased
/// by 2^20, x highest, so the key order is the lexicographic (ix, iy, iz) order. Indices must lie
/// in [−2^20, 2^20).
constexpr int kVoxelKeyBits = 21;
constexpr std::int32_t kVoxelIndexBias = 1 << 20;
inline std::uint64_t voxel_key(std::int32_t ix, std::int32_t iy, std::int32_t iz) {
  const auto u = [](std::int32_t i) { return static_cast<std::uint64_t>(i + kVoxelIndexBias); };
  return (u(ix) << (2 * kVoxelKeyBits)) | (u(iy) << kVoxelKeyBits) | u(iz);
}
inline std::array<std::int32_t, 3> voxel_index(std::uint64_t key) {
  const std::uint64_t m = (std::uint64_t{1} << kVoxelKeyBits) - 1;
  return {static_cast<std::int32_t>((key >> (2 * kVoxelKeyBits)) & m) - kVoxelIndexBias,
          static_cast<std::int32_t>((key >> kVoxelKeyBits) & m) - kVoxelIndexBias,
          static_cast<std::int32_t>(key & m) - kVoxelIndexBias};
}

class Pipeline {
 public:
  /// Throws gmapp::Error on invalid settings (validate()), and for device cuda where this build has
  /// no CUDA or no GPU is usable.
  explicit Pipeline(const PipelineSettings& s = {});
  ~Pipeline();
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;
  /// The robot's collision spheres (x, y, z, r in the base frame) for the self-filter; empty = none.
  void set_robot_spheres(world::SphereWorld spheres);
  /// One fused frame: all sensors' clouds through every stage. The world's spheres are sorted by
  /// voxel key. Throws gmapp::Error on a frame with neither or both of cloud and depth, bad
  /// intrinsics or depth scale, or extrinsics that are not a finite unit motor.
  PipelineResult run(const std::vector<SensorFrame>& frames);
  /// The same into `out`, reusing the memory of out.world: a caller that passes the same result
  /// every frame allocates nothing once warm.
  void run(const std::vector<SensorFrame>& frames, PipelineResult& out);
  /// The keys of the spheres of the last run (sorted), one per sphere.
  const std::vector<std::uint64_t>& last_keys() const;
  /// Forgets the persistence history.
  void reset();
  const PipelineSettings& settings() const;

 private:
  friend struct detail::PipelineAccess;
  struct Impl;  ///< src/perception/pipeline_impl.hpp
  std::unique_ptr<Impl> impl_;
};

/// The latest frame per sensor; a fused set is emitted only from frames within `tolerance` seconds
/// of each other, and frames older than `timeout` (relative to the newest stamp pushed so far, of
/// any sensor) are dropped and counted: stored ones when a newer frame arrives, and new ones on
/// arrival.
///
/// A frame that arrives older than the last frame of its sensor (stored, fused or timed out) is
/// out of order: dropped and counted. One that replaces a stored, not yet fused frame is counted in
/// replaced().
class FrameSync {
 public:
  /// Throws gmapp::Error unless sensors >= 1, tolerance >= 0 and timeout > 0 (not NaN).
  FrameSync(int sensors, double tolerance, double timeout);
  /// Stores (replaces) sensor i's latest frame: a copy of the cloud, the cloud itself (moved), or a
  /// share of it (no copy). Throws on a bad index, a non-finite stamp or a null cloud.
  void push(int sensor, const PointCloud& cloud, const Motorf& extrinsics, double stamp);
  void push(int sensor, PointCloud&& cloud, const Motorf& extrinsics, double stamp);
  void push(int sensor, std::shared_ptr<const PointCloud> cloud, const Motorf& extrinsics, double stamp);
  /// True and the fused set (sensor order) when every sensor has a frame and all lie within the
  /// tolerance; the frames are then consumed. `out` shares the clouds: they stay valid as long as
  /// it holds them, whatever is pushed later.
  bool pop(std::vector<SensorFrame>& out);
  std::uint64_t dropped() const { return dropped_; }
  std::uint64_t replaced() const { return replaced_; }
  int sensors() const { return static_cast<int>(slots_.size()); }

 private:
  struct Slot {
    std::shared_ptr<const PointCloud> cloud;  ///< null: no frame
    Motorf extrinsics;
    double stamp = -std::numeric_limits<double>::infinity();  ///< the sensor's last frame, kept after a pop
  };
  std::vector<Slot> slots_;
  void check(int sensor, double stamp) const;
  void store(int sensor, std::shared_ptr<const PointCloud> cloud, const Motorf& extrinsics, double stamp);
  double tolerance_, timeout_;
  double newest_;  ///< the newest stamp pushed so far
  std::uint64_t dropped_ = 0, replaced_ = 0;
};

}  // namespace gmapp::perception
