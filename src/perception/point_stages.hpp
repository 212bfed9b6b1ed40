// The CPU pipeline's per-point stages (docs/perception.md, "Stages" and "Threads"): back-projection,
// transform and merge, the invalid drop, the crop box, the self-filter and the voxel indices. With
// T threads the points are split into T segments, one a thread, each compacted in place by every
// stage up to the voxel indices; the segments are then closed up in order, so the result is the
// one-thread result. Private to the library.
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "gmapp/perception/pipeline.hpp"
#include "parallel.hpp"
#include "stages.hpp"
#include "voxelize.hpp"

namespace gmapp::perception::detail {

inline stages::Camera camera_of(const SensorFrame& fr) {
  return {fr.intrinsics.fx, fr.intrinsics.fy, fr.intrinsics.cx, fr.intrinsics.cy, fr.depth_scale};
}

class PointStages {
 public:
  /// Back-projects the depth frames, transforms every point into the base frame and merges them
  /// (total = all points of all frames, checked), dropping the non-finite ones; returns how many
  /// were dropped.
  std::uint64_t transform(const std::vector<SensorFrame>& frames, std::size_t total, const Threads& th) {
    total_ = total;
    seg_.assign(static_cast<std::size_t>(th.count), Segment{});
    if (px_.size() < total) {
      px_.resize(total);
      py_.resize(total);
      pz_.resize(total);
    }
    std::vector<std::size_t> frame_start(frames.size() + 1, 0);
    std::vector<stages::Transform> tfs(frames.size());
    for (std::size_t f = 0; f < frames.size(); ++f) {
      frame_start[f + 1] = frame_start[f] + (frames[f].cloud ? frames[f].cloud->size() : frames[f].depth->data.size());
      tfs[f] = stages::make_transform(frames[f].extrinsics);
    }
    const int T = th.count;
    th.each([&](int t) {
      Segment& g = seg_[static_cast<std::size_t>(t)];
      const std::size_t a = total * t / T, b = total * (t + 1) / T;  // global point range of this thread
      g.begin = a;
      std::size_t n = a;
      for (std::size_t f = 0; f < frames.size(); ++f) {
        const std::size_t f0 = std::max(a, frame_start[f]), f1 = std::min(b, frame_start[f + 1]);
        if (f0 >= f1) continue;
        const std::size_t i0 = f0 - frame_start[f], i1 = f1 - frame_start[f];
        if (frames[f].cloud)
          n = transform_cloud(*frames[f].cloud, tfs[f], i0, i1, n);
        else
          n = transform_depth(frames[f], tfs[f], i0, i1, n);
      }
      g.len = n - a;
    });
    return total - size();
  }

  /// Keeps, in every segment, the points where keep(x, y, z) holds (in order, in place); returns
  /// how many were dropped.
  template <class Keep>
  std::uint64_t keep_if(Keep keep, const Threads& th) {
    th.each([&](int t) {
      Segment& g = seg_[static_cast<std::size_t>(t)];
      float* ox = px_.data() + g.begin;
      float* oy = py_.data() + g.begin;
      float* oz = pz_.data() + g.begin;
      std::size_t k = 0;
      for (std::size_t i = 0; i < g.len; ++i) {
        const float x = ox[i], y = oy[i], z = oz[i];
        ox[k] = x;
        oy[k] = y;
        oz[k] = z;
        k += static_cast<std::size_t>(keep(x, y, z));
      }
      g.dropped = g.len - k;
      g.len = k;
    });
    return take_dropped();
  }

  /// floor(p / voxel) of every point, the points beyond the key's index range dropped (their
  /// number into out_of_range: they count as cropped), the segments closed up in order.
  VoxelIndices voxel_indices(float voxel, const Threads& th, std::uint64_t& out_of_range) {
    if (ix_.size() < total_) {
      ix_.resize(total_);
      iy_.resize(total_);
      iz_.resize(total_);
    }
    th.each([&](int t) { index_segment(seg_[static_cast<std::size_t>(t)], voxel); });
    out_of_range = take_dropped();
    // Close the segments up, in order.
    std::size_t off = seg_[0].len;
    for (std::size_t t = 1; t < seg_.size(); ++t) {
      const Segment& g = seg_[t];
      if (g.len && g.begin != off) {
        std::memmove(ix_.data() + off, ix_.data() + g.begin, g.len * sizeof(std::int32_t));
        std::memmove(iy_.data() + off, iy_.data() + g.begin, g.len * sizeof(std::int32_t));
        std::memmove(iz_.data() + off, iz_.data() + g.begin, g.len * sizeof(std::int32_t));
      }
      off += g.len;
    }
    VoxelIndices in;
    in.ix = ix_.data();
    in.iy = iy_.data();
    in.iz = iz_.data();
    in.n = off;
    in.lo = {kVoxelIndexBias, kVoxelIndexBias, kVoxelIndexBias};
    in.hi = {-kVoxelIndexBias, -kVoxelIndexBias, -kVoxelIndexBias};
    for (const Segment& g : seg_)
      for (int a = 0; a < 3; ++a) {
        in.lo[a] = std::min(in.lo[a], g.lo[a]);
        in.hi[a] = std::max(in.hi[a], g.hi[a]);
      }
    return in;
  }

 private:
  struct Segment {
    std::size_t begin = 0, len = 0;
    std::uint64_t dropped = 0;
    std::int32_t lo[3] = {kVoxelIndexBias, kVoxelIndexBias, kVoxelIndexBias};
    std::int32_t hi[3] = {-kVoxelIndexBias, -kVoxelIndexBias, -kVoxelIndexBias};
  };

  std::size_t size() const {
    std::size_t n = 0;
    for (const Segment& g : seg_) n += g.len;
    return n;
  }
  std::uint64_t take_dropped() {
    std::uint64_t n = 0;
    for (Segment& g : seg_) {
      n += g.dropped;
      g.dropped = 0;
    }
    return n;
  }

  // Points i0..i1 of a cloud, written from n on; returns the new end.
  std::size_t transform_cloud(const PointCloud& c, const stages::Transform& tf, std::size_t i0, std::size_t i1, std::size_t n) {
    float* ox = px_.data();
    float* oy = py_.data();
    float* oz = pz_.data();
    const float* xs = c.x.data();
    const float* ys = c.y.data();
    const float* zs = c.z.data();
    for (std::size_t i = i0; i < i1; ++i) {
      float X, Y, Z;
      stages::apply(tf, xs[i], ys[i], zs[i], X, Y, Z);
      ox[n] = X;
      oy[n] = Y;
      oz[n] = Z;
      n += static_cast<std::size_t>(stages::finite3(X, Y, Z));
    }
    return n;
  }

  // Pixels i0..i1 of a depth frame (raw 0: no measurement, invalid), likewise.
  std::size_t transform_depth(const SensorFrame& fr, const stages::Transform& tf, std::size_t i0, std::size_t i1, std::size_t n) {
    float* ox = px_.data();
    float* oy = py_.data();
    float* oz = pz_.data();
    const DepthImage& d = *fr.depth;
    const stages::Camera cam = camera_of(fr);
    const std::uint16_t* raw = d.data.data();
    auto u = static_cast<std::uint32_t>(i0 % d.width), v = static_cast<std::uint32_t>(i0 / d.width);
    for (std::size_t i = i0; i < i1; ++i) {
      const std::uint16_t r = raw[i];
      if (r != 0) {
        float x, y, z, X, Y, Z;
        stages::back_project(cam, r, u, v, x, y, z);
        stages::apply(tf, x, y, z, X, Y, Z);
        ox[n] = X;
        oy[n] = Y;
        oz[n] = Z;
        n += static_cast<std::size_t>(stages::finite3(X, Y, Z));
      }
      if (++u == d.width) {
        u = 0;
        ++v;
      }
    }
    return n;
  }

  // floor(p / voxel), branchless so that it vectorises (stages::voxel_floor); points beyond the
  // key's index range (rare) are dropped; then the segment's index box.
  void index_segment(Segment& g, float vox) {
    const float* ox = px_.data() + g.begin;
    const float* oy = py_.data() + g.begin;
    const float* oz = pz_.data() + g.begin;
    std::int32_t* ix = ix_.data() + g.begin;
    std::int32_t* iy = iy_.data() + g.begin;
    std::int32_t* iz = iz_.data() + g.begin;
    const auto in_range = [](std::int32_t i) { return stages::index_in_range(i); };
    int bad = 0;
    for (std::size_t i = 0; i < g.len; ++i) {
      const std::int32_t a = stages::voxel_floor(ox[i] / vox), b = stages::voxel_floor(oy[i] / vox),
                         cc = stages::voxel_floor(oz[i] / vox);
      ix[i] = a;
      iy[i] = b;
      iz[i] = cc;
      bad |= !(in_range(a) & in_range(b) & in_range(cc));
    }
    if (bad) {
      std::size_t k = 0;
      for (std::size_t i = 0; i < g.len; ++i) {
        if (!(in_range(ix[i]) & in_range(iy[i]) & in_range(iz[i]))) continue;
        ix[k] = ix[i];
        iy[k] = iy[i];
        iz[k] = iz[i];
        ++k;
      }
      g.dropped = g.len - k;
      g.len = k;
    }
    std::int32_t* idx[3] = {ix, iy, iz};
    for (int a = 0; a < 3; ++a) {
      std::int32_t l = g.lo[a], h = g.hi[a];
      const std::int32_t* q = idx[a];
      for (std::size_t i = 0; i < g.len; ++i) {
        l = std::min(l, q[i]);
        h = std::max(h, q[i]);
      }
      g.lo[a] = l;
      g.hi[a] = h;
    }
  }

  std::size_t total_ = 0;
  std::vector<Segment> seg_;
  std::vector<float> px_, py_, pz_;  ///< base-frame points, segment by segment
  std::vector<std::int32_t> ix_, iy_, iz_;  ///< their voxel indices (closed up)
};

}  // namespace gmapp::perception::detail
