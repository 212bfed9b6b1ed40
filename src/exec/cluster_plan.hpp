// How many blocks (a thread-block cluster) each agent of the CUDA rollout kernel gets (private).
// Host code only, so that the rule is unit-tested where there is no GPU.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace gmapp::exec::detail {

/// Clusters of 16, 8, 4, 2 and 1 blocks that can be resident at once (cudaOccupancyMaxActiveClusters
/// for the kernel; the last is blocks an SM times SMs). 0 clusters of 16: no non-portable clusters.
struct ClusterSlots {
  int of[5] = {0, 0, 0, 0, 0};  ///< of[e]: clusters of 16 >> e blocks
};

/// True where the plan (blocks an agent, each 1, 2, 4, 8 or 16) can run in one wave: for every
/// cluster size s, its clusters of s blocks or more, counted in units of s, fit in the clusters of s
/// that can be resident (a cluster lives in one GPC: clusters of 16 fragment what is left for the
/// smaller ones, which a count of SMs alone would miss).
bool one_wave(const std::vector<int>& plan, const ClusterSlots& slots);

/// The blocks of each agent, from work[i] > 0 (the agent's sphere work a step, in any unit; an
/// Error for a work that is not finite and positive).
/// First the least τ such that every work[i] / blocks[i] ≤ τ, blocks a power of two up to 16 (8
/// where slots.of[0] is 0), and the plan runs in one wave; then what is left goes to the agents of
/// the most work a block, a tier of equal work (within 10 %) at a time, doubling, while a tier's
/// work a block is at least a quarter of the slowest agent's: the step's skeleton does not shrink
/// with the blocks, so a light agent given just enough blocks by τ would become the slowest; past
/// a quarter its blocks would not shorten the cycle. A tier is doubled whole or not at all
/// (promoting part of one would not shorten the cycle, which waits for its slowest agent), and a
/// tier that cannot double keeps its blocks. More agents than one-block slots: one block each.
std::vector<int> balanced_plan(const std::vector<double>& work, const ClusterSlots& slots);

/// What the rollout tuner chooses for each agent: its blocks (1, 2, 4, 8 or 16), its Verlet
/// skin (m) and its list's lead (in skins: how far ahead along its velocity the list is gathered;
/// empty = none for every agent).
struct RolloutConfig {
  std::vector<int> blocks;
  std::vector<float> skin;
  std::vector<float> lead;
};
/// One measurement of a configuration: the rollouts' time (any unit, lower is better; the tuner
/// compares only) and each agent's step loop (cycles, or any unit: it orders the agents).
struct RolloutTiming {
  double time = 0.0;
  std::vector<double> agent;
};
struct TuneOptions {
  bool blocks = true;  ///< move blocks between agents
  bool skin = true;  ///< change the agents' skins
  std::vector<float> skins{0.1f, 0.2f, 0.3f};  ///< the skins tried, ascending
  bool lead = false;  ///< try the agents' lists gathered ahead (lead_ahead) or around them (0)
  float lead_ahead = 0.75f;  ///< the lead tried, in skins: (0, 1] (an Error otherwise)
  int max_trials = 40;  ///< configurations measured at most, the start included
  double min_gain = 0.005;  ///< a move is kept where it is faster by this fraction
  int agents_a_round = 3;  ///< the slowest agents whose moves are tried, slowest first
};
struct TuneResult {
  RolloutConfig config;
  RolloutTiming start, best;
  int trials = 0;  ///< configurations measured
  int accepted = 0;  ///< moves kept
};

/// The moves of agent i from `c` (measured as `t`), the most promising first: its blocks doubled,
/// with, where the doubled plan does not run in one wave, the agents of the shortest loops halved
/// one at a time (at most three) until it does; then its skin one step up and one step down
/// (options.skins); then (options.lead) its lead switched between 0 and options.lead_ahead. Every
/// plan whose blocks it changed runs in one wave.
std::vector<RolloutConfig> tune_moves(const RolloutConfig& c, const RolloutTiming& t, std::size_t i, const ClusterSlots& slots,
                                      const TuneOptions& options);

/// A greedy search from `start`: measure it, then try the moves of the slowest agents (tune_moves,
/// slowest first) and keep the first that is faster by options.min_gain; again from there, until
/// no move of the options.agents_a_round slowest agents is, or options.max_trials configurations
/// were measured. A configuration is measured once. The rollouts wait for their slowest agent, so only its moves (and the blocks
/// others give it) can shorten them; measuring, rather than modelling, what a move does is the
/// point: a model of sphere counts could not see that an APF sphere costs far less than an obstacle
/// sphere with its neighbour, nor which lists overflow (docs/lab/2026-12-13-rollout-sessions.md).
/// An Error for a start whose vectors do not match in size (lead may be empty: no leads); the
/// result's lead has an entry an agent. A start that needs two waves (more
/// agents than SMs, or a plan forced so) is measured like any other; the moves' plans fit one.
TuneResult tune_rollouts(const RolloutConfig& start, const ClusterSlots& slots, const TuneOptions& options,
                         const std::function<RolloutTiming(const RolloutConfig&)>& measure);

/// "b0,b1,... skins s0,s1,..." (blocks, then skins in m as printed with %g), then " leads
/// l0,l1,..." where an agent's lead is not 0.
std::string describe(const RolloutConfig& c);

}  // namespace gmapp::exec::detail
