// The README's "Use" snippet as a program: tests/package builds it against the installed package,
// the build tree, add_subdirectory and pkg-config, and checks that the lines marked "From README.md"
// are the README's snippet (leading spaces aside). It runs on the CPU: no GPU needed.
// From README.md, "Use":
// clang-format off
#include <gmapp/gmapp.hpp>
using namespace gmapp;
// clang-format on
// (end of README.md)

#include <cmath>
#include <cstdio>

int main() {
  // From README.md, "Use":
  // clang-format off
  world::Box wall;  wall.size = {2.0f, 0.16f, 2.0f};           // a wall, 4 layers of 2 cm spheres
  auto snapshot = world::make_snapshot(world::sample(wall, 0.02f));

  exec::AgentQuery q;                                            // one agent
  q.heuristic = HeuristicId::apf;
  q.params    = heuristics::Apf::kDefaults;                      // k_f, r_d, r_a, eps, f_max, seed
  q.pose      = Motorf::from_translation({0.0f, -0.25f, 0.0f});
  q.twist     = Twist<float>({0, 0, 0}, {0, 0.5f, 0});           // body frame [ω; v]
  q.goal      = Motorf::from_translation({0.0f, 2.0f, 0.0f});

  exec::ForceEngine engine(exec::cpu_grid);                      // or cpu_simd, cpu_scalar, cuda
  engine.set_world(snapshot);
  exec::ForceResult r = engine.reduce_one(q);                    // or reduce(queries, results)
  // r.wrench.force (world frame, N), r.min_distance (m), r.contributing
  // clang-format on
  // (end of README.md)

  const auto& f = r.wrench.force;
  std::printf("gmapp %d.%d.%d: force (%.4f, %.4f, %.4f) N, min_distance %.4f m, %u contributing\n", GMAPP_VERSION_MAJOR,
              GMAPP_VERSION_MINOR, GMAPP_VERSION_PATCH, f.x, f.y, f.z, r.min_distance, r.contributing);
  // The agent is 0.25 m in front of the wall's centre plane and moves towards it: the wall is
  // within reach, and its repulsion pushes back (−y).
  const bool ok = std::isfinite(f.x) && std::isfinite(f.y) && std::isfinite(f.z) && f.y < 0.0f && r.min_distance > 0.0f &&
                  r.min_distance < 0.25f && r.contributing > 0;
  if (!ok) std::fprintf(stderr, "consumer: unexpected result\n");
  return ok ? 0 : 1;
}
