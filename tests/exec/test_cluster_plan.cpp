// The CUDA rollout kernel's plan of blocks an agent (src/exec/cluster_plan.hpp): host code, tested
// here without a GPU against the cluster slots the H100 reported (cudaOccupancyMaxActiveClusters
// for the 384-thread kernel, 2026-12-13: 7, 15 and 30 clusters of 16, 8 and 4 blocks).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "cluster_plan.hpp"
#include "gmapp/core/error.hpp"

namespace {
using gmapp::exec::detail::balanced_plan;
using gmapp::exec::detail::ClusterSlots;
using gmapp::exec::detail::one_wave;

ClusterSlots h100() {
  ClusterSlots s;
  s.of[0] = 7;
  s.of[1] = 15;
  s.of[2] = 30;
  s.of[3] = 66;
  s.of[4] = 132;
  return s;
}
double volume(double reach) {  // the rollout kernel's work model: (reach + r_a + skin)³
  const double r = reach + 0.02 + 0.2;
  return r * r * r;
}
int sum(const std::vector<int>& v) { return std::accumulate(v.begin(), v.end(), 0); }

// The benchmark's 11 agents (MULTI's first: six of reach 1 m at even places, five of 0.3 m, one of
// them 0.33 m): clusters of 16 for the six, and the 24 blocks one wave leaves for the others.
TEST(ClusterPlan, BenchmarkAgentsGetSixteenBlocksForTheLargeReach) {
  const std::vector<double> w = {volume(1.0), volume(0.33), volume(1.0), volume(0.3), volume(1.0), volume(0.3),
                                 volume(1.0), volume(0.3), volume(1.0), volume(0.3), volume(1.0)};
  const std::vector<int> plan = balanced_plan(w, h100());
  EXPECT_EQ(plan, (std::vector<int>{16, 8, 16, 4, 16, 4, 16, 4, 16, 4, 16}));
  EXPECT_TRUE(one_wave(plan, h100()));
  EXPECT_EQ(sum(plan), 120);
}

// The plans the H100 and H200 ran in two waves (measured slower than 8 blocks each) are refused;
// those that ran in one are accepted.
TEST(ClusterPlan, OneWaveCountsTheSlotsBigClustersLeave) {
  const ClusterSlots s = h100();
  EXPECT_TRUE(one_wave({16, 4, 16, 4, 16, 4, 16, 4, 16, 4, 16}, s));   // 116 blocks
  EXPECT_TRUE(one_wave({16, 2, 16, 2, 16, 2, 16, 2, 16, 2, 16}, s));   // 106
  EXPECT_FALSE(one_wave({16, 4, 16, 8, 16, 4, 16, 8, 16, 4, 16}, s));  // 124 blocks: 31 slots of 4
  EXPECT_FALSE(one_wave({16, 8, 16, 8, 16, 4, 16, 8, 16, 4, 16}, s));  // 128
  EXPECT_FALSE(one_wave({16, 8, 16, 8, 16, 8, 16, 8, 16, 8, 16}, s));  // 136 > 132 SMs
  EXPECT_FALSE(one_wave(std::vector<int>(8, 16), s));                 // 8 clusters of 16, 7 slots
  EXPECT_FALSE(one_wave(std::vector<int>(16, 8), s));                 // 16 clusters of 8, 15 slots
  EXPECT_TRUE(one_wave(std::vector<int>(15, 8), s));
  EXPECT_TRUE(one_wave(std::vector<int>(132, 1), s));
  EXPECT_FALSE(one_wave(std::vector<int>(133, 1), s));
}

// Agents of equal work get equal blocks, as many as one wave holds for all of them.
TEST(ClusterPlan, EqualAgentsGetEqualBlocks) {
  struct Case {
    int agents, blocks;
  };
  for (const Case c : {Case{1, 16}, Case{7, 16}, Case{8, 8}, Case{11, 8}, Case{15, 8}, Case{16, 4}, Case{33, 2}, Case{64, 2},
                       Case{132, 1}}) {
    const std::vector<int> plan = balanced_plan(std::vector<double>(static_cast<std::size_t>(c.agents), 1.0), h100());
    EXPECT_EQ(plan, std::vector<int>(static_cast<std::size_t>(c.agents), c.blocks)) << c.agents << " agents";
    EXPECT_TRUE(one_wave(plan, h100())) << c.agents << " agents";
  }
  // More agents than SMs: one block each (a second wave cannot be avoided).
  EXPECT_EQ(balanced_plan(std::vector<double>(200, 1.0), h100()), std::vector<int>(200, 1));
  EXPECT_TRUE(balanced_plan({}, h100()).empty());
}

TEST(ClusterPlan, BadWorkIsAnError) {
  for (const double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()})
    EXPECT_THROW(balanced_plan({1.0, bad}, h100()), gmapp::Error) << bad;
}

// Without non-portable clusters (no slots of 16) no agent gets more than 8 blocks; and a light
// agent is not given blocks past a quarter of the slowest agent's work a block.
TEST(ClusterPlan, CapsAndTheQuarterRule) {
  ClusterSlots no16 = h100();
  no16.of[0] = 0;
  const std::vector<int> plan = balanced_plan({volume(1.0), volume(1.0), volume(0.3)}, no16);
  // The light agent (0.14) doubles while its work a block is at least a quarter of 1.82 / 8 = 0.23:
  // at 2 blocks 0.070 is, at 4 blocks 0.035 is not.
  EXPECT_EQ(plan, (std::vector<int>{8, 8, 4}));
  // MULTI's 16 agents: ten of reach 1 m cannot all have 16 (7 slots): 8 each, and the light ones 4.
  std::vector<double> w;
  for (int i = 0; i < 12; ++i) w.push_back(volume(i % 2 == 0 ? 1.0 : (i == 1 ? 0.33 : 0.3)));
  for (int i = 0; i < 4; ++i) w.push_back(volume(1.0));
  const std::vector<int> multi = balanced_plan(w, h100());
  for (std::size_t i = 0; i < w.size(); ++i) EXPECT_EQ(multi[i], w[i] > 1.0 ? 8 : 4) << "agent " << i;
  EXPECT_TRUE(one_wave(multi, h100()));
}

}  // namespace
