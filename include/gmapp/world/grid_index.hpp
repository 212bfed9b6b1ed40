// gmapp/world/grid_index.hpp — a uniform cell list over a sphere world.
//
// Spheres are counting-sorted by cell (x fastest, then y, then z) and by x within a cell, into
// struct-of-arrays copies padded for SIMD. A row of cells along x is then sorted by x, and a query
// covers, per (y, z) row, one contiguous run trimmed to the query sphere's chord. Build is O(N_O + cells). Queries are exact: the runs contain
// every sphere whose centre lies within the query radius, and the caller applies its own exact test.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gmapp/core/vec3.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

class GridIndex {
 public:
  /// SIMD padding of the sorted arrays: size() rounded up to kPad, plus kPad more. Padding spheres
  /// sit at kFar with radius 0, so every heuristic ignores them.
  static constexpr std::size_t kPad = 16;
  static constexpr float kFar = 1e18f;

  GridIndex() = default;
  /// cell_size > 0 (m). The grid never holds more than max(8·N_O, 2^16) cells: a sparse world gets
  /// larger cells, which is slower but still exact.
  GridIndex(const SphereWorld& w, float cell_size);

  std::size_t size() const { return n_; }
  /// Length of the padded arrays (a multiple of kPad, >= size() + kPad).
  std::size_t padded_size() const { return x_.size(); }
  const float* x() const { return x_.data(); }
  const float* y() const { return y_.data(); }
  const float* z() const { return z_.data(); }
  const float* r() const { return r_.data(); }
  /// original_index()[k] = index in the source world of sorted sphere k.
  const std::vector<std::uint32_t>& original_index() const { return order_; }
  float max_radius() const { return r_max_; }

  float cell_size() const { return cell_; }
  Vec3<float> origin() const { return origin_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  int nz() const { return nz_; }
  /// cell_start()[c] .. cell_start()[c+1] are the sorted spheres of cell c (c = (iz·ny + iy)·nx + ix).
  const std::vector<std::uint32_t>& cell_start() const { return cell_start_; }

  /// Calls f(begin, end) for runs of sorted spheres covering every sphere whose centre is within
  /// `radius` of p (a superset; rows of cells entirely beyond `radius` are skipped).
  template <class F>
  void for_each_run(const Vec3<float>& p, float radius, F&& f) const {
    if (n_ == 0) return;
    // The margin covers float rounding of cell coordinates and of the callers' exact tests.
    const float rr = radius * (1.0f + 1e-5f) + 1e-3f * cell_ + margin_;
    int lo[3], hi[3];
    const float pc[3] = {p.x, p.y, p.z};
    const float oc[3] = {origin_.x, origin_.y, origin_.z};
    const int dims[3] = {nx_, ny_, nz_};
    for (int a = 0; a < 3; ++a) {
      const float l = (pc[a] - rr - oc[a]) / cell_;
      const float h = (pc[a] + rr - oc[a]) / cell_;
      if (!(h >= 0.0f) || !(l < static_cast<float>(dims[a]))) return;  // box misses the grid (or NaN)
      lo[a] = l <= 0.0f ? 0 : static_cast<int>(l);
      hi[a] = h >= static_cast<float>(dims[a] - 1) ? dims[a] - 1 : static_cast<int>(h);
    }
    const float rr2 = rr * rr;
    for (int iz = lo[2]; iz <= hi[2]; ++iz) {
      const float dz = axis_gap(p.z, origin_.z, iz, nz_);
      for (int iy = lo[1]; iy <= hi[1]; ++iy) {
        const float dy = axis_gap(p.y, origin_.y, iy, ny_);
        const float left = rr2 - (dy * dy + dz * dz);
        if (left < 0.0f) continue;
        // Only the cells of this row that the query sphere's chord reaches.
        const float half = std::sqrt(left);
        const float l = (p.x - half - origin_.x) / cell_, h = (p.x + half - origin_.x) / cell_;
        if (!(l < static_cast<float>(hi[0] + 1)) || !(h >= static_cast<float>(lo[0]))) continue;
        const int x0 = l <= static_cast<float>(lo[0]) ? lo[0] : static_cast<int>(l);
        const int x1 = h >= static_cast<float>(hi[0]) ? hi[0] : static_cast<int>(h);
        if (x0 > x1) continue;
        const std::size_t row = (static_cast<std::size_t>(iz) * ny_ + iy) * nx_;
        const std::uint32_t b = cell_start_[row + x0];
        const std::uint32_t e = cell_start_[row + x1 + 1];
        if (b < e) f(b, e);
      }
    }
  }

  /// Indices (in the source world) of all spheres whose surface is within `radius` of p:
  /// ‖c − p‖ − r <= radius. Sorted ascending. Exact.
  std::vector<std::uint32_t> query(const Vec3<float>& p, float radius) const;

 private:
  // Distance from coordinate v to the slab of cell i along one axis (0 inside). Cells at the grid
  // border extend to infinity (clamped spheres live there), so their gap is taken only inwards.
  float axis_gap(float v, float o, int i, int n) const {
    const float lo = o + static_cast<float>(i) * cell_;
    const float hi = lo + cell_;
    float g = 0.0f;
    if (i > 0 && v < lo) g = lo - v;
    if (i < n - 1 && v > hi) g = v - hi;
    return g;
  }

  std::size_t n_ = 0;
  std::vector<float> x_, y_, z_, r_;
  std::vector<std::uint32_t> order_, cell_start_;
  Vec3<float> origin_;
  float cell_ = 1.0f, r_max_ = 0.0f, margin_ = 0.0f;  // margin_: rounding allowance, m
  int nx_ = 0, ny_ = 0, nz_ = 0;
};

}  // namespace gmapp::world
