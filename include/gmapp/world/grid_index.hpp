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
#include "gmapp/world/grid_view.hpp"
#include "gmapp/world/sphere_world.hpp"

namespace gmapp::world {

/// A grid's shape: origin (the spheres' lower corner), cell edge, cells per axis, rounding margin.
struct GridShape {
  float ox = 0, oy = 0, oz = 0, cell = 1.0f, margin = 0.0f;
  int nx = 1, ny = 1, nz = 1;
};
/// The most cells a grid over n spheres has: max(8·n, 2^16).
inline std::size_t grid_max_cells(std::size_t n) { return std::max<std::size_t>(8 * n, 65536); }
/// The shape of the grid over centres within [lo, hi] (n >= 1 spheres) for a requested cell edge:
/// the cell grows by 1.25× until the grid has at most grid_max_cells(n) cells. GridIndex and the
/// device-built snapshot both call this.
GridShape grid_shape(const float lo[3], const float hi[3], std::size_t n, float cell_size);
/// A grid of that shape over the cell list cell_start (host or device pointer).
inline GridView grid_view(const GridShape& s, const std::uint32_t* cell_start) {
  GridView g;
  g.ox = s.ox;
  g.oy = s.oy;
  g.oz = s.oz;
  g.cell = s.cell;
  g.margin = s.margin;
  g.nx = s.nx;
  g.ny = s.ny;
  g.nz = s.nz;
  g.cell_start = cell_start;
  return g;
}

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
  /// Rows of cells with no sphere are skipped from a bit a row (a sparse world's query box crosses
  /// many: the same runs, without reading the cell list for them).
  template <class F>
  void for_each_run(const Vec3<float>& p, float radius, F&& f) const {
    if (n_ == 0) return;
    const GridView g = view();
    const GridQueryBox box = grid_query_box(g, p, radius);
    if (box.rows() == 0) return;
    const int ry = box.rows_y();
    for (int iz = box.lo[2]; iz <= box.hi[2]; ++iz)
      for (int iy = box.lo[1]; iy <= box.hi[1]; ++iy) {
        const std::size_t r = static_cast<std::size_t>(iz) * static_cast<std::size_t>(ny_) + static_cast<std::size_t>(iy);
        if (!((row_bits_[r >> 6] >> (r & 63u)) & 1u)) continue;
        std::uint32_t b, e;
        grid_row_run(g, box, p, (iz - box.lo[2]) * ry + (iy - box.lo[1]), &b, &e);
        if (b < e) f(b, e);
      }
  }

  /// The grid's shape (origin, cell, cells per axis, margin).
  GridShape shape() const {
    GridShape g;
    g.ox = origin_.x;
    g.oy = origin_.y;
    g.oz = origin_.z;
    g.cell = cell_;
    g.margin = margin_;
    g.nx = nx_;
    g.ny = ny_;
    g.nz = nz_;
    return g;
  }
  /// The cell list as plain numbers (pointers into this index).
  GridView view() const { return grid_view(shape(), cell_start_.data()); }
  /// Rounding allowance of the run enumeration, m.
  float margin() const { return margin_; }

  /// Indices (in the source world) of all spheres whose surface is within `radius` of p:
  /// ‖c − p‖ − r <= radius. Sorted ascending. Exact.
  std::vector<std::uint32_t> query(const Vec3<float>& p, float radius) const;

 private:
  std::size_t n_ = 0;
  std::vector<float> x_, y_, z_, r_;
  std::vector<std::uint32_t> order_, cell_start_;
  std::vector<std::uint64_t> row_bits_;  ///< bit iz·ny + iy: the row of cells holds a sphere
  Vec3<float> origin_;
  float cell_ = 1.0f, r_max_ = 0.0f, margin_ = 0.0f;  // margin_: rounding allowance, m
  int nx_ = 0, ny_ = 0, nz_ = 0;
};

}  // namespace gmapp::world
