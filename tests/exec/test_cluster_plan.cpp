// The CUDA rollout kernel's plan of blocks an agent (src/exec/cluster_plan.hpp): host code, tested
// here without a GPU against the cluster slots the H100 reported (cudaOccupancyMaxActiveClusters
// for the 384-thread kernel: 7, 15 and 30 clusters of 16, 8 and 4 blocks;
// docs/lab/2026-12-13-rollout-sessions.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "cluster_plan.hpp"
#include "gmapp/core/error.hpp"

namespace {
using gmapp::exec::detail::balanced_plan;
using gmapp::exec::detail::ClusterSlots;
using gmapp::exec::detail::describe;
using gmapp::exec::detail::one_wave;
using gmapp::exec::detail::RolloutConfig;
using gmapp::exec::detail::RolloutTiming;
using gmapp::exec::detail::tune_moves;
using gmapp::exec::detail::tune_rollouts;
using gmapp::exec::detail::TuneOptions;

/// Clusters of 16, 8, 4, 2 and 1 blocks resident at once.
ClusterSlots slots(int of16, int of8, int of4, int of2, int of1) {
  ClusterSlots s;
  s.of[0] = of16;
  s.of[1] = of8;
  s.of[2] = of4;
  s.of[3] = of2;
  s.of[4] = of1;
  return s;
}
ClusterSlots h100() { return slots(7, 15, 30, 66, 132); }
double volume(double reach) {  // the rollout kernel's work model: (reach + r_a + skin)³
  const double r = reach + 0.02 + 0.2;
  return r * r * r;
}
int sum(const std::vector<int>& v) { return std::accumulate(v.begin(), v.end(), 0); }

// The benchmark's 11 agents (MULTI's first: six of reach 1 m at even places, five of 0.3 m, one of
// them 0.33 m): clusters of 16 for the six, and the 24 blocks one wave leaves for the others.
TEST(ClusterPlan, BenchmarkAgentsGetSixteenBlocksForTheLargeReach) {
  const std::vector<double> w = {volume(1.0), volume(0.33), volume(1.0), volume(0.3), volume(1.0), volume(0.3),
                                 volume(1.0), volume(0.3),  volume(1.0), volume(0.3), volume(1.0)};
  const std::vector<int> plan = balanced_plan(w, h100());
  EXPECT_EQ(plan, (std::vector<int>{16, 8, 16, 4, 16, 4, 16, 4, 16, 4, 16}));
  EXPECT_TRUE(one_wave(plan, h100()));
  EXPECT_EQ(sum(plan), 120);
}

// The plans the H100 and H200 ran in two waves (measured slower than 8 blocks each) are refused;
// those that ran in one are accepted.
TEST(ClusterPlan, OneWaveCountsTheSlotsBigClustersLeave) {
  const ClusterSlots s = h100();
  EXPECT_TRUE(one_wave({16, 4, 16, 4, 16, 4, 16, 4, 16, 4, 16}, s));  // 116 blocks
  EXPECT_TRUE(one_wave({16, 2, 16, 2, 16, 2, 16, 2, 16, 2, 16}, s));  // 106
  EXPECT_FALSE(one_wave({16, 4, 16, 8, 16, 4, 16, 8, 16, 4, 16}, s));  // 124 blocks: 31 slots of 4
  EXPECT_FALSE(one_wave({16, 8, 16, 8, 16, 4, 16, 8, 16, 4, 16}, s));  // 128
  EXPECT_FALSE(one_wave({16, 8, 16, 8, 16, 8, 16, 8, 16, 8, 16}, s));  // 136 > 132 SMs
  EXPECT_FALSE(one_wave(std::vector<int>(8, 16), s));  // 8 clusters of 16, 7 slots
  EXPECT_FALSE(one_wave(std::vector<int>(16, 8), s));  // 16 clusters of 8, 15 slots
  EXPECT_TRUE(one_wave(std::vector<int>(15, 8), s));
  EXPECT_TRUE(one_wave(std::vector<int>(132, 1), s));
  EXPECT_FALSE(one_wave(std::vector<int>(133, 1), s));
}

// Agents of equal work get equal blocks, as many as one wave holds for all of them.
TEST(ClusterPlan, EqualAgentsGetEqualBlocks) {
  struct Case {
    int agents, blocks;
  };
  for (const Case c :
       {Case{1, 16}, Case{7, 16}, Case{8, 8}, Case{11, 8}, Case{15, 8}, Case{16, 4}, Case{33, 2}, Case{64, 2}, Case{132, 1}}) {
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

// ---- the rollout tuner (tune_moves, tune_rollouts) ------------------------------------------------

RolloutConfig config(std::vector<int> blocks, float skin = 0.2f) {
  RolloutConfig c;
  c.skin.assign(blocks.size(), skin);
  c.blocks = std::move(blocks);
  return c;
}

// The benchmark's automatic plan, with the loops measured for the fast build at 100k (cycles a
// step, docs/lab/2026-12-13-rollout-sessions.md): obstacle_small (agent 7, 4 blocks) is the
// slowest. Doubling it alone needs 31 slots of 4 (30 exist); the shortest loop that has blocks to
// give, apf_small (agent 1, 8 blocks), gives half of them.
TEST(TuneMoves, TheSlowestDoublesWithTheShortestLoopsGiving) {
  const RolloutConfig c = config({16, 8, 16, 4, 16, 4, 16, 4, 16, 4, 16});
  RolloutTiming t;
  t.agent = {3145, 2812, 3966, 3209, 3555, 3153, 3734, 4818, 4021, 3445, 4461};
  TuneOptions opt;
  const std::vector<RolloutConfig> moves = tune_moves(c, t, 7, h100(), opt);
  ASSERT_EQ(moves.size(), 4u);  // two ways to make room, then the skin up and down
  EXPECT_EQ(moves[0].blocks, (std::vector<int>{16, 4, 16, 4, 16, 4, 16, 8, 16, 4, 16}));
  EXPECT_EQ(moves[1].blocks, (std::vector<int>{8, 8, 16, 4, 16, 4, 16, 8, 16, 4, 16}));  // apf_large, the next shortest
  for (std::size_t m = 0; m < 2; ++m) {
    EXPECT_TRUE(one_wave(moves[m].blocks, h100())) << m;
    EXPECT_EQ(moves[m].skin, c.skin) << m;
  }
  EXPECT_EQ(moves[2].blocks, c.blocks);
  EXPECT_FLOAT_EQ(moves[2].skin[7], 0.3f);
  EXPECT_FLOAT_EQ(moves[3].skin[7], 0.1f);
  for (std::size_t i = 0; i < 11; ++i) {
    if (i != 7) {
      EXPECT_FLOAT_EQ(moves[2].skin[i], 0.2f) << i;
    }
  }
  // An agent at 16 blocks (the cap) has only its skins to try; without skins, nothing.
  EXPECT_EQ(tune_moves(c, t, 10, h100(), opt).size(), 2u);
  opt.skin = false;
  EXPECT_TRUE(tune_moves(c, t, 10, h100(), opt).empty());
  // Without block moves, only skins; the top skin only goes down.
  opt.skin = true;
  opt.blocks = false;
  RolloutConfig top = c;
  top.skin[7] = 0.3f;
  const std::vector<RolloutConfig> down = tune_moves(top, t, 7, h100(), opt);
  ASSERT_EQ(down.size(), 1u);
  EXPECT_FLOAT_EQ(down[0].skin[7], 0.2f);
}

// A model where an agent's loop is 1 + work / blocks and the rollouts take their slowest loop, on
// a chip of 24 SMs: the search moves blocks from the light agents to the heavy one until the
// loops are even, which is the best plan of this chip (B needs all of one 16-cluster slot).
ClusterSlots small_chip() { return slots(1, 3, 6, 12, 24); }
TEST(TuneRollouts, MovesBlocksToTheSlowestAgentUntilTheLoopsAreEven) {
  const std::vector<double> work = {16.0, 64.0, 8.0};
  int calls = 0;
  std::vector<RolloutConfig> measured;
  auto measure = [&](const RolloutConfig& c) {
    ++calls;
    for (const RolloutConfig& m : measured) EXPECT_FALSE(m.blocks == c.blocks && m.skin == c.skin) << "measured twice";
    measured.push_back(c);
    EXPECT_TRUE(one_wave(c.blocks, small_chip()));
    RolloutTiming t;
    for (std::size_t i = 0; i < work.size(); ++i) t.agent.push_back(1.0 + work[i] / c.blocks[i]);
    t.time = *std::max_element(t.agent.begin(), t.agent.end());
    return t;
  };
  const auto r = tune_rollouts(config({16, 4, 4}), small_chip(), TuneOptions{}, measure);
  EXPECT_EQ(r.config.blocks, (std::vector<int>{4, 16, 4}));
  EXPECT_DOUBLE_EQ(r.start.time, 17.0);
  EXPECT_DOUBLE_EQ(r.best.time, 5.0);
  EXPECT_EQ(r.accepted, 2);
  EXPECT_EQ(r.trials, calls);
  EXPECT_LE(r.trials, TuneOptions{}.max_trials);
}

// Skins alone (blocks fixed): the loop is shortest at the largest skin; a gain below min_gain is
// not taken; max_trials bounds the measurements.
TEST(TuneRollouts, SkinsAloneAndTheLimits) {
  auto measure_with = [](double at_01, double at_03) {
    return [=](const RolloutConfig& c) {
      RolloutTiming t;
      t.time = c.skin[0] < 0.15f ? at_01 : c.skin[0] > 0.25f ? at_03 : 10.0;
      t.agent = {t.time};
      return t;
    };
  };
  TuneOptions opt;
  opt.blocks = false;
  auto r = tune_rollouts(config({16}), small_chip(), opt, measure_with(12.0, 7.0));
  EXPECT_FLOAT_EQ(r.config.skin[0], 0.3f);
  EXPECT_EQ(r.trials, 2);  // the start and 0.3 (kept); the way back to 0.2 is the start, not measured again
  EXPECT_EQ(r.accepted, 1);
  r = tune_rollouts(config({16}), small_chip(), opt, measure_with(12.0, 9.96));  // 0.4 % faster: noise
  EXPECT_FLOAT_EQ(r.config.skin[0], 0.2f);
  EXPECT_EQ(r.accepted, 0);
  opt.max_trials = 1;
  r = tune_rollouts(config({16}), small_chip(), opt, measure_with(12.0, 7.0));
  EXPECT_FLOAT_EQ(r.config.skin[0], 0.2f);
  EXPECT_EQ(r.trials, 1);
}

TEST(TuneRollouts, BadStartsAndMeasurementsAreErrors) {
  auto measure = [](const RolloutConfig& c) {
    RolloutTiming t;
    t.time = 1.0;
    t.agent.assign(c.blocks.size(), 1.0);
    return t;
  };
  RolloutConfig c = config({4, 4});
  c.skin.pop_back();
  EXPECT_THROW(tune_rollouts(c, small_chip(), TuneOptions{}, measure), gmapp::Error);
  EXPECT_THROW(tune_rollouts(config({}), small_chip(), TuneOptions{}, measure), gmapp::Error);
  auto short_measure = [](const RolloutConfig&) {
    RolloutTiming t;
    t.time = 1.0;
    t.agent = {1.0};
    return t;
  };
  EXPECT_THROW(tune_rollouts(config({4, 4}), small_chip(), TuneOptions{}, short_measure), gmapp::Error);
}

// The lists' lead (TuneOptions::lead): one more move an agent, its lead switched between 0 and
// lead_ahead, after the blocks and skins; the tuner keeps it only for the agent it speeds up, and
// describe names the leads only where one is set. A start without leads has none for every agent.
TEST(TuneMoves, TheLeadIsSwitchedWhereAsked) {
  const RolloutConfig c = config({16, 4});
  RolloutTiming t;
  t.agent = {10.0, 5.0};
  TuneOptions opt;
  EXPECT_EQ(tune_moves(c, t, 0, h100(), opt).size(), 2u);  // skins only: the lead is off by default
  opt.lead = true;
  const std::vector<RolloutConfig> moves = tune_moves(c, t, 0, h100(), opt);
  ASSERT_EQ(moves.size(), 3u);
  EXPECT_EQ(moves[2].blocks, c.blocks);
  EXPECT_EQ(moves[2].skin, c.skin);
  EXPECT_EQ(moves[2].lead, (std::vector<float>{0.75f, 0.0f}));
  const std::vector<RolloutConfig> back = tune_moves(moves[2], t, 0, h100(), opt);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].lead, (std::vector<float>{0.0f, 0.0f}));
  EXPECT_EQ(describe(c), "16,4 skins 0.2,0.2");
  EXPECT_EQ(describe(moves[2]), "16,4 skins 0.2,0.2 leads 0.75,0");
  EXPECT_EQ(describe(back[2]), "16,4 skins 0.2,0.2");
}

TEST(TuneRollouts, KeepsALeadOnlyWhereItIsFaster) {
  // Agent 0's loop falls with a lead, agent 1's rises; the rollouts take the slowest loop.
  auto measure = [](const RolloutConfig& c) {
    RolloutTiming t;
    const float l0 = c.lead.empty() ? 0.0f : c.lead[0], l1 = c.lead.empty() ? 0.0f : c.lead[1];
    t.agent = {l0 > 0.0f ? 7.0 : 10.0, l1 > 0.0f ? 9.0 : 6.0};
    t.time = std::max(t.agent[0], t.agent[1]);
    return t;
  };
  TuneOptions opt;
  opt.blocks = false;
  opt.skin = false;
  opt.lead = true;
  const auto r = tune_rollouts(config({16, 16}), small_chip(), opt, measure);
  EXPECT_EQ(r.config.lead, (std::vector<float>{0.75f, 0.0f}));
  EXPECT_DOUBLE_EQ(r.best.time, 7.0);
  EXPECT_EQ(r.accepted, 1);
  EXPECT_EQ(r.start.time, 10.0);
  EXPECT_EQ(r.trials, 3);  // the start, agent 0's lead (kept), agent 1's; agent 0's way back is the start, not measured again
  // Where no lead helps, none is kept, and the result still has a lead for every agent.
  auto never = [](const RolloutConfig& c) {
    RolloutTiming t;
    const bool any = std::any_of(c.lead.begin(), c.lead.end(), [](float l) { return l != 0.0f; });
    t.agent = {any ? 11.0 : 10.0, 6.0};
    t.time = t.agent[0];
    return t;
  };
  const auto none = tune_rollouts(config({16, 16}), small_chip(), opt, never);
  EXPECT_EQ(none.config.lead, (std::vector<float>{0.0f, 0.0f}));
  EXPECT_EQ(none.accepted, 0);
  // A lead tried beyond one skin would leave a fresh list short of the reach behind the agent.
  TuneOptions far = opt;
  far.lead_ahead = 1.5f;
  EXPECT_THROW(tune_rollouts(config({16, 16}), small_chip(), far, measure), gmapp::Error);
  // A start's leads must be none or one an agent.
  RolloutConfig bad = config({16, 16});
  bad.lead = {0.5f};
  EXPECT_THROW(tune_rollouts(bad, small_chip(), opt, measure), gmapp::Error);
}

// A start that needs two waves (more agents than SMs, or a plan forced so: here two clusters of 16
// on a chip with one slot of 16, blocks fixed) is measured and its skins tuned, not refused.
TEST(TuneRollouts, AStartOfTwoWavesIsTunedNotRefused) {
  auto measure = [](const RolloutConfig& c) {
    RolloutTiming t;
    t.agent = {c.skin[0] > 0.25f ? 5.0 : 10.0, 8.0};
    t.time = 100.0 + std::max(t.agent[0], t.agent[1]);
    return t;
  };
  TuneOptions opt;
  opt.blocks = false;
  const auto r = tune_rollouts(config({16, 16}), small_chip(), opt, measure);
  EXPECT_EQ(r.config.blocks, (std::vector<int>{16, 16}));
  EXPECT_FLOAT_EQ(r.config.skin[0], 0.3f);
  EXPECT_DOUBLE_EQ(r.best.time, 108.0);
}

}  // namespace
