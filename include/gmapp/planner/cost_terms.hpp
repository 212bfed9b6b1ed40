// gmapp/planner/cost_terms.hpp — the paper's four rollout costs, accumulated one trajectory sample at
// a time: the one definition used by the CPU planner (rollout_costs) and the CUDA rollout kernel.
//
//   C_goal   = 1/N_k Σ min(‖p_k − g‖, r_goal)/r_goal
//   C_obs    = 1/N_k Σ 1 − min(max(d_k, 0), r_obs)/r_obs
//   C_path   = 1 − d_1/L if L ≥ d_1 else 1 − L/d_1      (L = Σ_{k≥2} ‖p_k − p_{k−1}‖, d_1 = ‖p_1 − g‖)
//   C_smooth = min(1, Σ_{k≥4} ‖p_k − 3p_{k−1} + 3p_{k−2} − p_{k−3}‖² / (N_k Δt⁴ a_max²))
#pragma once

#include <cstddef>

#include "gmapp/core/config.hpp"
#include "gmapp/core/scalar_ops.hpp"
#include "gmapp/core/vec3.hpp"

namespace gmapp::planner {

struct CostParams {
  float r_goal = 0.3f;  ///< r_d of the goal-distance cost, m
  float r_obs = 0.3f;  ///< r_d of the obstacle-distance cost, m
  float a_max = 10.0f;  ///< a_max of the smoothness normalisation, m/s²
  float dt = 0.02f;  ///< Δt between trajectory samples, s
};

struct CostWeights {
  float goal = 1.0f, obs = 1.0f, path = 1.0f, smooth = 1.0f;  ///< w_1 .. w_4
};

struct Costs {
  float goal = 0, obs = 0, path = 0, smooth = 0;  ///< C_{i,1..4}
  float total = 0;  ///< Σ w_j C_{i,j} (+ the collision penalty, when applied)
};

/// Added to the total cost of a rollout that comes closer than the planner's min_clearance to the
/// sphere world (PlannerSettings::min_clearance), plus the depth below it.
constexpr float kCollisionPenalty = 100.0f;

/// Sums the samples p_1 .. p_{N_k} (with their obstacle clearances) of one trajectory: streamed one
/// sample at a time (add), or in any order and split over threads (add_sample on each, then merge).
struct CostAccumulator {
  double goal = 0, obs = 0, len = 0, jerk = 0;
  Vec3<double> p1;  ///< the first sample minus the goal
  Vec3<float> q1, q2, q3;  ///< the last three samples (streaming)
  float worst = 3.0e38f;  ///< smallest clearance seen
  std::size_t n = 0;  ///< samples summed

  /// What sample k (0-based) adds, given it and the samples before it (b1 = p_{k-1}, b2 = p_{k-2},
  /// b3 = p_{k-3}: read only where k ≥ 1, 2, 3). clearance: m, +inf when nothing was within reach,
  /// negative for penetration (counted as 0). Neither n nor p1 is touched (see add and merge).
  GMAPP_HD void add_sample(std::size_t k, const Vec3<float>& p, const Vec3<float>& b1, const Vec3<float>& b2,
                           const Vec3<float>& b3, float clearance, const Vec3<float>& g, const CostParams& cp) {
    const double dg = norm(Vec3<double>::cast(p - g));
    goal += (dg < double(cp.r_goal) ? dg : double(cp.r_goal)) / cp.r_goal;
    const double dobs = clearance > 0.0f ? static_cast<double>(clearance) : 0.0;  // +inf saturates below
    obs += 1.0 - (dobs < double(cp.r_obs) ? dobs : double(cp.r_obs)) / cp.r_obs;
    if (clearance < worst) worst = clearance;
    if (k >= 1) len += norm(Vec3<double>::cast(p - b1));  // path length from float differences
    if (k >= 3) {
      const Vec3<double> j =
          Vec3<double>::cast(p) - Vec3<double>::cast(b1) * 3.0 + Vec3<double>::cast(b2) * 3.0 - Vec3<double>::cast(b3);
      jerk += squared_norm(j);
    }
  }

  /// The next sample of the stream.
  GMAPP_HD void add(const Vec3<float>& p, float clearance, const Vec3<float>& g, const CostParams& cp) {
    add_sample(n, p, q1, q2, q3, clearance, g, cp);
    if (n == 0) p1 = Vec3<double>::cast(p - g);
    q3 = q2;
    q2 = q1;
    q1 = p;
    ++n;
  }

  /// Adds the sums of another share of the same trajectory's samples (n and p1 are the caller's to
  /// set when the shares were summed by add_sample).
  GMAPP_HD void merge(const CostAccumulator& o) {
    goal += o.goal;
    obs += o.obs;
    len += o.len;
    jerk += o.jerk;
    if (o.worst < worst) worst = o.worst;
  }

  /// The four costs and their weighted total; min_clearance > 0 adds kCollisionPenalty + the depth
  /// below it to a trajectory whose worst clearance is under it.
  GMAPP_HD Costs finish(const CostParams& cp, const CostWeights& w, float min_clearance = 0.0f) const {
    Costs c;
    if (n == 0) return c;
    const double nk = static_cast<double>(n);
    c.goal = static_cast<float>(goal / nk);
    c.obs = static_cast<float>(obs / nk);
    const double d1 = norm(p1);
    if (len >= d1)
      c.path = len > 0 ? static_cast<float>(1.0 - d1 / len) : 0.0f;
    else
      c.path = static_cast<float>(1.0 - len / d1);
    const double dt = cp.dt;
    const double s = jerk / (nk * (dt * dt * dt * dt) * double(cp.a_max) * cp.a_max);
    c.smooth = static_cast<float>(s < 1.0 ? s : 1.0);
    c.total = w.goal * c.goal + w.obs * c.obs + w.path * c.path + w.smooth * c.smooth;
    if (min_clearance > 0.0f && worst < min_clearance) c.total += kCollisionPenalty + (min_clearance - worst);
    return c;
  }
};

}  // namespace gmapp::planner
