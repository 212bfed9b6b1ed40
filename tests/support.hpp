// Test helpers: random worlds and queries, and the reference scale Σ‖f_i‖.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "gmapp/exec/query.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::test {

/// Random spheres in a cube of edge `extent` (some clustered, radii 0.01..0.05 m).
inline world::SphereWorld random_world(std::size_t n, std::uint32_t seed, float extent = 2.0f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-0.5f * extent, 0.5f * extent), rad(0.01f, 0.05f);
  world::SphereWorld w;
  w.reserve(n);
  for (std::size_t i = 0; i < n; ++i) w.add(u(rng), u(rng), u(rng), rad(rng));
  return w;
}

/// A query near the world's spheres for heuristic h, with random velocity and goal.
inline exec::AgentQuery random_query(HeuristicId h, std::mt19937& rng, float extent = 2.0f) {
  std::uniform_real_distribution<float> u(-0.5f * extent, 0.5f * extent), v(-1.0f, 1.0f), q(-1.0f, 1.0f);
  exec::AgentQuery a;
  a.heuristic = h;
  a.pose = Motorf::from_quaternion(q(rng), q(rng), q(rng), q(rng) + 1e-3f, {u(rng), u(rng), u(rng)});
  a.twist = Twist<float>({v(rng), v(rng), v(rng)}, {v(rng), v(rng), v(rng)});
  a.goal = Motorf::from_translation({u(rng), u(rng), u(rng)});
  a.params = HeuristicParams{};
  a.params.k_f = 1e-2f;
  a.params.r_d = std::uniform_real_distribution<float>(0.05f, 0.6f)(rng);
  a.params.r_a = 0.02f;
  a.params.seed = 42;
  // Half the queries look for the nearest obstacle beyond the heuristic's reach (planner cost).
  if (std::uniform_int_distribution<int>(0, 1)(rng) == 1) a.distance_cutoff = 2.0f * a.params.r_d;
  return a;
}

/// Σ_i ‖f_i‖ over the spheres within the cutoff, in double: the scale of the parity bound.
inline double magnitude_sum(const exec::AgentQuery& q, const world::WorldSnapshot& s) {
  const auto& g = s.grid();
  const Vec3<float> v = q.pose.rotate(q.twist.linear);
  const AgentView<double> a = make_agent_view<double>(Vec3<double>::cast(q.pose.translation), Vec3<double>::cast(v),
                                                      Vec3<double>::cast(q.goal.translation), double(q.params.k_f),
                                                      double(q.params.r_d), double(q.params.r_a), double(q.params.eps),
                                                      q.params.seed, double(q.params.k_r));
  double sum = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    SphereView<double> sv;
    sv.c = Vec3<double>(g.x()[i], g.y()[i], g.z()[i]);
    sv.r = g.r()[i];
    sv.nn = Vec3<double>(s.nn_x()[i], s.nn_y()[i], s.nn_z()[i]);
    const auto pg = pair_geometry(a, sv);
    if (!pg.active) continue;
    visit_heuristic(q.heuristic, [&](auto h) { sum += norm(contribution<decltype(h)>(a, sv, pg)); });
  }
  return sum;
}

}  // namespace gmapp::test
