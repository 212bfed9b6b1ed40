// The parity check every float backend is held to: against cpu_scalar in double,
// ‖f − f_ref‖ ≤ 1e-5 · Σ‖f_i‖, equal contributing counts, minimum distances within 1e-6 m.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "gmapp/exec/force_engine.hpp"
#include "gmapp/exec/query.hpp"
#include "support.hpp"

namespace gmapp::test {

inline std::vector<exec::AgentQuery> random_queries(HeuristicId h, std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<exec::AgentQuery> q;
  for (std::size_t i = 0; i < n; ++i) q.push_back(random_query(h, rng));
  return q;
}

inline void expect_parity(const std::vector<exec::AgentQuery>& qs, const std::vector<exec::ForceResult>& got,
                          const std::vector<exec::ForceResult>& want, const world::WorldSnapshot& snap, const std::string& what) {
  for (std::size_t i = 0; i < qs.size(); ++i) {
    const double scale = magnitude_sum(qs[i], snap);
    const Vec3<float> d = got[i].wrench.force - want[i].wrench.force;
    EXPECT_LE(norm(Vec3<double>::cast(d)), 1e-5 * scale + 1e-30) << what << " query " << i;
    EXPECT_EQ(got[i].contributing, want[i].contributing) << what << " query " << i;
    if (std::isfinite(want[i].min_distance)) {
      EXPECT_NEAR(got[i].min_distance, want[i].min_distance, 1e-6) << what << " query " << i;
    } else {
      EXPECT_TRUE(std::isinf(got[i].min_distance)) << what << " query " << i;
    }
  }
}

/// The near-contact cases of support.hpp (an agent at or inside an obstacle whose currents cancel)
/// through every given backend, against cpu_scalar in double with the parity bound. Returns how
/// many cases were inside the obstacle.
inline int expect_near_contact_parity(const std::vector<exec::Policy>& policies) {
  int inside = 0;
  for (const NearContactCase& k : near_contact_cases(77, 40)) {
    const auto snap = world::make_snapshot(k.world);
    exec::ForceEngine ref(exec::cpu_scalar_double);
    ref.set_world(snap);
    const exec::ForceResult want = ref.reduce_one(k.query);
    const double bound = 1e-5 * magnitude_sum(k.query, *snap);
    inside += want.min_distance < 0.0f;
    for (const exec::Policy& p : policies) {
      exec::ForceEngine e(p);
      e.set_world(snap);
      const exec::ForceResult got = e.reduce_one(k.query);
      EXPECT_LE(norm(Vec3<double>::cast(got.wrench.force - want.wrench.force)), bound + 1e-30)
          << exec::to_string(p.backend)
          << (p.backend == exec::Backend::cpu_simd || p.backend == exec::Backend::cpu_grid
                  ? std::string("/") + exec::to_string(p.simd)
                  : std::string());
    }
  }
  return inside;
}

}  // namespace gmapp::test
