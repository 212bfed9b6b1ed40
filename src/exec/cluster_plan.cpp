#include "cluster_plan.hpp"

#include "gmapp/core/error.hpp"

#include <algorithm>
#include <cstddef>

namespace gmapp::exec::detail {

bool one_wave(const std::vector<int>& plan, const ClusterSlots& slots) {
  for (int e = 0, s = 16; e < 5; ++e, s /= 2) {
    int used = 0;
    for (int b : plan) used += b >= s ? b / s : 0;
    if (used > slots.of[e]) return false;
  }
  return true;
}

std::vector<int> balanced_plan(const std::vector<double>& work, const ClusterSlots& slots) {
  const std::size_t n = work.size();
  for (double w : work)
    if (!(w > 0.0 && w < 1e300)) throw Error("CUDA rollouts: an agent's sphere work must be finite and positive (its reach?)");
  std::vector<int> plan(n, 1), p(n);
  if (static_cast<int>(n) > slots.of[4]) return plan;
  const int cap = slots.of[0] > 0 ? 16 : 8;
  const double rel = 1.0 + 1e-12;  // τ equal to a work / blocks, up to rounding
  // The blocks each agent needs for τ, or false where that plan does not run in one wave.
  auto fits = [&](double tau, std::vector<int>& out) {
    for (std::size_t i = 0; i < n; ++i) {
      int b = 1;
      while (b < cap && work[i] / b > tau * rel) b *= 2;
      if (work[i] / b > tau * rel) return false;
      out[i] = b;
    }
    return one_wave(out, slots);
  };
  std::vector<double> taus;
  for (std::size_t i = 0; i < n; ++i)
    for (int b = 1; b <= cap; b *= 2) taus.push_back(work[i] / b);
  std::sort(taus.begin(), taus.end());
  for (double tau : taus)
    if (fits(tau, p)) {
      plan = p;
      break;
    }
  double slowest = 0.0;
  for (std::size_t i = 0; i < n; ++i) slowest = std::max(slowest, work[i] / plan[i]);
  std::vector<char> frozen(n, 0);
  for (;;) {
    double top = 0.0;
    for (std::size_t i = 0; i < n; ++i)
      if (plan[i] < cap && !frozen[i]) top = std::max(top, work[i] / plan[i]);
    if (top <= 0.0 || top < 0.25 * slowest) break;
    p = plan;
    for (std::size_t i = 0; i < n; ++i)
      if (plan[i] < cap && !frozen[i] && work[i] / plan[i] >= 0.9 * top) p[i] *= 2;
    if (one_wave(p, slots)) {
      plan = p;
    } else {
      for (std::size_t i = 0; i < n; ++i)
        if (p[i] != plan[i]) frozen[i] = 1;
    }
  }
  return plan;
}

}  // namespace gmapp::exec::detail
