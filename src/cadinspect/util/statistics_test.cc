#include "cadinspect/util/statistics.h"

#include <gtest/gtest.h>

#include <cmath>

namespace cadinspect {
namespace {

TEST(StatisticsTest, MedianOfOddEvenAndEmpty) {
  EXPECT_DOUBLE_EQ(Median({5, 1, 3}), 3.0);
  EXPECT_DOUBLE_EQ(Median({4, 1, 3, 2}), 2.5);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(StatisticsTest, MedianAbsoluteDeviation) {
  // Median 3; deviations 2, 1, 0, 1, 97: their median 1, whatever the outlier.
  EXPECT_DOUBLE_EQ(MedianAbsoluteDeviation({1, 2, 3, 4, 100}), 1.0);
  EXPECT_TRUE(std::isnan(MedianAbsoluteDeviation({})));
}

}  // namespace
}  // namespace cadinspect
