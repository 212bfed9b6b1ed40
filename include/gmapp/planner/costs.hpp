// gmapp/planner/costs.hpp — the paper's rollout costs (eqs. cost_goal, cost_obs, cost_path,
// cost_smooth) and the selection rule with hysteresis.
#pragma once

#include <cstddef>
#include <limits>
#include <vector>

#include "gmapp/core/vec3.hpp"
#include "gmapp/planner/cost_terms.hpp"

namespace gmapp::planner {

/// Costs of one trajectory p^(1..N_k) with obstacle clearances d^(1..N_k) (m; +inf = nothing within
/// reach; negative = penetration, counted as 0) against the goal position g.
Costs rollout_costs(const Vec3<float>* p, const float* clearance, std::size_t n_k, const Vec3<float>& g, const CostParams& cp,
                    const CostWeights& w);

/// i* = argmin { C_i : C_i < α·C_best } with C_best the cost of the agent now in control
/// (`current`, or none when current < 0). Returns current when no agent beats it by the factor α,
/// and the plain argmin when there is no current agent. α in (0, 1]; ties go to the lower index.
int select_best(const std::vector<float>& costs, int current, float alpha);

}  // namespace gmapp::planner
