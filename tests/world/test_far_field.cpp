// The far field of dense worlds: its tree, its exact runs, and the force engine's sums through it
// against the exact sums of the grid backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <set>

#include "gmapp/core/error.hpp"
#include "gmapp/exec/force_engine.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/world/far_field.hpp"
#include "gmapp/world/primitives.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::world {
namespace {

/// A shelf of 1 cm spheres: two uprights and four boards (about 17k spheres).
SphereWorld shelf() {
  SphereWorld w;
  auto box = [&](float x, float y, float z, float sx, float sy, float sz) {
    w.append(sample(Box{Motorf::from_translation({x, y, z}), {sx, sy, sz}}, 0.01f));
  };
  box(0.0f, 0.0f, 0.5f, 0.02f, 0.4f, 1.0f);
  box(0.8f, 0.0f, 0.5f, 0.02f, 0.4f, 1.0f);
  for (float z : {0.05f, 0.35f, 0.65f, 0.95f}) box(0.4f, 0.0f, z, 0.78f, 0.4f, 0.02f);
  return w;
}

float surface_distance(const SphereWorld& w, const Vec3<float>& p) {
  float best = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < w.size(); ++i) best = std::min(best, norm(p - w.centre(i)) - w.radius(i));
  return best;
}

/// Points between 3 cm and 40 cm from the shelf's surface.
std::vector<Vec3<float>> probe_points(const SphereWorld& w, std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> x(-0.4f, 1.2f), y(-0.6f, 0.6f), z(-0.3f, 1.3f);
  std::vector<Vec3<float>> out;
  while (out.size() < n) {
    const Vec3<float> p(x(rng), y(rng), z(rng));
    const float d = surface_distance(w, p);
    if (d > 0.03f && d < 0.4f) out.push_back(p);
  }
  return out;
}

exec::AgentQuery query(HeuristicId h, const Vec3<float>& p, float r_d, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  exec::AgentQuery q;
  q.pose = Motorf::from_translation(p);
  q.twist.linear = Vec3<float>(u(rng), u(rng), u(rng));
  q.goal = Motorf::from_translation({0.4f, 0.8f, 0.5f});
  q.heuristic = h;
  q.params = heuristic_info(h).defaults;
  q.params.k_f = 1e-2f;
  q.params.r_d = r_d;
  q.params.seed = 7;
  q.distance_cutoff = 0.3f;
  return q;
}

TEST(FarField, TreeHoldsEverySphereOnceAndBoundsItsNodes) {
  const SphereWorld w = shelf();
  const auto snap = make_snapshot(w);
  const FarField ff(*snap, 0.05f);
  ASSERT_EQ(ff.size(), w.size());
  EXPECT_LE(ff.levels().back().size(), static_cast<std::size_t>(FarField::kMaxRoots));
  // Leaves tile [0, N) in order; every member lies within the node's extent of its centroid.
  std::uint32_t next = 0;
  for (const FarField::Node& nd : ff.levels()[0]) {
    EXPECT_EQ(nd.begin, next);
    next = nd.end;
  }
  EXPECT_EQ(next, ff.size());
  std::set<std::uint32_t> ids;
  for (std::size_t l = 0; l < ff.levels().size(); ++l) {
    for (const FarField::Node& nd : ff.levels()[l]) {
      ids.insert(nd.id);
      EXPECT_EQ(&ff.node(nd.id), &nd);
      EXPECT_EQ(nd.count, nd.end - nd.begin);
      for (std::uint32_t k = nd.begin; k < nd.end; ++k) {
        const float d = norm(Vec3<float>(ff.x()[k], ff.y()[k], ff.z()[k]) - Vec3<float>(nd.cx, nd.cy, nd.cz)) + ff.r()[k];
        ASSERT_LE(d, nd.extent) << "level " << l;
      }
      if (l > 0) {  // children are one contiguous run of the level below, covering the same spheres
        ASSERT_LT(nd.child_begin, nd.child_end);
        EXPECT_EQ(ff.levels()[l - 1][nd.child_begin].begin, nd.begin);
        EXPECT_EQ(ff.levels()[l - 1][nd.child_end - 1].end, nd.end);
      }
      const FarField::Bins& b = ff.neighbour_bins()[nd.id];
      std::uint32_t binned = 0;
      for (int i = 0; i < 6; ++i) binned += b.count[i];
      EXPECT_EQ(binned, nd.count);  // every sphere of a lattice has a neighbour
    }
  }
  EXPECT_EQ(ids.size(), ff.node_count());
}

// θ = 0 takes no aggregate, and the runs hold every sphere within reach (of every point in the skin).
TEST(FarField, WithoutAggregatesTheRunsCoverEverySphereInReach) {
  const SphereWorld w = shelf();
  const auto snap = make_snapshot(w);
  const FarField ff(*snap, 0.05f);
  for (const Vec3<float>& p : probe_points(w, 20, 3)) {
    std::vector<char> seen(ff.size(), 0);
    int aggregates = 0;
    ff.for_each(
        p, 0.04f, 0.5f, 0.5f, 0.1f, 0.02f, 0.0f,
        [&](std::uint32_t b, std::uint32_t e) {
          for (std::uint32_t k = b; k < e; ++k) seen[k] = 1;
        },
        [&](const FarField::Node&, bool, float) { ++aggregates; });
    EXPECT_EQ(aggregates, 0);
    for (std::size_t k = 0; k < ff.size(); ++k) {
      const Vec3<float> c(ff.x()[k], ff.y()[k], ff.z()[k]);
      if (norm(p - c) - ff.r()[k] - 0.02f <= 0.5f + 0.04f) ASSERT_TRUE(seen[k]) << "sphere " << k << " in reach was left out";
    }
  }
}

TEST(FarField, RejectsBadOptions) {
  FarFieldOptions o;
  o.theta = 1.0f;
  EXPECT_THROW(validate(o), Error);
  o = {};
  o.theta = -0.1f;
  EXPECT_THROW(validate(o), Error);
  o = {};
  o.cell = -1.0f;
  EXPECT_THROW(validate(o), Error);
  o = {};
  o.exact_radius = std::nanf("");
  EXPECT_THROW(validate(o), Error);
  o = {};
  o.list_cell = 2.0f;
  EXPECT_THROW(validate(o), Error);
  EXPECT_NO_THROW(validate(FarFieldOptions{}));
  // Only the grid backend has a far field.
  EXPECT_THROW(exec::ForceEngine(exec::cpu_simd.with_far_field(0.3f)), Error);
  EXPECT_THROW(exec::ForceEngine(exec::cpu_grid.with_far_field(1.5f)), Error);
}

TEST(FarField, EmptyAndTinyWorlds) {
  exec::ForceEngine far(exec::cpu_grid.with_far_field(0.3f));
  std::mt19937 rng(1);
  far.set_world(make_snapshot(SphereWorld{}));
  EXPECT_EQ(far.reduce_one(query(HeuristicId::apf, {0, 0, 0}, 1.0f, rng)).contributing, 0u);
  SphereWorld one;
  one.add(0.5f, 0.0f, 0.0f, 0.05f);
  far.set_world(make_snapshot(one));
  exec::ForceEngine exact(exec::cpu_grid);
  exact.set_world(make_snapshot(one));
  const exec::AgentQuery q = query(HeuristicId::apf, {0, 0, 0}, 1.0f, rng);
  const exec::ForceResult a = far.reduce_one(q), b = exact.reduce_one(q);
  EXPECT_EQ(a.contributing, 1u);
  EXPECT_FLOAT_EQ(a.wrench.force.x, b.wrench.force.x);
  EXPECT_FLOAT_EQ(a.min_distance, b.min_distance);
}

struct Errors {
  double p50, max;
};
Errors relative_errors(HeuristicId h, float r_d, float theta) {
  const SphereWorld w = shelf();
  const auto snap = make_snapshot(w);
  exec::ForceEngine exact(exec::cpu_grid), far(exec::cpu_grid.with_far_field(theta));
  exact.set_world(snap);
  far.set_world(snap);
  std::mt19937 rng(11);
  std::vector<exec::AgentQuery> qs;
  for (const Vec3<float>& p : probe_points(w, 40, 5)) qs.push_back(query(h, p, r_d, rng));
  std::vector<exec::ForceResult> a(qs.size()), b(qs.size());
  exact.reduce(qs, a);
  far.reduce(qs, b);
  std::vector<double> e;
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const double n = norm(a[i].wrench.force);
    e.push_back(n > 0 ? norm(a[i].wrench.force - b[i].wrench.force) / n : 0.0);
    // Clearance: exact below the exact radius (0.1 m), a lower bound beyond it.
    if (a[i].min_distance < 0.1f)
      EXPECT_EQ(a[i].min_distance, b[i].min_distance);
    else
      EXPECT_LE(b[i].min_distance, a[i].min_distance + 1e-6f);
    EXPECT_TRUE(std::isfinite(b[i].wrench.force.x) && std::isfinite(b[i].wrench.force.y) && std::isfinite(b[i].wrench.force.z));
  }
  std::sort(e.begin(), e.end());
  return {e[e.size() / 2], e.back()};
}

// The smooth heuristics' sums: within a few per cent of the exact ones at θ = 0.3, and closer at a
// smaller θ (measured on the built-in scenes: docs/benchmarks.md).
TEST(FarField, SmoothHeuristicsStayCloseToTheExactSum) {
  for (HeuristicId h : {HeuristicId::apf, HeuristicId::mfi, HeuristicId::goal, HeuristicId::fixed}) {
    const Errors e = relative_errors(h, 1.0f, 0.3f), fine = relative_errors(h, 1.0f, 0.1f);
    SCOPED_TRACE(heuristic_info(h).name);
    std::printf("%s: p50 %.4f max %.4f; theta 0.1: p50 %.4f max %.4f\n", heuristic_info(h).name, e.p50, e.max, fine.p50,
                fine.max);
    EXPECT_LT(e.p50, 0.03);
    EXPECT_LT(e.max, 0.25);
    EXPECT_LE(fine.p50, e.p50 + 1e-9);
  }
}

// The heuristics that turn with a per-sphere neighbour offset aggregate by direction bins. Their
// current turns fast where a neighbour lies nearly along the line of sight, so they err more
// than the smooth ones at one θ, and converge as θ falls. (The random heuristic's per-sphere
// vectors do not average: its aggregates keep tens of per cent of error at any θ, as
// docs/world.md states; its other properties are tested with every heuristic below.)
TEST(FarField, NeighbourHeuristicsAggregateByDirection) {
  for (HeuristicId h : {HeuristicId::obstacle, HeuristicId::goal_obstacle}) {
    const Errors e = relative_errors(h, 1.0f, 0.3f), fine = relative_errors(h, 1.0f, 0.1f);
    SCOPED_TRACE(heuristic_info(h).name);
    std::printf("%s: p50 %.4f max %.4f; theta 0.1: p50 %.4f max %.4f\n", heuristic_info(h).name, e.p50, e.max, fine.p50,
                fine.max);
    EXPECT_LT(e.p50, 0.10);
    EXPECT_LT(fine.p50, 0.02);
  }
}

// Every heuristic's result is finite and its clearance as stated; a query gives the same bits
// whatever was asked before it (the interaction lists are a function of the cell).
TEST(FarField, ResultsDoNotDependOnEarlierQueries) {
  const SphereWorld w = shelf();
  const auto snap = make_snapshot(w);
  std::mt19937 rng(2);
  std::vector<exec::AgentQuery> qs;
  for (const Vec3<float>& p : probe_points(w, 12, 9))
    for (int h = 0; h < kHeuristicCount; ++h) qs.push_back(query(static_cast<HeuristicId>(h), p, 1.0f, rng));
  std::vector<exec::AgentQuery> reversed(qs.rbegin(), qs.rend());
  exec::ForceEngine one(exec::cpu_grid.with_far_field(0.3f).with_threads(1)),
      two(exec::cpu_grid.with_far_field(0.3f).with_threads(2));
  one.set_world(snap);
  two.set_world(snap);
  std::vector<exec::ForceResult> a(qs.size()), b(qs.size());
  one.reduce(qs, a);
  two.reduce(reversed, b);
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const exec::ForceResult& r = b[qs.size() - 1 - i];
    EXPECT_EQ(a[i].wrench.force.x, r.wrench.force.x) << i;
    EXPECT_EQ(a[i].wrench.force.y, r.wrench.force.y) << i;
    EXPECT_EQ(a[i].wrench.force.z, r.wrench.force.z) << i;
    EXPECT_EQ(a[i].min_distance, r.min_distance) << i;
    EXPECT_EQ(a[i].contributing, r.contributing) << i;
  }
}

// An agent whose detection radius holds no far node sums exactly (the near field is never
// aggregated): the same as the grid backend to float rounding.
TEST(FarField, NearFieldIsExact) {
  const SphereWorld w = shelf();
  const auto snap = make_snapshot(w);
  exec::ForceEngine exact(exec::cpu_grid), far(exec::cpu_grid.with_far_field(0.3f, 0.05f, 0.5f));
  exact.set_world(snap);
  far.set_world(snap);
  std::mt19937 rng(4);
  for (int h = 0; h < kHeuristicCount; ++h) {
    for (const Vec3<float>& p : probe_points(w, 10, 13)) {
      const exec::AgentQuery q = query(static_cast<HeuristicId>(h), p, 0.3f, rng);
      const exec::ForceResult a = exact.reduce_one(q), b = far.reduce_one(q);
      EXPECT_EQ(a.contributing, b.contributing);
      EXPECT_EQ(a.min_distance, b.min_distance);
      EXPECT_LE(norm(a.wrench.force - b.wrench.force), 1e-4 * norm(a.wrench.force) + 1e-6);
    }
  }
}

}  // namespace
}  // namespace gmapp::world
