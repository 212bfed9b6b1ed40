#include "gmapp/world/snapshot.hpp"

#include <string>

#include "gmapp/core/error.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

namespace gmapp::world {

namespace {
std::atomic<std::uint64_t> g_next_id{1};

// Nearest other centre of every sorted sphere (grid_nearest_other, shared with the device build),
// the spheres split into `threads` contiguous ranges (each writes its own entries only).
void nearest_offsets(const GridIndex& g, std::vector<float>& ox, std::vector<float>& oy, std::vector<float>& oz, int threads) {
  const float *x = g.x(), *y = g.y(), *z = g.z();
  const GridView view = g.view();
  const auto pos = [&](std::uint32_t j, double* out) {
    out[0] = x[j];
    out[1] = y[j];
    out[2] = z[j];
  };
  const auto range = [&](std::uint32_t begin, std::uint32_t end) {
    for (std::uint32_t k = begin; k < end; ++k) {
      const std::uint32_t j = grid_nearest_other(view, pos, k);
      if (j != k) {
        ox[k] = x[j] - x[k];
        oy[k] = y[j] - y[k];
        oz[k] = z[j] - z[k];
      }
    }
  };
  const std::uint32_t n = static_cast<std::uint32_t>(g.size());
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Below a few thousand spheres a thread costs more than it saves.
  const std::uint32_t parts = std::min<std::uint32_t>(static_cast<std::uint32_t>(std::max(1, threads)), n / 4096 + 1);
  std::vector<std::thread> pool;
  for (std::uint32_t p = 1; p < parts; ++p) pool.emplace_back(range, n / parts * p, p + 1 == parts ? n : n / parts * (p + 1));
  range(0, parts > 1 ? n / parts : n);
  for (std::thread& t : pool) t.join();
}
}  // namespace

std::uint64_t new_snapshot_id() { return g_next_id.fetch_add(1); }

WorldSnapshot::WorldSnapshot(const SphereWorld& w, const SnapshotOptions& opt)
    : grid_(w, opt.cell_size), has_nn_(opt.nearest_neighbours), id_(new_snapshot_id()) {
  if (opt.threads < 0 || opt.threads > 1024)
    throw Error("SnapshotOptions::threads must be in [0, 1024] (0 = all hardware threads), got " + std::to_string(opt.threads));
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
    nearest_offsets(fine, fx, fy, fz, opt.threads);
    const auto& back = fine.original_index();  // fine order -> grid_ order
    for (std::size_t k = 0; k < fine.size(); ++k) {
      nn_x_[back[k]] = fx[k];
      nn_y_[back[k]] = fy[k];
      nn_z_[back[k]] = fz[k];
    }
  }
}

}  // namespace gmapp::world
