// The self-filter's uniform grid over the robot's spheres grown by the margin: 5 cm cells (coarser
// where the box would need more than 2^18), each listing the spheres that can reach it (CSR). The
// CPU loops and the CUDA pipeline look points up through stages::SelfGrid. Private to the library.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "gmapp/world/sphere_world.hpp"
#include "stages.hpp"

namespace gmapp::perception::detail {

class SelfFilterGrid {
 public:
  /// No robot spheres: the self-filter removes nothing.
  bool empty() const { return r2_.empty(); }
  std::size_t cells() const { return start_.size() - 1; }
  std::size_t ids() const { return ids_.size(); }
  std::size_t spheres() const { return r2_.size(); }

  /// The grid over `robot`'s spheres, each grown by `margin`.
  void build(const world::SphereWorld& robot, float margin) {
    start_.clear();
    ids_.clear();
    sx_ = robot.x();
    sy_ = robot.y();
    sz_ = robot.z();
    r2_.clear();
    if (robot.empty()) return;
    std::array<float, 3> lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                            std::numeric_limits<float>::max()};
    std::array<float, 3> hi{-lo[0], -lo[1], -lo[2]};
    for (std::size_t i = 0; i < robot.size(); ++i) {
      const float R = robot.radius(i) + margin;
      r2_.push_back(R * R);
      const float c[3] = {robot.x()[i], robot.y()[i], robot.z()[i]};
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], c[a] - R);
        hi[a] = std::max(hi[a], c[a] + R);
      }
    }
    lo_ = lo;
    hi_ = hi;
    // 5 cm cells, coarser when the box would need more than 2^18 of them.
    float cell = 0.05f;
    auto cells = [&](float c) {
      double n = 1;
      for (int a = 0; a < 3; ++a) n *= std::floor((hi[a] - lo[a]) / c) + 1;
      return n;
    };
    while (cells(cell) > double(1 << 18)) cell *= 2;
    cell_ = cell;
    for (int a = 0; a < 3; ++a) dims_[a] = static_cast<std::int32_t>(std::floor((hi[a] - lo[a]) / cell)) + 1;
    fill_cells(robot, margin);
  }

  /// The grid as the per-point lookup (stages::inside_robot) reads it; host pointers into this.
  stages::SelfGrid view() const {
    stages::SelfGrid g{};
    g.lx = lo_[0];
    g.ly = lo_[1];
    g.lz = lo_[2];
    g.hx = hi_[0];
    g.hy = hi_[1];
    g.hz = hi_[2];
    g.inv = 1.0f / cell_;
    g.mx = dims_[0] - 1;
    g.my = dims_[1] - 1;
    g.mz = dims_[2] - 1;
    g.ny = dims_[1];
    g.nz = dims_[2];
    g.start = start_.data();
    g.ids = ids_.data();
    g.sx = sx_.data();
    g.sy = sy_.data();
    g.sz = sz_.data();
    g.r2 = r2_.data();
    return g;
  }

 private:
  // Two passes over every sphere's cell range: count per cell, then list the sphere ids.
  void fill_cells(const world::SphereWorld& robot, float margin) {
    const std::size_t ncell = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
    auto range = [&](float c, float R, int a) {
      const auto clampi = [&](float v) {
        return std::clamp(static_cast<std::int32_t>(std::floor((v - lo_[a]) / cell_)), 0, dims_[a] - 1);
      };
      return std::pair<std::int32_t, std::int32_t>(clampi(c - R), clampi(c + R));
    };
    std::vector<std::uint32_t> cnt(ncell + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t i = 0; i < robot.size(); ++i) {
        const float R = robot.radius(i) + margin;
        const auto rx = range(sx_[i], R, 0), ry = range(sy_[i], R, 1), rz = range(sz_[i], R, 2);
        for (std::int32_t cx = rx.first; cx <= rx.second; ++cx)
          for (std::int32_t cy = ry.first; cy <= ry.second; ++cy)
            for (std::int32_t cz = rz.first; cz <= rz.second; ++cz) {
              const std::size_t c = (static_cast<std::size_t>(cx) * dims_[1] + cy) * dims_[2] + cz;
              if (pass == 0)
                ++cnt[c + 1];
              else
                ids_[cnt[c]++] = static_cast<std::uint32_t>(i);
            }
      }
      if (pass == 0) {
        for (std::size_t c = 0; c < ncell; ++c) cnt[c + 1] += cnt[c];
        start_ = cnt;  // start of cell c = start_[c], end = start_[c + 1]
        ids_.resize(cnt[ncell]);
      }
    }
  }

  std::array<float, 3> lo_{}, hi_{};
  float cell_ = 0;
  std::array<std::int32_t, 3> dims_{};
  std::vector<std::uint32_t> start_, ids_;
  std::vector<float> sx_, sy_, sz_, r2_;  ///< centres and (r + margin)²
};

}  // namespace gmapp::perception::detail
