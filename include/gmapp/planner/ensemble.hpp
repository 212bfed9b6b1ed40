// gmapp/planner/ensemble.hpp — the planner's agent ensembles (paper: "Approach Overview"): the
// MULTI ensemble of the paper's heuristics plus fixed-current agents, and the twin-agent apf and
// mfi planners. docs/planner.md ("Ensembles") gives the values and why.
#pragma once

#include <string>
#include <vector>

#include "gmapp/planner/agent.hpp"

namespace gmapp::planner {

/// The MULTI ensemble, 16 agents: each of the paper's heuristics (apf, mfi, goal, obstacle,
/// goal_obstacle, random) with a large and a small detection radius (the paper's 12), then four
/// fixed-current agents of different seeds (docs/planner.md gives the values and why).
std::vector<AgentConfig> multi_ensemble();
/// Twin-agent planners: one heuristic with a large and a small detection radius.
std::vector<AgentConfig> apf_pair();
std::vector<AgentConfig> mfi_pair();
/// By name: "multi", "apf", "mfi". Throws gmapp::Error naming the valid ones.
std::vector<AgentConfig> ensemble(const std::string& name);

}  // namespace gmapp::planner
