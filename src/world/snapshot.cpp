#include "gmapp/world/snapshot.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace gmapp::world {

namespace {
std::atomic<std::uint64_t> g_next_id{1};

// Nearest other centre of every sorted sphere by growing shells of cells. A sphere in ring k+1 of
// its home cell is at least k·cell away, so the search stops once the best distance is <= k·cell.
// Ties go to the lower sorted index, so the result is deterministic.
void nearest_offsets(const GridIndex& g, std::vector<float>& ox, std::vector<float>& oy, std::vector<float>& oz) {
  const std::size_t n = g.size();
  const float cs = g.cell_size();
  const Vec3<float> o = g.origin();
  const int dims[3] = {g.nx(), g.ny(), g.nz()};
  const int max_ring = std::max({dims[0], dims[1], dims[2]});
  const auto& start = g.cell_start();
  const float *x = g.x(), *y = g.y(), *z = g.z();
  auto cell_of = [&](float v, float org, int d) {
    const float f = (v - org) / cs;
    int i = f <= 0.0f ? 0 : static_cast<int>(f);
    return i >= d ? d - 1 : i;
  };
  for (std::size_t k = 0; k < n; ++k) {
    const int h[3] = {cell_of(x[k], o.x, dims[0]), cell_of(y[k], o.y, dims[1]), cell_of(z[k], o.z, dims[2])};
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_j = k;
    for (int ring = 0; ring <= max_ring; ++ring) {
      auto visit = [&](int ix, int iy, int iz) {
        const std::size_t c = (static_cast<std::size_t>(iz) * dims[1] + iy) * dims[0] + ix;
        for (std::uint32_t j = start[c]; j < start[c + 1]; ++j) {
          if (j == k) continue;
          const double ddx = double(x[j]) - x[k], ddy = double(y[j]) - y[k], ddz = double(z[j]) - z[k];
          const double d2 = ddx * ddx + ddy * ddy + ddz * ddz;
          if (d2 < best || (d2 == best && j < best_j)) {
            best = d2;
            best_j = j;
          }
        }
      };
      const int z0 = std::max(-ring, -h[2]), z1 = std::min(ring, dims[2] - 1 - h[2]);
      const int y0 = std::max(-ring, -h[1]), y1 = std::min(ring, dims[1] - 1 - h[1]);
      const int x0 = std::max(-ring, -h[0]), x1 = std::min(ring, dims[0] - 1 - h[0]);
      for (int dz = z0; dz <= z1; ++dz) {
        for (int dy = y0; dy <= y1; ++dy) {
          if (std::abs(dz) == ring || std::abs(dy) == ring) {
            for (int dx = x0; dx <= x1; ++dx) visit(h[0] + dx, h[1] + dy, h[2] + dz);
          } else {
            if (-ring >= x0) visit(h[0] - ring, h[1] + dy, h[2] + dz);
            if (ring <= x1 && ring != 0) visit(h[0] + ring, h[1] + dy, h[2] + dz);
          }
        }
      }
      const double reach = static_cast<double>(ring) * cs;
      if (best <= reach * reach) break;
    }
    if (best_j != k) {
      ox[k] = x[best_j] - x[k];
      oy[k] = y[best_j] - y[k];
      oz[k] = z[best_j] - z[k];
    }
  }
}
}  // namespace

WorldSnapshot::WorldSnapshot(const SphereWorld& w, const SnapshotOptions& opt)
    : grid_(w, opt.cell_size), has_nn_(opt.nearest_neighbours), id_(g_next_id.fetch_add(1)) {
  nn_x_.assign(grid_.padded_size(), 0.0f);
  nn_y_.assign(grid_.padded_size(), 0.0f);
  nn_z_.assign(grid_.padded_size(), 0.0f);
  if (has_nn_ && grid_.size() > 1) {
    // A finer grid for the search (cells about one sphere diameter), so that the first ring of
    // cells holds a lattice neighbour and few others; offsets are then mapped to grid_'s order.
    SphereWorld sorted(std::vector<float>(grid_.x(), grid_.x() + grid_.size()),
                       std::vector<float>(grid_.y(), grid_.y() + grid_.size()),
                       std::vector<float>(grid_.z(), grid_.z() + grid_.size()),
                       std::vector<float>(grid_.r(), grid_.r() + grid_.size()));
    const GridIndex fine(sorted, std::max(2.02f * grid_.max_radius(), 1e-3f));
    std::vector<float> fx(fine.padded_size(), 0.0f), fy(fine.padded_size(), 0.0f), fz(fine.padded_size(), 0.0f);
    nearest_offsets(fine, fx, fy, fz);
    const auto& back = fine.original_index();  // fine order -> grid_ order
    for (std::size_t k = 0; k < fine.size(); ++k) {
      nn_x_[back[k]] = fx[k];
      nn_y_[back[k]] = fy[k];
      nn_z_[back[k]] = fz[k];
    }
  }
}

}  // namespace gmapp::world
