// gmapp/world/far_field.hpp — a multi-resolution view of a sphere world for dense worlds: distant
// groups of spheres act through one aggregate sphere (docs/world.md, "Far field").
//
// The spheres are sorted along a Morton curve of cubic leaf cells (edge `cell`); a node of level ℓ
// is the union of the leaf cells of one cube of edge cell·2^ℓ, so its spheres are one contiguous
// run of the sorted arrays and its children one contiguous run of level ℓ−1. Each node keeps its
// count N, centroid c̄, mean radius r̄, its members' unit nearest-neighbour offsets in six bins of
// direction (neighbour_bins) and its extent ρ = max_i (‖c_i − c̄‖ + r_i) (every member lies within ρ of c̄).
//
// A query visits nodes top-down (for_each): a node whose every member is beyond the query's reach
// is skipped; a node is taken as one aggregate when it is far — ρ ≤ θ·(‖p − c̄‖ − ρ) — and all its
// members lie beyond the exact radius (so that forces and clearances nearer stay exact): it then
// acts as one sphere of radius r̄ at c̄ (a node across the force cutoff is opened down to its leaves,
// each inside the cutoff where its centroid sphere is, or summed exactly where it is not small
// beside the cutoff); otherwise its children are visited, and at a leaf its spheres are handed over as a run. θ = 0 takes no
// aggregate: the runs are then every sphere the exact sum sees.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gmapp/core/vec3.hpp"

namespace gmapp::world {

class WorldSnapshot;

/// How a force query uses a far field. Units: metres; theta is a ratio.
struct FarFieldOptions {
  float theta = 0.3f;  ///< opening ratio θ in [0, 1): larger aggregates more (0 = exact)
  float cell = 0.0f;  ///< leaf cell edge, m, >= 0 (0: kAutoCellRadii × the median sphere radius)
  float exact_radius = 0.1f;  ///< spheres whose surface is within this distance are always summed exactly, m, >= 0
  float list_cell = 0.0f;  ///< edge of the cells a query's interaction list is shared over, m, >= 0 (0: the leaf cell)
};
/// The automatic leaf cell in sphere radii: leaves of a lattice world then hold about 10-60 spheres
/// (measured best on the built-in scenes, docs/benchmarks.md).
constexpr float kAutoCellRadii = 5.0f;
/// Throws gmapp::Error naming the field when an option is out of range.
void validate(const FarFieldOptions& o);

class FarField {
 public:
  /// An aggregate node. Members: sorted spheres [begin, end); children: nodes [child_begin,
  /// child_end) of the level below (empty at a leaf).
  struct Node {
    float cx, cy, cz;  ///< centroid of the members' centres
    float r_mean;  ///< mean member radius
    float extent;  ///< ρ: every member sphere lies within ρ of the centroid
    std::uint32_t count, begin, end, child_begin, child_end;
    std::uint32_t id;  ///< index of the node over all levels, leaves first (for per-node tables)
  };
  /// Per-sphere unit vectors of a node's members by direction, in six bins (the nearest of ±x,
  /// ±y, ±z; zero vectors in none): each bin's count and the mean of its members' vectors. A
  /// lattice's neighbour offsets lie along its axes, so the members of a bin are then alike.
  struct Bins {
    std::uint32_t count[6];
    float mean[6][3];
  };

  FarField() = default;
  FarField(const FarField&) = delete;  // node() points into the levels
  FarField& operator=(const FarField&) = delete;
  FarField(FarField&&) = default;
  FarField& operator=(FarField&&) = default;
  /// Built from a snapshot's spheres and nearest-neighbour offsets. cell >= 0 (m; 0: automatic,
  /// kAutoCellRadii × the median radius).
  FarField(const WorldSnapshot& s, float cell);

  /// Number of spheres; the padded SoA arrays in Morton order (padding at GridIndex::kFar, r = 0).
  std::size_t size() const { return n_; }
  const float* x() const { return x_.data(); }
  const float* y() const { return y_.data(); }
  const float* z() const { return z_.data(); }
  const float* r() const { return r_.data(); }
  const float* nn_x() const { return nnx_.data(); }
  const float* nn_y() const { return nny_.data(); }
  const float* nn_z() const { return nnz_.data(); }
  float cell() const { return cell_; }
  /// The extent of a full leaf: half its diagonal plus the largest radius, m.
  float leaf_extent() const { return cell_ * 0.8660254f + r_max_; }
  /// Whether a query of this reach can take any aggregate beyond the exact radius at opening ratio
  /// θ: a full leaf is far only beyond ρ·(1 + 1/θ). Below, the plain grid's runs are cheaper.
  bool can_aggregate(float reach, float exact_radius, float theta) const {
    return theta > 0.0f && reach > exact_radius && reach * theta > leaf_extent() * (1.0f + theta);
  }
  /// levels()[0]: leaves; levels().back(): the roots.
  const std::vector<std::vector<Node>>& levels() const { return levels_; }
  std::size_t node_count() const { return nodes_; }
  /// The node of a Node::id.
  const Node& node(std::uint32_t id) const { return *by_id_[id]; }
  /// Bins of the members' unit nearest-neighbour offsets, indexed by Node::id.
  const std::vector<Bins>& neighbour_bins() const { return nn_bins_; }
  /// Bins of per-sphere vectors v (in this far field's sphere order; each normalised), indexed by
  /// Node::id.
  std::vector<Bins> bin_vectors(const float* vx, const float* vy, const float* vz) const;

  /// Visits the world as seen from every point within `skin` of p: the choices hold for all of
  /// them (skin 0: for p alone). reach: the surface distance beyond which nothing counts; r_cut
  /// (<= reach): the force cutoff; exact_radius: members within this surface distance are never
  /// aggregated; r_a: the agent's radius. Calls run(begin, end) for runs of sorted spheres that
  /// the caller sums exactly (with its own exact tests), and aggregate(node, inside, lower) for far
  /// nodes: inside, whether the node acts on the agent (its centroid sphere lies within r_cut of
  /// p); lower, a lower bound of its members' surface distances from every such point (a node
  /// that does not act still bounds the clearance).
  template <class Run, class Aggregate>
  void for_each(const Vec3<float>& p, float skin, float reach, float r_cut, float exact_radius, float r_a, float theta, Run&& run,
                Aggregate&& aggregate) const {
    if (n_ == 0) return;
    struct Item {
      std::uint32_t level, node;
    };
    // Depth-first: at most 64 roots (by construction) plus 7 siblings a level wait on the stack.
    Item stack[kStack];
    int top = 0;
    const std::uint32_t root_level = static_cast<std::uint32_t>(levels_.size() - 1);
    const std::vector<Node>& roots = levels_.back();
    // Roots are pushed in reverse so that nodes are visited in Morton order.
    for (std::size_t i = roots.size(); i-- > 0;) stack[top++] = {root_level, static_cast<std::uint32_t>(i)};
    const float small = theta * theta * r_cut;
    while (top > 0) {
      const Item it = stack[--top];
      const Node& nd = levels_[it.level][it.node];
      const float dx = p.x - nd.cx, dy = p.y - nd.cy, dz = p.z - nd.cz;
      const float dist = std::sqrt(dx * dx + dy * dy + dz * dz);
      // From any point within the skin, every member's surface distance lies within
      // [dist − s − ρ − r_a, dist + s + ρ − r_a] (less a margin for the rounding of these bounds).
      const float slack = 1e-5f * (dist + nd.extent) + 1e-6f + skin;
      const float lo = dist - nd.extent - r_a - slack;
      if (lo > reach) continue;
      const bool leaf = nd.child_begin == nd.child_end;
      if (theta > 0.0f && nd.count > 1 && lo > exact_radius && nd.extent <= theta * (dist - skin - nd.extent)) {
        // A far node acts as one sphere at its centroid. One across the force cutoff is opened
        // down to its leaves; a leaf across it counts whole or not at all (as its centroid sphere
        // lies from p) where it is small beside the cutoff, ρ ≤ θ²·r_cut, and is summed exactly
        // otherwise.
        const bool across = lo <= r_cut && dist + nd.extent - r_a + slack > r_cut;
        if (!across || (leaf && nd.extent <= small)) {
          aggregate(nd, dist - nd.r_mean - r_a <= r_cut, lo);
          continue;
        }
      }
      if (leaf) {
        run(nd.begin, nd.end);
        continue;
      }
      for (std::uint32_t c = nd.child_end; c-- > nd.child_begin;) stack[top++] = {it.level - 1, c};
    }
  }

  /// The most roots a far field has, and the stack of a visit (roots + 7 a level, 24 levels at most).
  static constexpr int kMaxRoots = 64, kMaxLevels = 24, kStack = kMaxRoots + 7 * kMaxLevels;

 private:
  std::size_t n_ = 0;
  float cell_ = 0.0f, r_max_ = 0.0f;
  std::vector<float> x_, y_, z_, r_, nnx_, nny_, nnz_;
  std::vector<std::vector<Node>> levels_;
  std::size_t nodes_ = 0;
  std::vector<const Node*> by_id_;
  std::vector<Bins> nn_bins_;
};

}  // namespace gmapp::world
