#include "gmapp/planner/costs.hpp"

#include <algorithm>
#include <cmath>

#include "gmapp/core/error.hpp"

namespace gmapp::planner {

Costs rollout_costs(const Vec3<float>* p, const float* clearance, std::size_t n_k, const Vec3<float>& g, const CostParams& cp,
                    const CostWeights& w) {
  CostAccumulator acc;
  for (std::size_t k = 0; k < n_k; ++k) acc.add(p[k], clearance[k], g, cp);
  return acc.finish(cp, w);
}

int select_best(const std::vector<float>& costs, int current, float alpha) {
  if (!(alpha > 0.0f && alpha <= 1.0f)) throw Error("select_best: alpha must be in (0, 1]");
  if (costs.empty()) return -1;
  int best = -1;
  for (std::size_t i = 0; i < costs.size(); ++i) {
    if (!std::isfinite(costs[i])) continue;
    if (best < 0 || costs[i] < costs[best]) best = static_cast<int>(i);
  }
  if (current < 0 || current >= static_cast<int>(costs.size()) || !std::isfinite(costs[current])) return best;
  // Hysteresis: the agent in control keeps it unless another is cheaper by the factor alpha.
  return (best >= 0 && costs[best] < alpha * costs[current]) ? best : current;
}

}  // namespace gmapp::planner
