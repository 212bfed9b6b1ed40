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
  float cell = 1.0f;             ///< cell edge, m
  float margin = 0.0f;           ///< rounding allowance, m
  int nx = 0, ny = 0, nz = 0;
  const std::uint32_t* cell_start = nullptr;  ///< nx·ny·nz + 1 entries
};

/// The rows of cells (along x) a query of radius `radius` around p may reach.
struct GridQueryBox {
  int lo[3] = {0, 0, 0}, hi[3] = {-1, -1, -1};  ///< inclusive cell ranges per axis; empty when hi < lo
  float rr2 = 0.0f;                              ///< squared padded radius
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
  const std::uint32_t rowc = (static_cast<std::uint32_t>(iz) * static_cast<std::uint32_t>(g.ny) + static_cast<std::uint32_t>(iy)) *
                             static_cast<std::uint32_t>(g.nx);
  *b = g.cell_start[rowc + static_cast<std::uint32_t>(x0)];
  *e = g.cell_start[rowc + static_cast<std::uint32_t>(x1) + 1];
}

}  // namespace gmapp::world
