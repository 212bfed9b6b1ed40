#include "gmapp/world/snapshot.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace gmapp::world {

namespace {
std::atomic<std::uint64_t> g_next_id{1};

// Nearest other centre of every sorted sphere (grid_nearest_other, shared with the device build).
void nearest_offsets(const GridIndex& g, std::vector<float>& ox, std::vector<float>& oy, std::vector<float>& oz) {
  const float *x = g.x(), *y = g.y(), *z = g.z();
  const GridView view = g.view();
  const auto pos = [&](std::uint32_t j, double* out) {
    out[0] = x[j];
    out[1] = y[j];
    out[2] = z[j];
  };
  for (std::uint32_t k = 0; k < g.size(); ++k) {
    const std::uint32_t j = grid_nearest_other(view, pos, k);
    if (j != k) {
      ox[k] = x[j] - x[k];
      oy[k] = y[j] - y[k];
      oz[k] = z[j] - z[k];
    }
  }
}
}  // namespace

std::uint64_t new_snapshot_id() { return g_next_id.fetch_add(1); }

WorldSnapshot::WorldSnapshot(const SphereWorld& w, const SnapshotOptions& opt)
    : grid_(w, opt.cell_size), has_nn_(opt.nearest_neighbours), id_(new_snapshot_id()) {
  nn_x_.assign(grid_.padded_size(), 0.0f);
  nn_y_.assign(grid_.padded_size(), 0.0f);
  nn_z_.assign(grid_.padded_size(), 0.0f);
  if (has_nn_ && grid_.size() > 1) {
    // A finer grid for the search (cells about one sphere diameter), so that the first ring of
    // cells holds a lattice neighbour and few others; offsets are then mapped to grid_'s order.
    SphereWorld sorted(
        std::vector<float>(grid_.x(), grid_.x() + grid_.size()), std::vector<float>(grid_.y(), grid_.y() + grid_.size()),
        std::vector<float>(grid_.z(), grid_.z() + grid_.size()), std::vector<float>(grid_.r(), grid_.r() + grid_.size()));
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
