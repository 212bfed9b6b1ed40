// The Wilson score interval of the trials' success rate.
#include <gtest/gtest.h>

#include <limits>

#include "gmapp/core/error.hpp"
#include "gmapp/eval/stats.hpp"

namespace gmapp::eval {
namespace {

// The bounds solved independently: the p where |k/n − p| = 1.96 √(p(1 − p)/n), by bisection in
// double (not the closed form the function uses).
TEST(Stats, WilsonIntervalMatchesKnownValues) {
  const struct {
    long k, n;
    double lo, hi;
  } cases[] = {
      {0, 20, 0.0, 0.1611301255},
      {20, 20, 0.8388698745, 1.0},
      {10, 20, 0.2992949144, 0.7007050856},
      {19, 20, 0.7638641065, 0.9911187806},
      {4, 5, 0.3755282641, 0.9637768390},
      {1, 3, 0.0614903153, 0.7923450449},
      {73, 100, 0.6356769977, 0.8073053908},
  };
  for (const auto& c : cases) {
    const Interval r = wilson_interval(c.k, c.n);
    EXPECT_NEAR(r.lo, c.lo, 1e-9) << c.k << "/" << c.n;
    EXPECT_NEAR(r.hi, c.hi, 1e-9) << c.k << "/" << c.n;
  }
  // Exactly 0 and 1 at the ends, symmetric about one half.
  EXPECT_EQ(wilson_interval(0, 20).lo, 0.0);
  EXPECT_EQ(wilson_interval(20, 20).hi, 1.0);
  const Interval a = wilson_interval(3, 11), b = wilson_interval(8, 11);
  EXPECT_NEAR(a.lo, 1.0 - b.hi, 1e-12);
  EXPECT_NEAR(a.hi, 1.0 - b.lo, 1e-12);
}

TEST(Stats, WilsonIntervalNarrowsWithTrialsAndChecksItsInputs) {
  const Interval few = wilson_interval(8, 10), many = wilson_interval(800, 1000);
  EXPECT_LT(many.hi - many.lo, few.hi - few.lo);
  EXPECT_LT(many.lo, 0.8);
  EXPECT_GT(many.hi, 0.8);
  const Interval none = wilson_interval(0, 0);  // no trials: no information
  EXPECT_EQ(none.lo, 0.0);
  EXPECT_EQ(none.hi, 1.0);
  const Interval wider = wilson_interval(10, 20, 2.576);  // 99 %
  EXPECT_LT(wider.lo, 0.2992949144);
  EXPECT_GT(wider.hi, 0.7007050856);
  EXPECT_THROW(wilson_interval(-1, 5), Error);
  EXPECT_THROW(wilson_interval(6, 5), Error);
  EXPECT_THROW(wilson_interval(0, -1), Error);
  EXPECT_THROW(wilson_interval(1, 5, 0.0), Error);
  EXPECT_THROW(wilson_interval(1, 5, std::numeric_limits<double>::infinity()), Error);
}

}  // namespace
}  // namespace gmapp::eval
