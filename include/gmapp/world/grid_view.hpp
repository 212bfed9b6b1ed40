// gmapp/world/grid_view.hpp — the cell list as plain numbers and pointers, and the one definition of
// which runs of sorted spheres a query covers. GridIndex (host) and the CUDA kernels (device) both
// enumerate runs through these functions, so the CPU grid path and the GPU grid kernels see exactly
// the same spheres.
#pragma once

#include <cstdint>

#include "gmapp/core/config.hpp"
#include "gmapp/core/scalar_ops.hpp"
#include "gmapp/core/vec3.hpp"

namespace gmapp::world {

/// A cell list: spheres sorted by cell (x fastest, then y, then z); cell_start[c] .. cell_start[c+1]
/// are the sorted spheres of cell c = (iz·ny + iy)·nx + ix. Border cells extend to infinity.
struct GridView {
  float ox = 0, oy = 0, oz = 0;  ///< origin, m
  float cell = 1.0f;  ///< cell edge, m
  float margin = 0.0f;  ///< rounding allowance, m
  int nx = 0, ny = 0, nz = 0;
  const std::uint32_t* cell_start = nullptr;  ///< nx·ny·nz + 1 entries
};

/// The rows of cells (along x) a query of radius `radius` around p may reach.
struct GridQueryBox {
  int lo[3] = {0, 0, 0}, hi[3] = {-1, -1, -1};  ///< inclusive cell ranges per axis; empty when hi < lo
  float rr2 = 0.0f;  ///< squared padded radius
  GMAPP_HD int rows_y() const { return hi[1] - lo[1] + 1; }
  GMAPP_HD int rows() const { return hi[0] < lo[0] ? 0 : (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1); }
};

/// Distance from coordinate v to the slab of cell i along one axis (0 inside). Cells at the grid
/// border extend to infinity (clamped spheres live there), so their gap is taken only inwards.
GMAPP_HD GMAPP_INLINE float grid_axis_gap(float v, float o, float cell, int i, int n) {
  const float lo = o + static_cast<float>(i) * cell;
  const float hi = lo + cell;
  float g = 0.0f;
  if (i > 0 && v < lo) g = lo - v;
  if (i < n - 1 && v > hi) g = v - hi;
  return g;
}

GMAPP_HD GMAPP_INLINE GridQueryBox grid_query_box(const GridView& g, const Vec3<float>& p, float radius) {
  GridQueryBox box;
  if (g.nx == 0) return box;
  // The margin covers float rounding of cell coordinates and of the callers' exact tests.
  const float rr = radius * (1.0f + 1e-5f) + 1e-3f * g.cell + g.margin;
  const float pc[3] = {p.x, p.y, p.z};
  const float oc[3] = {g.ox, g.oy, g.oz};
  const int dims[3] = {g.nx, g.ny, g.nz};
  for (int a = 0; a < 3; ++a) {
    const float l = (pc[a] - rr - oc[a]) / g.cell;
    const float h = (pc[a] + rr - oc[a]) / g.cell;
    if (!(h >= 0.0f) || !(l < static_cast<float>(dims[a]))) {  // box misses the grid (or NaN)
      GridQueryBox none;
      return none;
    }
    box.lo[a] = l <= 0.0f ? 0 : static_cast<int>(l);
    box.hi[a] = h >= static_cast<float>(dims[a] - 1) ? dims[a] - 1 : static_cast<int>(h);
  }
  box.rr2 = rr * rr;
  return box;
}

/// The run [*b, *e) of sorted spheres of row `row` (0 <= row < box.rows(), y fastest) that the
/// query sphere's chord reaches; *b == *e when it reaches none.
GMAPP_HD GMAPP_INLINE void grid_row_run(const GridView& g, const GridQueryBox& box, const Vec3<float>& p, int row,
                                        std::uint32_t* b, std::uint32_t* e) {
  *b = *e = 0;
  const int iy = box.lo[1] + row % box.rows_y();
  const int iz = box.lo[2] + row / box.rows_y();
  const float dz = grid_axis_gap(p.z, g.oz, g.cell, iz, g.nz);
  const float dy = grid_axis_gap(p.y, g.oy, g.cell, iy, g.ny);
  const float left = box.rr2 - (dy * dy + dz * dz);
  if (left < 0.0f) return;
  // Only the cells of this row that the query sphere's chord reaches.
  const float half = ops::sqrt(left);
  const float l = (p.x - half - g.ox) / g.cell, h = (p.x + half - g.ox) / g.cell;
  if (!(l < static_cast<float>(box.hi[0] + 1)) || !(h >= static_cast<float>(box.lo[0]))) return;
  const int x0 = l <= static_cast<float>(box.lo[0]) ? box.lo[0] : static_cast<int>(l);
  const int x1 = h >= static_cast<float>(box.hi[0]) ? box.hi[0] : static_cast<int>(h);
  if (x0 > x1) return;
  const std::uint32_t rowc =
      (static_cast<std::uint32_t>(iz) * static_cast<std::uint32_t>(g.ny) + static_cast<std::uint32_t>(iy)) *
      static_cast<std::uint32_t>(g.nx);
  *b = g.cell_start[rowc + static_cast<std::uint32_t>(x0)];
  *e = g.cell_start[rowc + static_cast<std::uint32_t>(x1) + 1];
}

/// The cell of coordinate v along one axis (clamped to the grid: border cells extend to infinity).
GMAPP_HD GMAPP_INLINE int grid_cell_of(float v, float o, float cell, int n) {
  const float f = (v - o) / cell;
  const int i = f <= 0.0f ? 0 : static_cast<int>(f);
  return i >= n ? n - 1 : i;
}

/// Nearest other sphere centre of sorted sphere k of a grid (pos(j) gives centre j as three
/// doubles), by growing shells of cells: a sphere in ring k+1 of the home cell is at least k·cell
/// away, so the search stops once the best distance is <= k·cell. Ties go to the lower sorted
/// index. Returns k when the grid holds no other sphere. Host (WorldSnapshot) and device (the
/// device-built snapshot) run this same search.
template <class Pos>
GMAPP_HD inline std::uint32_t grid_nearest_other(const GridView& g, const Pos& pos, std::uint32_t k) {
  const int dims[3] = {g.nx, g.ny, g.nz};
  const int max_ring = dims[0] > dims[1] ? (dims[0] > dims[2] ? dims[0] : dims[2]) : (dims[1] > dims[2] ? dims[1] : dims[2]);
  double pk[3];
  pos(k, pk);
  const int h[3] = {grid_cell_of(static_cast<float>(pk[0]), g.ox, g.cell, dims[0]),
                    grid_cell_of(static_cast<float>(pk[1]), g.oy, g.cell, dims[1]),
                    grid_cell_of(static_cast<float>(pk[2]), g.oz, g.cell, dims[2])};
  double best = __builtin_huge_val();
  std::uint32_t best_j = k;
  for (int ring = 0; ring <= max_ring; ++ring) {
    auto visit = [&](int ix, int iy, int iz) {
      const std::uint32_t c =
          (static_cast<std::uint32_t>(iz) * static_cast<std::uint32_t>(dims[1]) + static_cast<std::uint32_t>(iy)) *
              static_cast<std::uint32_t>(dims[0]) +
          static_cast<std::uint32_t>(ix);
      for (std::uint32_t j = g.cell_start[c]; j < g.cell_start[c + 1]; ++j) {
        if (j == k) continue;
        double pj[3];
        pos(j, pj);
        const double ddx = pj[0] - pk[0], ddy = pj[1] - pk[1], ddz = pj[2] - pk[2];
        const double d2 = ddx * ddx + ddy * ddy + ddz * ddz;
        if (d2 < best || (d2 == best && j < best_j)) {
          best = d2;
          best_j = j;
        }
      }
    };
    const int z0 = -ring > -h[2] ? -ring : -h[2], z1 = ring < dims[2] - 1 - h[2] ? ring : dims[2] - 1 - h[2];
    const int y0 = -ring > -h[1] ? -ring : -h[1], y1 = ring < dims[1] - 1 - h[1] ? ring : dims[1] - 1 - h[1];
    const int x0 = -ring > -h[0] ? -ring : -h[0], x1 = ring < dims[0] - 1 - h[0] ? ring : dims[0] - 1 - h[0];
    for (int dz = z0; dz <= z1; ++dz) {
      for (int dy = y0; dy <= y1; ++dy) {
        if (dz == ring || dz == -ring || dy == ring || dy == -ring) {
          for (int dx = x0; dx <= x1; ++dx) visit(h[0] + dx, h[1] + dy, h[2] + dz);
        } else {
          if (-ring >= x0) visit(h[0] - ring, h[1] + dy, h[2] + dz);
          if (ring <= x1 && ring != 0) visit(h[0] + ring, h[1] + dy, h[2] + dz);
        }
      }
    }
    const double reach = static_cast<double>(ring) * g.cell;
    if (best <= reach * reach) break;
  }
  return best_j;
}

}  // namespace gmapp::world
