// The planner's ensembles: MULTI of any size, the twin-agent planners, by name.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <string>
#include <tuple>

#include "gmapp/core/error.hpp"
#include "gmapp/heuristics/fixed.hpp"
#include "gmapp/heuristics/registry.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/world/primitives.hpp"

namespace gmapp::planner {
namespace {

/// Every field of the two agents, bit for bit.
void expect_same(const AgentConfig& a, const AgentConfig& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.heuristic, b.heuristic) << a.name;
  EXPECT_EQ(std::memcmp(&a.params, &b.params, sizeof a.params), 0) << a.name;
  EXPECT_EQ(std::memcmp(&a.gains, &b.gains, sizeof a.gains), 0) << a.name;
  EXPECT_EQ(std::memcmp(&a.inertia, &b.inertia, sizeof a.inertia), 0) << a.name;
}

TEST(Ensemble, TheDefaultMultiIsThePapersTwelveThenFourFixedAgents) {
  const std::vector<AgentConfig> v = multi_ensemble();
  ASSERT_EQ(v.size(), 16u);
  const char* names[] = {"apf_large",
                         "apf_small",
                         "mfi_large",
                         "mfi_small",
                         "goal_large",
                         "goal_small",
                         "obstacle_large",
                         "obstacle_small",
                         "goal_obstacle_large",
                         "goal_obstacle_small",
                         "random_large",
                         "random_small",
                         "fixed_mx",
                         "fixed_px",
                         "fixed_pz",
                         "fixed_mz"};
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i].name, names[i]);
  EXPECT_EQ(v[1].params.k_f, 1.0e-3f);
  EXPECT_EQ(v[1].params.r_d, 0.33f);
  EXPECT_EQ(v[13].params.seed, 6u);
}

TEST(Ensemble, SmallSizesArePrefixesOfTheDefault) {
  const std::vector<AgentConfig> all = multi_ensemble();
  for (int n : {1, 11, 12, 16}) {
    const std::vector<AgentConfig> v = multi_ensemble(n);
    ASSERT_EQ(v.size(), static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) expect_same(v[i], all[i]);
    const std::vector<AgentConfig> by_name = ensemble("multi", n);
    ASSERT_EQ(by_name.size(), v.size());
    for (int i = 0; i < n; ++i) expect_same(by_name[i], v[i]);
  }
  ASSERT_EQ(ensemble("apf", 1).size(), 1u);
  expect_same(ensemble("apf", 1)[0], apf_pair()[0]);
  ASSERT_EQ(ensemble("mfi", 2).size(), 2u);
  EXPECT_EQ(ensemble("multi", 0).size(), 16u) << "0: the default";
}

TEST(Ensemble, SizesOutsideTheRangeAreRefusedNamingIt) {
  for (int n : {-1, kMaxMultiAgents + 1}) {
    try {
      multi_ensemble(n);
      ADD_FAILURE() << n;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("[1, 4096]"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(multi_ensemble(0), Error);
  try {
    ensemble("apf", 3);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("[1, 2]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ensemble("mfi", -1), Error);
  EXPECT_THROW(ensemble("nope", 4), Error);
  EXPECT_THROW(max_agents("nope"), Error);
  EXPECT_EQ(max_agents("multi"), kMaxMultiAgents);
  EXPECT_EQ(max_agents("apf"), 2);
}

TEST(Ensemble, LargeEnsemblesAreValidDistinctDeterministicAndNested) {
  const std::vector<AgentConfig> big = multi_ensemble(kMaxMultiAgents);
  ASSERT_EQ(big.size(), static_cast<std::size_t>(kMaxMultiAgents));
  const std::vector<AgentConfig> v = multi_ensemble(128), again = multi_ensemble(128);
  ASSERT_EQ(v.size(), 128u);
  for (std::size_t i = 0; i < v.size(); ++i) {
    expect_same(v[i], again[i]);  // deterministic
    expect_same(v[i], big[i]);  // a prefix of the largest
  }
  std::set<std::string> names;
  std::set<std::uint32_t> fixed_seeds;
  std::set<std::tuple<int, float, float, std::uint32_t>> params;
  std::map<HeuristicId, int> per_heuristic;
  for (const AgentConfig& a : big) {
    EXPECT_NO_THROW(validate(a.params)) << a.name;
    EXPECT_TRUE(names.insert(a.name).second) << "repeated name " << a.name;
    // Genuinely different: no two agents share heuristic, k_f, r_d and (where it is used) seed.
    const std::uint32_t seed = heuristic_info(a.heuristic).uses_seed ? a.params.seed : 0u;
    EXPECT_TRUE(params.insert({static_cast<int>(a.heuristic), a.params.k_f, a.params.r_d, seed}).second) << a.name;
    if (a.heuristic == HeuristicId::fixed) {
      EXPECT_TRUE(fixed_seeds.insert(a.params.seed).second) << a.name;
    }
    ++per_heuristic[a.heuristic];
    EXPECT_EQ(a.name.rfind(heuristic_info(a.heuristic).name, 0), 0u) << a.name << ": the name starts with its heuristic";
  }
  // Spread over the seven heuristics: 16 + 4080 = 2 · 6 + 4 + 582 · 7 + 6.
  ASSERT_EQ(per_heuristic.size(), 7u);
  for (const auto& [h, count] : per_heuristic) {
    EXPECT_GE(count, 584) << heuristic_info(h).name;
    EXPECT_LE(count, 587) << heuristic_info(h).name;
  }
  EXPECT_EQ(v[16].name.rfind("apf_kf", 0), 0u) << v[16].name;
  EXPECT_EQ(v[22].name.rfind("fixed_s", 0), 0u) << v[22].name;
}

// The fixed agents' slide directions in front of a wall normal to ĝ = +y spread around ĝ: the
// four of the default set at about 0°, 90°, 180° and 270°, the next four between them.
TEST(Ensemble, MoreFixedAgentsFillTheGapsBetweenTheSlideDirections) {
  const std::vector<AgentConfig> v = multi_ensemble(16 + 4 * 7);
  std::vector<double> angles;
  for (const AgentConfig& a : v)
    if (a.heuristic == HeuristicId::fixed) {
      const Vec3<float> u = heuristics::FixedCurrent::agent_vector<float>(a.params.seed);
      double deg = std::atan2(-double(u.z), -double(u.x)) * 180.0 / 3.14159265358979323846;
      angles.push_back(deg < 0 ? deg + 360 : deg);
    }
  ASSERT_EQ(angles.size(), 8u);
  const double want[] = {180, 0, 90, 270, 45, 225, 135, 315};
  for (std::size_t i = 0; i < 8; ++i) {
    double d = std::fabs(angles[i] - want[i]);
    d = std::min(d, 360 - d);
    EXPECT_LT(d, i < 4 ? 10.0 : 1.0) << "fixed agent " << i << " at " << angles[i] << "°";
  }
}

TEST(Ensemble, AHundredAndTwentyEightAgentsPlanACycle) {
  PlannerSettings ps;
  ps.steps = 20;
  Planner p(multi_ensemble(128), ps, exec::cpu_grid);
  world::Box wall;
  wall.size = {1.0f, 0.16f, 1.0f};
  p.set_world(world::make_snapshot(world::sample(wall, 0.05f)));
  AgentState s;
  s.pose = Motorf::from_translation({0, -0.6f, 0});
  const PlanResult& r = p.plan(s, Motorf::from_translation({0, 2, 0}));
  ASSERT_EQ(r.rollouts.agents, 128);
  ASSERT_GE(r.best, 0);
  ASSERT_LT(r.best, 128);
  for (int a = 0; a < r.rollouts.agents; ++a) EXPECT_TRUE(std::isfinite(r.rollouts.costs[a].total)) << p.agents()[a].name;
}

}  // namespace
}  // namespace gmapp::planner
