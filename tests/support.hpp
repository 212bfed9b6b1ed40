// Test helpers: random worlds and queries, and the reference scale Σ‖f_i‖.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "gmapp/exec/query.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/world/snapshot.hpp"

namespace gmapp::test {

/// Every heuristic of the library's one list (heuristics/list.hpp), in its order: the values of
/// the tests parameterised over heuristics.
inline std::vector<HeuristicId> all_heuristics() {
  return {
#define GMAPP_X_ID(T, id) HeuristicId::id,
      GMAPP_HEURISTICS(GMAPP_X_ID)
#undef GMAPP_X_ID
  };
}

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
  const AgentView<double> a = make_agent_view<double>(
      Vec3<double>::cast(q.pose.translation), Vec3<double>::cast(v), Vec3<double>::cast(q.goal.translation), double(q.params.k_f),
      double(q.params.r_d), double(q.params.r_a), double(q.params.eps), q.params.seed, double(q.params.k_r));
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

/// Agents just inside or at the surface of an obstacle whose goal_obstacle currents cancel: the
/// goal's tangential direction equals the nearest neighbour's, so goal_c + obst_c = 0 but for the
/// rounding of the float inputs, and the 1/d_O² field (d_O clamped to ε inside the sphere)
/// amplifies whatever float makes of that residual. depth: how far inside (m; negative = outside).
struct NearContactCase {
  world::SphereWorld world;
  exec::AgentQuery query;
};
inline std::vector<NearContactCase> near_contact_cases(std::uint32_t seed, int n) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> gauss;
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<NearContactCase> out;
  const auto unit = [](const Vec3<float>& v) { return v * (1.0f / norm(v)); };
  for (int i = 0; i < n; ++i) {
    const Vec3<float> nh = unit(Vec3<float>(gauss(rng), gauss(rng), gauss(rng)));  // agent -> obstacle centre
    Vec3<float> t = Vec3<float>(gauss(rng), gauss(rng), gauss(rng));
    t = unit(t - nh * dot(nh, t));
    const float r = 0.02f, r_a = heuristic_info(HeuristicId::goal_obstacle).defaults.r_a;
    const float depth = (i % 4 == 3) ? -0.004f * u(rng) : 0.001f * u(rng);
    const Vec3<float> c(0.3f * u(rng), 0.3f * u(rng), 0.3f * u(rng));
    NearContactCase k;
    k.world.add(c.x, c.y, c.z, r);
    const Vec3<float> nn = (nh * (2.0f * u(rng) - 1.0f) + t) * 0.04f;
    k.world.add(c.x + nn.x, c.y + nn.y, c.z + nn.z, r);
    const Vec3<float> p = c - nh * (r + r_a - depth);
    k.query.heuristic = HeuristicId::goal_obstacle;
    k.query.params = heuristic_info(HeuristicId::goal_obstacle).defaults;
    k.query.pose = Motorf::from_translation(p);
    k.query.twist = Twist<float>({}, {gauss(rng), gauss(rng), gauss(rng)});
    k.query.goal = Motorf::from_translation(p + (nh * (2.0f * u(rng) - 1.0f) + t) * (1.0f + 2.0f * u(rng)));
    out.push_back(std::move(k));
  }
  return out;
}

}  // namespace gmapp::test
