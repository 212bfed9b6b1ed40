#include "gmapp/world/far_field.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "gmapp/core/error.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::world {

namespace {

/// The 21 low bits of v spread to every third bit (Morton interleaving).
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

std::string num(float v) { return std::to_string(v); }

}  // namespace

void validate(const FarFieldOptions& o) {
  if (!std::isfinite(o.theta) || o.theta < 0.0f || o.theta >= 1.0f)
    throw Error("far field: theta must be in [0, 1), got " + num(o.theta));
  if (!std::isfinite(o.cell) || o.cell < 0.0f)
    throw Error("far field: cell must be finite and >= 0 m (0: automatic), got " + num(o.cell));
  if (!std::isfinite(o.exact_radius) || o.exact_radius < 0.0f)
    throw Error("far field: exact_radius must be finite and >= 0 m, got " + num(o.exact_radius));
  if (!std::isfinite(o.list_cell) || o.list_cell < 0.0f || o.list_cell > 1.0f)
    throw Error("far field: list_cell must be in [0, 1] m (0: the leaf cell), got " + num(o.list_cell));
}

FarField::FarField(const WorldSnapshot& s, float cell) : n_(s.size()), cell_(cell), r_max_(s.grid().max_radius()) {
  if (!std::isfinite(cell) || cell < 0.0f) throw Error("far field: cell must be finite and >= 0 m, got " + num(cell));
  const GridIndex& g = s.grid();
  if (cell_ == 0.0f && n_ > 0) {
    std::vector<float> radii(g.r(), g.r() + n_);
    std::nth_element(radii.begin(), radii.begin() + static_cast<std::ptrdiff_t>(n_ / 2), radii.end());
    cell_ = std::max(kAutoCellRadii * radii[n_ / 2], 1e-3f);
  }
  if (cell_ == 0.0f) cell_ = 1.0f;  // an empty world: any cell
  constexpr std::size_t kPad = GridIndex::kPad;
  const std::size_t padded = (n_ + kPad - 1) / kPad * kPad + kPad;
  x_.assign(padded, GridIndex::kFar);
  y_.assign(padded, GridIndex::kFar);
  z_.assign(padded, GridIndex::kFar);
  r_.assign(padded, 0.0f);
  nnx_.assign(padded, 0.0f);
  nny_.assign(padded, 0.0f);
  nnz_.assign(padded, 0.0f);
  if (n_ == 0) {
    levels_.assign(1, {});
    return;
  }
  float lo[3] = {g.x()[0], g.y()[0], g.z()[0]}, hi[3] = {lo[0], lo[1], lo[2]};
  for (std::size_t i = 0; i < n_; ++i) {
    const float c[3] = {g.x()[i], g.y()[i], g.z()[i]};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
  }
  // 21 bits of cell index an axis: a larger world gets larger leaves.
  const float span = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  while (span / cell_ >= 2097151.0f) cell_ *= 2.0f;

  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    const float c[3] = {g.x()[i], g.y()[i], g.z()[i]};
    std::uint64_t k = 0;
    for (int a = 0; a < 3; ++a) {
      const auto ci = static_cast<std::uint64_t>(std::min(2097151.0f, std::floor((c[a] - lo[a]) / cell_)));
      k |= spread3(ci) << a;
    }
    keyed[i] = {k, static_cast<std::uint32_t>(i)};
  }
  std::sort(keyed.begin(), keyed.end());  // ties by sorted-grid index: deterministic
  const bool nn = s.has_neighbours();
  for (std::size_t k = 0; k < n_; ++k) {
    const std::uint32_t i = keyed[k].second;
    x_[k] = g.x()[i];
    y_[k] = g.y()[i];
    z_[k] = g.z()[i];
    r_[k] = g.r()[i];
    if (nn) {
      nnx_[k] = s.nn_x()[i];
      nny_[k] = s.nn_y()[i];
      nnz_[k] = s.nn_z()[i];
    }
  }

  // Node statistics from the members (sums in double).
  auto finish = [&](Node& nd) {
    double c[3] = {0, 0, 0}, r = 0;
    for (std::uint32_t k = nd.begin; k < nd.end; ++k) {
      c[0] += x_[k];
      c[1] += y_[k];
      c[2] += z_[k];
      r += r_[k];
    }
    const double inv = 1.0 / static_cast<double>(nd.end - nd.begin);
    nd.cx = static_cast<float>(c[0] * inv);
    nd.cy = static_cast<float>(c[1] * inv);
    nd.cz = static_cast<float>(c[2] * inv);
    nd.r_mean = static_cast<float>(r * inv);
    double ext = 0;
    for (std::uint32_t k = nd.begin; k < nd.end; ++k) {
      const double dx = double(x_[k]) - nd.cx, dy = double(y_[k]) - nd.cy, dz = double(z_[k]) - nd.cz;
      ext = std::max(ext, std::sqrt(dx * dx + dy * dy + dz * dz) + double(r_[k]));
    }
    nd.extent = static_cast<float>(ext) * (1.0f + 1e-6f);  // rounded up: a bound, not an estimate
    nd.count = nd.end - nd.begin;
  };

  // Leaves: runs of one key.
  std::vector<std::uint64_t> keys;  // the key of each node of the level being built
  levels_.emplace_back();
  for (std::size_t k = 0; k < n_;) {
    std::size_t e = k + 1;
    while (e < n_ && keyed[e].first == keyed[k].first) ++e;
    Node nd{};
    nd.begin = static_cast<std::uint32_t>(k);
    nd.end = static_cast<std::uint32_t>(e);
    finish(nd);
    levels_.back().push_back(nd);
    keys.push_back(keyed[k].first);
    k = e;
  }
  // Parents: nodes of the level below whose keys agree above the lowest three bits.
  while (levels_.back().size() > static_cast<std::size_t>(kMaxRoots) && static_cast<int>(levels_.size()) < kMaxLevels) {
    const std::vector<Node>& below = levels_.back();
    std::vector<Node> up;
    std::vector<std::uint64_t> up_keys;
    for (std::size_t i = 0; i < below.size();) {
      std::size_t e = i + 1;
      while (e < below.size() && (keys[e] >> 3) == (keys[i] >> 3)) ++e;
      Node nd{};
      nd.begin = below[i].begin;
      nd.end = below[e - 1].end;
      nd.child_begin = static_cast<std::uint32_t>(i);
      nd.child_end = static_cast<std::uint32_t>(e);
      finish(nd);
      up.push_back(nd);
      up_keys.push_back(keys[i] >> 3);
      i = e;
    }
    levels_.push_back(std::move(up));
    keys = std::move(up_keys);
  }
  for (auto& level : levels_)
    for (Node& nd : level) {
      nd.id = static_cast<std::uint32_t>(nodes_++);
      by_id_.push_back(&nd);
    }
  nn_bins_ = bin_vectors(nnx_.data(), nny_.data(), nnz_.data());
}

std::vector<FarField::Bins> FarField::bin_vectors(const float* vx, const float* vy, const float* vz) const {
  std::vector<Bins> out(nodes_);
  // Leaves from their members, parents from their children (sums in double, means at the end).
  std::vector<std::array<double, 18>> sums(nodes_);
  std::vector<std::array<std::uint32_t, 6>> counts(nodes_);
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    for (const Node& nd : levels_[l]) {
      std::array<double, 18>& sm = sums[nd.id];
      std::array<std::uint32_t, 6>& ct = counts[nd.id];
      sm.fill(0.0);
      ct.fill(0);
      if (l == 0) {
        for (std::uint32_t k = nd.begin; k < nd.end; ++k) {
          const double v[3] = {vx[k], vy[k], vz[k]};
          const double len = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
          if (!(len > 0)) continue;
          int axis = 0;
          for (int a = 1; a < 3; ++a)
            if (std::fabs(v[a]) > std::fabs(v[axis])) axis = a;
          const int b = 2 * axis + (v[axis] < 0 ? 1 : 0);
          for (int a = 0; a < 3; ++a) sm[static_cast<std::size_t>(3 * b + a)] += v[a] / len;
          ++ct[static_cast<std::size_t>(b)];
        }
      } else {
        for (std::uint32_t c = nd.child_begin; c < nd.child_end; ++c) {
          const std::uint32_t id = levels_[l - 1][c].id;
          for (std::size_t i = 0; i < 18; ++i) sm[i] += sums[id][i];
          for (std::size_t i = 0; i < 6; ++i) ct[i] += counts[id][i];
        }
      }
      Bins& bo = out[nd.id];
      for (std::size_t b = 0; b < 6; ++b) {
        bo.count[b] = ct[b];
        for (std::size_t a = 0; a < 3; ++a) bo.mean[b][a] = ct[b] ? static_cast<float>(sm[3 * b + a] / ct[b]) : 0.0f;
      }
    }
  }
  return out;
}

}  // namespace gmapp::world
