#include "gmapp/eval/stats.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gmapp/core/error.hpp"

namespace gmapp::eval {

Interval wilson_interval(long successes, long trials, double z) {
  if (trials < 0 || successes < 0 || successes > trials)
    throw Error("wilson_interval: successes must be in [0, trials], got " + std::to_string(successes) + " of " +
                std::to_string(trials));
  if (!(z > 0.0) || !std::isfinite(z)) throw Error("wilson_interval: z must be finite and > 0");
  if (trials == 0) return {};
  const double n = static_cast<double>(trials), p = static_cast<double>(successes) / n, z2 = z * z;
  const double denom = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denom;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom;
  Interval r;
  r.lo = successes == 0 ? 0.0 : std::max(0.0, centre - half);
  r.hi = successes == trials ? 1.0 : std::min(1.0, centre + half);
  return r;
}

}  // namespace gmapp::eval
