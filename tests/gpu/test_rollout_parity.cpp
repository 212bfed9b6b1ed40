// The whole-rollout kernel (exec::cuda in the planner) against the CPU planner, step by step and
// whole trajectories (rollout_check.hpp), in every scene and launch shape (label gpu).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/scene.hpp"
#include "gmapp/planner/planner.hpp"
#include "gmapp/world/primitives.hpp"
#include "gpu_support.hpp"
#include "rollout_check.hpp"

namespace gmapp::exec::test_gpu {
namespace {

// A small wall of 2 cm spheres 0.4 m in front of four agents of the heuristics whose lists carry
// something beside the sphere (neighbour offsets, the random sphere term) and two that do not,
// 40 steps: small enough for compute-sanitizer racecheck, which `gpu-check sanitize` runs each
// shape under (the list gather, the list loop and the cluster's exchange over real spheres): the
// planned blocks, one block an agent (block barriers only), ranks walking the grid beside the
// lists, and one launch a cluster size, each on its own stream.
struct SmallWorldShape {
  const char* name;
  RolloutOptions options;
};
RolloutOptions small_world_options(int blocks, unsigned walk, std::vector<int> plan) {
  RolloutOptions o;
  o.blocks_per_agent = blocks;
  o.walk_ranks = walk;
  o.blocks_plan = std::move(plan);
  return o;
}
void PrintTo(const SmallWorldShape& s, std::ostream* os) { *os << s.name; }  // the test's name, not its bytes
class GpuSmallWorld : public ::testing::TestWithParam<SmallWorldShape> {};

TEST_P(GpuSmallWorld, RolloutInASmallWorldStepsLikeTheCpu) {
  GMAPP_NEED_GPU();
  world::Box wall;
  wall.size = {0.4f, 0.08f, 0.4f};
  wall.pose = Motorf::from_translation({0.0f, 0.4f, 0.0f});
  const auto snap = world::make_snapshot(world::sample(wall, 0.02f));
  ASSERT_GT(snap->size(), 100u);
  std::vector<planner::AgentConfig> agents;
  for (const planner::AgentConfig& a : planner::multi_ensemble())
    if (a.name == "apf_large" || a.name == "mfi_large" || a.name == "obstacle_large" || a.name == "random_large")
      agents.push_back(a);
  ASSERT_EQ(agents.size(), 4u);
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  check_rollouts(
      {"small wall", snap, Motorf::from_translation({0.05f, 0.0f, 0.02f}), Motorf::from_translation({0.0f, 1.0f, 0.0f}), 40},
      agents, conditioned, cuda, GetParam().options);
  EXPECT_EQ(steps_checked, 4 * 39);
}

INSTANTIATE_TEST_SUITE_P(Shapes, GpuSmallWorld,
                         ::testing::Values(SmallWorldShape{"planned", {}},
                                           SmallWorldShape{"one_block", small_world_options(1, 0, {})},
                                           SmallWorldShape{"walking_ranks", small_world_options(0, 0x5555, {})},
                                           SmallWorldShape{"mixed_plan", small_world_options(0, 0, {16, 8, 4, 2})}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Gpu, RolloutKernelMatchesTheCpuPlanner) {
  GMAPP_NEED_GPU();
  check_every_scene(cuda, "");
}

// exec::Policy::fast_math: the kernel with FMA contraction and approximate division and square
// root, held to the same step-by-step and whole-trajectory bounds as the IEEE build.
TEST(Gpu, FastMathRolloutsMatchTheCpuPlanner) {
  GMAPP_NEED_GPU();
  check_every_scene(cuda.with_fast_math(), "fast math: ");
}

// Other launch shapes held to the same bounds, every scene: threads a block and a smaller Verlet
// skin (whose lists overflow and rebuild differently), in the IEEE and the fast build. A
// 256-thread run of these found the walk over the wrong box (below).
struct LaunchShape {
  const char* name;
  int threads;
  float skin;
  bool fast;
};
void PrintTo(const LaunchShape& s, std::ostream* os) { *os << s.name; }
class GpuLaunchShapes : public ::testing::TestWithParam<LaunchShape> {};

TEST_P(GpuLaunchShapes, EverySceneStepsLikeTheCpu) {
  GMAPP_NEED_GPU();
  const LaunchShape& k = GetParam();
  RolloutOptions o;
  o.threads = k.threads;
  o.skin = k.skin;
  check_every_scene(cuda.with_fast_math(k.fast), (std::string(k.name) + ": ").c_str(), o);
}

INSTANTIATE_TEST_SUITE_P(Shapes, GpuLaunchShapes,
                         ::testing::Values(LaunchShape{"t384_skin0p1", 384, 0.1f, false},
                                           LaunchShape{"t256_skin0p1", 256, 0.1f, false},
                                           LaunchShape{"t512_skin0p1_fast", 512, 0.1f, true},
                                           LaunchShape{"t384_skin0p1_fast", 384, 0.1f, true},
                                           LaunchShape{"t256_skin0p1_fast", 256, 0.1f, true}),
                         [](const auto& info) { return std::string(info.param.name); });

// Lists gathered ahead of the agents along their velocity (RolloutOptions::lead for all; the tuner
// may choose it per agent): every step of every scene still steps like the CPU
// planner, since the rebuild test keeps each list a superset of the spheres within reach; in the
// IEEE and the fast build.
TEST(Gpu, RolloutListsGatheredAheadStepLikeTheCpu) {
  GMAPP_NEED_GPU();
  RolloutOptions ahead;
  ahead.lead = 0.75f;
  check_every_scene(cuda, "lists 0.75 skin ahead: ", ahead);
  check_every_scene(cuda.with_fast_math(), "lists 0.75 skin ahead, fast math: ", ahead);
  // The option reaches the agents and fixes their leads for the tuning, which says so.
  const eval::Scene scene = eval::builtin_scene("complex");
  planner::PlannerSettings ps;
  ps.gpu = ahead;
  planner::Planner tuned(planner::multi_ensemble(), ps, cuda.with_tuning());
  tuned.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  tuned.plan(planner::AgentState{Motorf(Rotor<float>(), scene.start.translation), Twist<float>()}, scene.goal);
  EXPECT_NE(tuned.tuning().find(" leads 0.75,0.75,"), std::string::npos) << tuned.tuning();
}

// exec::Policy::tune: the first plan() times other plans of blocks an agent and other skins and
// keeps the fastest (tune_rollouts). The rollouts under what it chose are held to the bounds of
// the automatic plan's; a later plan() does not tune again and repeats the same bits.
TEST(Gpu, TunedRolloutsMatchTheCpuPlanner) {
  GMAPP_NEED_GPU();
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  for (const char* scene : {"cluttered", "complex"})
    for (const exec::Policy& p : {cuda.with_tuning(), cuda.with_fast_math().with_tuning()})
      check_scene(scene, planner::multi_ensemble(), conditioned, p);
  EXPECT_LE(switch_steps * 200, steps_checked) << "more than 0.5% of the steps sit at a force switch";

  const eval::Scene scene = eval::builtin_scene("complex");
  planner::Planner gpu(planner::multi_ensemble(), planner::PlannerSettings{}, cuda.with_tuning());
  gpu.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  planner::AgentState s;
  s.pose = scene.start;
  EXPECT_TRUE(gpu.tuning().empty());
  const planner::Rollouts first = gpu.plan(s, scene.goal).rollouts;
  const std::string line = gpu.tuning();
  EXPECT_EQ(line.rfind("tuning: blocks ", 0), 0u) << line;
  EXPECT_NE(line.find(" skins "), std::string::npos) << line;
  std::printf("[ rollout ] %s\n", line.c_str());
  const planner::Rollouts again = gpu.plan(s, scene.goal).rollouts;
  EXPECT_EQ(gpu.tuning(), line);
  ASSERT_EQ(first.poses.size(), again.poses.size());
  EXPECT_EQ(std::memcmp(first.poses.data(), again.poses.data(), first.poses.size() * sizeof(Motorf)), 0);
  EXPECT_EQ(std::memcmp(first.clearance.data(), again.clearance.data(), first.clearance.size() * sizeof(float)), 0);

  // Planner::tune runs it ahead of the first plan(), once.
  planner::Planner early(planner::multi_ensemble(), planner::PlannerSettings{}, cuda.with_tuning());
  early.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  EXPECT_TRUE(early.tune_pending());
  const std::string ahead = early.tune(s, scene.goal);
  EXPECT_FALSE(early.tune_pending());
  EXPECT_EQ(ahead.rfind("tuning: blocks ", 0), 0u) << ahead;
  early.plan(s, scene.goal);
  EXPECT_EQ(early.tuning(), ahead);

  // What the options fix, the tuning leaves: with both fixed, nothing is tuned.
  planner::PlannerSettings fixed_settings;
  fixed_settings.gpu.blocks_per_agent = 4;
  fixed_settings.gpu.skin = 0.2f;
  planner::Planner fixed(planner::multi_ensemble(), fixed_settings, cuda.with_tuning());
  fixed.set_world(world::make_snapshot(eval::sample_scene(scene, 0.0f)));
  fixed.plan(s, scene.goal);
  EXPECT_NE(fixed.tuning().find("nothing to tune"), std::string::npos) << fixed.tuning();
}

// A block whose Verlet list overflows walks the grid while the other blocks of its cluster read
// their lists: the shares must still partition the spheres (each counted once). On the H100 a
// 256-thread run of the test above failed in the complex scene (mfi_large, a 2.8 N force gap
// where the force is continuous) when the walk took the box around the agent and the lists the
// box, larger by the skin, around where they were gathered. RolloutOptions::walk_ranks makes ranks
// walk every step. A walk over the gather's box visits a thread's spheres in its list's order,
// so in the IEEE build the rollouts are the same bits whichever ranks walk, for clusters of 2, 8
// and 16 blocks and every block size; the fast build (contraction may round the two paths'
// arithmetic differently) is checked step by step against the CPU as above.
TEST(Gpu, RolloutBlocksMixingListsAndGridWalksCountEverySphereOnce) {
  GMAPP_NEED_GPU();
  const auto agents = planner::multi_ensemble();
  for (const char* scene : {"complex", "trap"})
    for (int blocks : {2, 8, 16})
      for (int threads : {512, 384, 256}) {
        const planner::Rollouts lists = gpu_rollouts_with({blocks, threads, false, 0u}, agents, scene);
        for (unsigned walk : {0x5555u, 0xffffu}) {
          const planner::Rollouts mixed = gpu_rollouts_with({blocks, threads, false, walk}, agents, scene);
          const std::string what = std::string(scene) + ", blocks " + std::to_string(blocks) + ", threads " +
                                   std::to_string(threads) + ", walking ranks " + std::to_string(walk);
          ASSERT_EQ(mixed.poses.size(), lists.poses.size()) << what;
          std::size_t differ = 0;
          for (std::size_t i = 0; i < lists.poses.size(); ++i)
            differ += std::memcmp(&lists.poses[i], &mixed.poses[i], sizeof(Motorf)) != 0 ||
                      std::memcmp(&lists.twists[i], &mixed.twists[i], sizeof(Twist<float>)) != 0 ||
                      std::memcmp(&lists.clearance[i], &mixed.clearance[i], sizeof(float)) != 0;
          EXPECT_EQ(differ, 0u) << what << ": samples that differ from the rollouts with every block reading its list";
        }
      }
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  RolloutOptions walking;
  walking.walk_ranks = 0x55;
  for (const char* scene : {"complex", "trap"}) check_scene(scene, agents, conditioned, cuda.with_fast_math(), walking);
  std::printf("[ rollout ] mixed lists and walks, fast math: %d of %d steps at a force switch\n", switch_steps, steps_checked);
  EXPECT_LE(switch_steps * 200, steps_checked) << "fast math: more than 0.5% of the steps sit at a force switch";
}

// The lists' size (RolloutOptions::list_slots) decides only which blocks overflow and walk the
// grid instead (the walk visits a thread's spheres in its list's order): in the IEEE build the
// rollouts are the same bits with the fewest slots (most agents' lists overflow at 2 blocks an
// agent) as with as many as the device allows, for heuristics with extras beside each sphere and
// those that list spheres in both halves. A size beyond the device's shared memory is refused.
TEST(Gpu, RolloutListSizeChangesNoBits) {
  GMAPP_NEED_GPU();
  const auto agents = planner::multi_ensemble();
  for (const char* scene : {"complex", "bookshelf"})
    for (int blocks : {1, 2, 8}) {
      const planner::Rollouts most = gpu_rollouts_with({blocks, 384, false}, agents, scene);
      for (int slots : {512, 2048}) {
        KernelShape small{blocks, 384, false};
        small.list_slots = slots;
        const planner::Rollouts r = gpu_rollouts_with(small, agents, scene);
        const std::string what =
            std::string(scene) + ", blocks " + std::to_string(blocks) + ", list slots " + std::to_string(slots);
        ASSERT_EQ(r.poses.size(), most.poses.size()) << what;
        std::size_t differ = 0;
        for (std::size_t i = 0; i < most.poses.size(); ++i)
          differ += std::memcmp(&most.poses[i], &r.poses[i], sizeof(Motorf)) != 0 ||
                    std::memcmp(&most.clearance[i], &r.clearance[i], sizeof(float)) != 0;
        EXPECT_EQ(differ, 0u) << what << ": samples that differ from the rollouts with the largest lists";
      }
    }
  KernelShape huge;
  huge.list_slots = 65536;  // 2 MB of shared memory a block: no device has it
  EXPECT_THROW(gpu_rollouts_with(huge, agents, "trap"), Error);
}

// Agents of different cluster sizes run in one launch a size, each on its own stream. An agent's
// rollout depends on its own cluster size only: those of the agents whose size did not change are
// the same bits as with one size for all (which catches a launch running the wrong agents or
// writing another's samples), and the others still step like the CPU planner. Also the automatic
// plan for the benchmark's 11 agents (on an H100: clusters of 16 for the six of reach 1 m, 4 and 8
// for the others) in every scene.
TEST(Gpu, RolloutAgentsOfMixedClusterSizesStepLikeTheCpu) {
  GMAPP_NEED_GPU();
  const auto agents = planner::multi_ensemble();
  ASSERT_EQ(agents.size(), 16u);
  const std::vector<int> mixed = {8, 16, 8, 4, 8, 2, 8, 1, 8, 16, 8, 4, 8, 2, 8, 1};
  for (const char* scene : {"complex", "trap"}) {
    const planner::Rollouts uniform = gpu_rollouts_with({8, 384, false}, agents, scene);
    const planner::Rollouts m = gpu_rollouts_with({0, 384, false, 0u, mixed}, agents, scene);
    ASSERT_EQ(m.poses.size(), uniform.poses.size());
    const std::size_t steps = uniform.poses.size() / agents.size();
    std::size_t differ = 0, moved = 0, odd_differ = 0;
    for (std::size_t a = 0; a < agents.size(); ++a)
      for (std::size_t k = 0; k < steps; ++k) {
        const std::size_t i = a * steps + k;
        const bool d = std::memcmp(&uniform.poses[i], &m.poses[i], sizeof(Motorf)) != 0 ||
                       std::memcmp(&uniform.clearance[i], &m.clearance[i], sizeof(float)) != 0;
        (a % 2 == 0 ? differ : odd_differ) += d;
      }
    // Another cluster size partitions an agent's spheres differently, so its float sums round
    // differently somewhere: were the plan not applied, nothing would differ.
    EXPECT_GT(odd_differ, 0u) << scene
                              << ": the agents given other cluster sizes are the uniform plan's bits (plan not applied?)";
    for (std::size_t a = 0; a < agents.size(); ++a)
      moved += norm(m.pose(static_cast<int>(a), static_cast<int>(steps) - 1).translation -
                    m.pose(static_cast<int>(a), 0).translation) > 1e-3f;
    EXPECT_EQ(differ, 0u) << scene << ": samples of the 8-block agents that differ from the uniform plan's";
    EXPECT_EQ(moved, agents.size()) << scene << ": agents that did not move";
  }
  switch_steps = steps_checked = 0;
  std::vector<int> conditioned(kHeuristicCount, 0);
  RolloutOptions plan;
  plan.blocks_plan = mixed;
  for (const char* scene : {"complex", "trap", "cluttered"}) check_scene(scene, agents, conditioned, cuda, plan);
  const std::vector<planner::AgentConfig> eleven(agents.begin(), agents.begin() + 11);
  for (const char* scene : {"trap", "opening", "opening2", "cluttered", "complex"}) check_scene(scene, eleven, conditioned);
  std::printf("[ rollout ] mixed cluster sizes: %d of %d steps at a force switch\n", switch_steps, steps_checked);
  EXPECT_LE(switch_steps * 200, steps_checked) << "mixed cluster sizes: more than 0.5% of the steps sit at a force switch";
}

}  // namespace
}  // namespace gmapp::exec::test_gpu
