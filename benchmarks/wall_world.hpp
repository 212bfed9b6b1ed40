// Benchmark worlds like the paper's scenes: walls of r_O = 0.02 m spheres on the 0.04 m lattice,
// 4 layers thick, and agent queries near the walls.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "gmapp/exec/query.hpp"
#include "gmapp/world/primitives.hpp"

namespace gmapp::bench {

struct WallWorld {
  world::SphereWorld world;
  std::vector<Vec3<float>> wall_centres;  // one per wall
  std::vector<float> wall_half;  // half edge of each (square) wall
};

/// About n spheres: 2 m × 2 m walls (10 000 spheres each) 1 m apart along y, rows of 10 walls along x;
/// below 10 000 spheres a single smaller wall.
inline WallWorld wall_world(std::size_t n) {
  WallWorld w;
  const float r_o = 0.02f;
  const std::size_t per_wall = 10000;
  std::size_t left = n;
  int k = 0;
  while (left > 0) {
    const std::size_t m = left >= per_wall ? per_wall : left;
    const float side = std::sqrt(static_cast<float>(m) / 4.0f) * 2.0f * r_o;
    world::Box b;
    b.size = {side, 0.16f, side};
    b.pose = Motorf::from_translation({static_cast<float>(k % 10) * 2.5f, static_cast<float>(k / 10) * 1.0f, 0.0f});
    w.world.append(world::sample(b, r_o));
    w.wall_centres.push_back(b.pose.translation);
    w.wall_half.push_back(0.5f * side);
    left = left > m ? left - m : 0;
    ++k;
  }
  return w;
}

/// The same neighbourhood for every n: wall_world(1000)'s small wall at the origin, and the other
/// n − 1000 spheres as 2 m walls from x = 6 m on (rows of 10 along x, 2.5 m apart, rows 1 m apart
/// along y), out of every agent's reach on the bench's path (x ≈ 0). T_C over this series measures
/// how the planning cycle scales with N_O alone.
inline WallWorld far_world(std::size_t n) {
  WallWorld w = wall_world(n < 1000 ? n : 1000);
  if (n <= 1000) return w;
  WallWorld far = wall_world(n - 1000);
  for (std::size_t i = 0; i < far.world.size(); ++i)
    w.world.add(far.world.x()[i] + 6.0f, far.world.y()[i], far.world.z()[i], far.world.r()[i]);
  return w;
}

/// Queries 0.02–0.25 m in front of or behind a random point of a random wall, moving towards it.
inline std::vector<exec::AgentQuery> wall_queries(const WallWorld& w, HeuristicId h, std::size_t count, std::uint32_t seed,
                                                  float r_d = 0.3f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), gap(0.02f, 0.25f);
  std::vector<exec::AgentQuery> qs;
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t k = rng() % w.wall_centres.size();
    const Vec3<float> c = w.wall_centres[k];
    const float side = u(rng) < 0 ? -1.0f : 1.0f;
    const Vec3<float> p(c.x + u(rng) * w.wall_half[k], c.y + side * (0.08f + 0.02f + gap(rng)), c.z + u(rng) * w.wall_half[k]);
    exec::AgentQuery q;
    q.heuristic = h;
    q.pose = Motorf::from_translation(p);
    q.twist = Twist<float>({}, {0.1f * u(rng), -side * 0.5f, 0.1f * u(rng)});
    q.goal = Motorf::from_translation({p.x, c.y - side * 2.0f, p.z});
    q.params.r_d = r_d;
    q.params.r_a = 0.02f;
    q.params.k_f = 1e-3f;
    qs.push_back(q);
  }
  return qs;
}

}  // namespace gmapp::bench
