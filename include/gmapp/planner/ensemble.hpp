// gmapp/planner/ensemble.hpp — the planner's agent ensembles (paper: "Approach Overview"): the
// MULTI ensemble of the paper's heuristics plus fixed-current agents, of any size from 1 to
// kMaxMultiAgents, and the twin-agent apf and mfi planners. docs/planner.md ("Ensembles") gives
// the values and why.
#pragma once

#include <string>
#include <vector>

#include "gmapp/planner/agent.hpp"

namespace gmapp::planner {

/// The most agents multi_ensemble(n) makes.
constexpr int kMaxMultiAgents = 4096;

/// The MULTI ensemble, 16 agents: each of the paper's heuristics (apf, mfi, goal, obstacle,
/// goal_obstacle, random) with a large and a small detection radius (the paper's 12), then four
/// fixed-current agents of different seeds (docs/planner.md gives the values and why).
std::vector<AgentConfig> multi_ensemble();
/// The first n agents of one deterministic sequence, n in [1, kMaxMultiAgents] (else a
/// gmapp::Error naming the range): for n ≤ 16 the first n of multi_ensemble(); beyond, rounds of
/// seven generated agents (apf, mfi, goal, obstacle, goal_obstacle, random, fixed): round j gives
/// the six non-fixed ones the j-th point of a k_f × r_d grid (in Halton order, skipping the 16's
/// values), the random one seed 8 + j, and the fixed one a seed whose slide direction along a
/// wall fills the widest gap left (docs/planner.md, "Ensembles of any size"). Every agent passes
/// validate(params), names are unique, and multi_ensemble(n) is a prefix of multi_ensemble(n + 1).
std::vector<AgentConfig> multi_ensemble(int n);
/// Twin-agent planners: one heuristic with a large and a small detection radius.
std::vector<AgentConfig> apf_pair();
std::vector<AgentConfig> mfi_pair();
/// By name: "multi", "apf", "mfi". Throws gmapp::Error naming the valid ones.
std::vector<AgentConfig> ensemble(const std::string& name);
/// The first n agents of the named planner's ensemble: multi n in [1, kMaxMultiAgents]
/// (multi_ensemble(n)), apf and mfi n in [1, 2]; n = 0: ensemble(name). Throws gmapp::Error
/// naming the valid range or the valid names.
std::vector<AgentConfig> ensemble(const std::string& name, int n);
/// The most agents ensemble(name, n) takes: kMaxMultiAgents for multi, 2 for apf and mfi. Throws
/// gmapp::Error for an unknown name.
int max_agents(const std::string& name);

}  // namespace gmapp::planner
