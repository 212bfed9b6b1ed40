#include "gmapp/world/grid_index.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::world {

GridShape grid_shape(const float lo[3], const float hi[3], std::size_t n, float cell_size) {
  // Grow the cell until the dense grid is at most max(8 N, 2^16) cells.
  const double max_cells = static_cast<double>(grid_max_cells(n));
  double cs = cell_size;
  auto count = [&](double c) {
    double t = 1.0;
    for (int a = 0; a < 3; ++a) t *= std::floor((static_cast<double>(hi[a]) - lo[a]) / c) + 1.0;
    return t;
  };
  while (count(cs) > max_cells) cs *= 1.25;
  GridShape g;
  g.cell = static_cast<float>(cs);
  g.ox = lo[0] + 0.0f;  // -0 folded onto +0: the origin does not depend on which zero came first
  g.oy = lo[1] + 0.0f;
  g.oz = lo[2] + 0.0f;
  int dims[3];
  for (int a = 0; a < 3; ++a) dims[a] = static_cast<int>(std::floor((static_cast<double>(hi[a]) - lo[a]) / cs)) + 1;
  g.nx = dims[0];
  g.ny = dims[1];
  g.nz = dims[2];
  const float extent =
      std::max({std::fabs(lo[0]), std::fabs(lo[1]), std::fabs(lo[2]), std::fabs(hi[0]), std::fabs(hi[1]), std::fabs(hi[2])});
  g.margin = 4e-7f * (extent + g.cell);
  return g;
}

GridIndex::GridIndex(const SphereWorld& w, float cell_size) : n_(w.size()), r_max_(w.max_radius()) {
  if (!std::isfinite(cell_size) || !(cell_size > 0.0f))
    throw Error("grid cell size must be finite and > 0, got " + std::to_string(cell_size));
  if (n_ >= (std::size_t(1) << 31)) throw Error("grid: too many spheres (" + std::to_string(n_) + ")");
  const std::size_t padded = (n_ + kPad - 1) / kPad * kPad + kPad;
  x_.assign(padded, kFar);
  y_.assign(padded, kFar);
  z_.assign(padded, kFar);
  r_.assign(padded, 0.0f);
  order_.resize(n_);
  if (n_ == 0) {
    cell_ = cell_size;
    nx_ = ny_ = nz_ = 1;
    cell_start_.assign(2, 0);
    return;
  }
  float lo[3] = {w.x()[0], w.y()[0], w.z()[0]}, hi[3] = {lo[0], lo[1], lo[2]};
  for (std::size_t i = 0; i < n_; ++i) {
    const float c[3] = {w.x()[i], w.y()[i], w.z()[i]};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
  }
  const GridShape shape = grid_shape(lo, hi, n_, cell_size);
  cell_ = shape.cell;
  origin_ = {shape.ox, shape.oy, shape.oz};
  nx_ = shape.nx;
  ny_ = shape.ny;
  nz_ = shape.nz;
  margin_ = shape.margin;

  auto cell_of = [&](float v, float o, int n) { return grid_cell_of(v, o, cell_, n); };
  const std::size_t ncells = static_cast<std::size_t>(nx_) * ny_ * nz_;
  std::vector<std::uint32_t> cell_of_sphere(n_);
  cell_start_.assign(ncells + 1, 0);
  for (std::size_t i = 0; i < n_; ++i) {
    const std::size_t c =
        (static_cast<std::size_t>(cell_of(w.z()[i], origin_.z, nz_)) * ny_ + cell_of(w.y()[i], origin_.y, ny_)) * nx_ +
        cell_of(w.x()[i], origin_.x, nx_);
    cell_of_sphere[i] = static_cast<std::uint32_t>(c);
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c < ncells; ++c) cell_start_[c + 1] += cell_start_[c];
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n_; ++i) order_[fill[cell_of_sphere[i]]++] = static_cast<std::uint32_t>(i);
  // Within a cell, by x (ties by source index, so the order is deterministic).
  const float* wx = w.x().data();
  for (std::size_t c = 0; c < ncells; ++c) {
    if (cell_start_[c + 1] - cell_start_[c] < 2) continue;
    std::sort(order_.begin() + cell_start_[c], order_.begin() + cell_start_[c + 1],
              [wx](std::uint32_t a, std::uint32_t b) { return wx[a] < wx[b] || (wx[a] == wx[b] && a < b); });
  }
  const std::size_t nrows = static_cast<std::size_t>(ny_) * static_cast<std::size_t>(nz_);
  row_bits_.assign((nrows + 63) / 64, 0);
  for (std::size_t r = 0; r < nrows; ++r)
    if (cell_start_[r * static_cast<std::size_t>(nx_)] < cell_start_[(r + 1) * static_cast<std::size_t>(nx_)])
      row_bits_[r >> 6] |= std::uint64_t{1} << (r & 63u);
  for (std::size_t k = 0; k < n_; ++k) {
    const std::uint32_t i = order_[k];
    x_[k] = w.x()[i];
    y_[k] = w.y()[i];
    z_[k] = w.z()[i];
    r_[k] = w.r()[i];
  }
}

std::vector<std::uint32_t> GridIndex::query(const Vec3<float>& p, float radius) const {
  std::vector<std::uint32_t> out;
  for_each_run(p, radius + r_max_, [&](std::uint32_t b, std::uint32_t e) {
    for (std::uint32_t k = b; k < e; ++k) {
      const float dx = x_[k] - p.x, dy = y_[k] - p.y, dz = z_[k] - p.z;
      if (std::sqrt(dx * dx + dy * dy + dz * dz) - r_[k] <= radius) out.push_back(order_[k]);
    }
  });
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace gmapp::world
