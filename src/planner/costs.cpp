#include "gmapp/planner/costs.hpp"

#include <algorithm>
#include <cmath>

#include "gmapp/core/error.hpp"

namespace gmapp::planner {

Costs rollout_costs(const Vec3<float>* p, const float* clearance, std::size_t n_k, const Vec3<float>& g,
                    const CostParams& cp, const CostWeights& w) {
  Costs c;
  if (n_k == 0) return c;
  const double nk = static_cast<double>(n_k);
  double goal = 0, obs = 0, len = 0, jerk = 0;
  for (std::size_t k = 0; k < n_k; ++k) {
    const double dg = norm(Vec3<double>::cast(p[k] - g));
    goal += std::min(dg, double(cp.r_goal)) / cp.r_goal;                    // eq. cost_goal
    const double dobs = std::max(0.0, static_cast<double>(clearance[k]));  // +inf saturates below
    obs += 1.0 - std::min(dobs, double(cp.r_obs)) / cp.r_obs;             // eq. cost_obs
    if (k >= 1) len += norm(Vec3<double>::cast(p[k] - p[k - 1]));        // L_path, k = 2..N_k
    if (k >= 3) {                                                         // J, k = 4..N_k
      const Vec3<double> j = Vec3<double>::cast(p[k]) - Vec3<double>::cast(p[k - 1]) * 3.0 +
                             Vec3<double>::cast(p[k - 2]) * 3.0 - Vec3<double>::cast(p[k - 3]);
      jerk += squared_norm(j);
    }
  }
  c.goal = static_cast<float>(goal / nk);
  c.obs = static_cast<float>(obs / nk);
  const double d1 = norm(Vec3<double>::cast(p[0] - g));
  if (len >= d1)
    c.path = len > 0 ? static_cast<float>(1.0 - d1 / len) : 0.0f;  // eq. cost_path
  else
    c.path = static_cast<float>(1.0 - len / d1);
  const double dt4 = std::pow(double(cp.dt), 4.0);
  c.smooth = static_cast<float>(std::min(1.0, jerk / (nk * dt4 * double(cp.a_max) * cp.a_max)));  // eq. cost_smooth
  c.total = w.goal * c.goal + w.obs * c.obs + w.path * c.path + w.smooth * c.smooth;
  return c;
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
