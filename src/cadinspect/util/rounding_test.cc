// RoundHalfAway against std::lround: halves, their neighbours one ulp away, negatives,
// and random values over the range of pixel coordinates.
#include "cadinspect/util/rounding.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace cadinspect {
namespace {

TEST(RoundingTest, EqualsLroundOnHalvesTheirNeighboursAndRandomValues) {
  for (int i = -5000; i <= 5000; ++i) {
    const double half = i + 0.5;
    for (double v : {half, std::nextafter(half, -1e9), std::nextafter(half, 1e9), static_cast<double>(i),
                     std::nextafter(static_cast<double>(i), -1e9), std::nextafter(static_cast<double>(i), 1e9)})
      ASSERT_EQ(RoundHalfAway(v), std::lround(v)) << v;
  }
  std::mt19937_64 random(3);
  std::uniform_real_distribution<double> uniform(-1e6, 1e6);
  for (int i = 0; i < 200000; ++i) {
    const double v = uniform(random);
    ASSERT_EQ(RoundHalfAway(v), std::lround(v)) << v;
  }
  EXPECT_EQ(RoundHalfAway(0.49999999999999994), 0);  // where floor(v + 0.5) says 1
  EXPECT_EQ(RoundHalfAway(-2.5), -3);
}

}  // namespace
}  // namespace cadinspect
