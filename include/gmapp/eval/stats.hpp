// gmapp/eval/stats.hpp — statistics of the trials' results.
#pragma once

namespace gmapp::eval {

/// A confidence interval of a proportion, [lo, hi] within [0, 1].
struct Interval {
  double lo = 0.0, hi = 1.0;
};

/// The Wilson score interval of `successes` out of `trials` (z = 1.96: 95 %):
///   centre = (p + z²/2n) / (1 + z²/n),  half = z √(p(1 − p)/n + z²/4n²) / (1 + z²/n),  p = k/n,
/// clamped to [0, 1], lo exactly 0 at k = 0 and hi exactly 1 at k = n. Unlike p ± z√(p(1 − p)/n) it
/// does not collapse to a point at 0/n or n/n and stays within [0, 1] for few trials. No trials:
/// [0, 1]. Throws gmapp::Error for successes outside [0, trials], trials < 0, or z not finite or not > 0.
Interval wilson_interval(long successes, long trials, double z = 1.96);

}  // namespace gmapp::eval
