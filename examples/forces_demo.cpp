// forces_demo — the repulsive force of every heuristic on an agent in front of a wall, on every CPU
// backend, with timings. The smallest complete use of the library:
//   world → snapshot → ForceEngine(policy) → reduce(queries).
#include <chrono>
#include <algorithm>
#include <cstdio>
#include <vector>

#include "gmapp/gmapp.hpp"

int main() {
  using namespace gmapp;
  // A 2 m × 2 m wall, 4 layers of r_O = 0.02 m spheres on the 0.04 m lattice (as in the paper's
  // scenes), and a 0.4 m cube beside it.
  world::Box wall;
  wall.size = {2.0f, 0.16f, 2.0f};
  world::Box cube;
  cube.size = {0.4f, 0.4f, 0.4f};
  cube.pose = Motorf::from_translation({0.9f, -0.5f, 0.0f});
  world::SphereWorld w = world::sample(wall, 0.02f);
  w.append(world::sample(cube, 0.02f));
  const world::SnapshotPtr snap = world::make_snapshot(w);
  std::printf("sphere world: %zu spheres (wall %zu + cube %zu)\n", w.size(), world::sample(wall, 0.02f).size(),
              world::sample(cube, 0.02f).size());
  std::printf("agent at (0.3, -0.25, 0.1) moving (0.2, 0.5, 0) m/s towards the wall, goal (0, 2, 0)\n\n");

  std::vector<exec::AgentQuery> queries;
  for (const HeuristicInfo& h : heuristic_infos()) {
    exec::AgentQuery q;
    q.heuristic = h.id;
    q.params = h.defaults;
    q.pose = Motorf::from_translation({0.3f, -0.25f, 0.1f});
    q.twist = Twist<float>({}, {0.2f, 0.5f, 0.0f});
    q.goal = Motorf::from_translation({0.0f, 2.0f, 0.0f});
    queries.push_back(q);
  }
  const std::pair<const char*, exec::Policy> backends[] = {
      {"scalar", exec::cpu_scalar}, {"simd", exec::cpu_simd}, {"grid", exec::cpu_grid}};
  std::vector<std::vector<exec::ForceResult>> results;
  std::printf("%-8s %-7s %10s %10s\n", "backend", "isa", "batch us", "per query");
  for (const auto& [name, policy] : backends) {
    exec::ForceEngine engine(policy);
    engine.set_world(snap);
    std::vector<exec::ForceResult> out(queries.size());
    engine.reduce(queries, out);  // warm-up
    const auto t0 = std::chrono::steady_clock::now();
    const int reps = 20;
    for (int i = 0; i < reps; ++i) engine.reduce(queries, out);
    const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / reps;
    const bool simd = policy.backend != exec::Backend::cpu_scalar;
    std::printf("%-8s %-7s %10.1f %10.1f\n", name, simd ? exec::to_string(engine.simd_target()) : "-", us,
                us / static_cast<double>(queries.size()));
    results.push_back(out);
  }
  std::printf("\n%-14s %36s %12s %6s\n", "heuristic", "force (grid backend) [N]", "min dist [m]", "n");
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const exec::ForceResult& r = results.back()[i];
    const Vec3<float>& f = r.wrench.force;
    std::printf("%-14s [%10.4g, %10.4g, %10.4g] %12.4f %6u\n", heuristic_info(queries[i].heuristic).name, f.x, f.y, f.z,
                r.min_distance, r.contributing);
  }
  // Backends agree to float rounding: the largest difference relative to the largest force shown.
  double worst = 0, biggest = 1e-30;
  for (std::size_t i = 0; i < queries.size(); ++i) biggest = std::max<double>(biggest, norm(results.back()[i].wrench.force));
  for (std::size_t b = 0; b + 1 < results.size(); ++b)
    for (std::size_t i = 0; i < queries.size(); ++i)
      worst = std::max<double>(worst, norm(results[b][i].wrench.force - results.back()[i].wrench.force));
  std::printf("\nlargest difference between backends: %.2e N (%.1e of the largest force)\n", worst, worst / biggest);
  return 0;
}
