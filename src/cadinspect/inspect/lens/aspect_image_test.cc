// The stripe pattern and the aspect image (eq. 9-10): the aspect value is the duty cycle
// everywhere for every valid (T_B, T, Delta) and not for a sequence that misses
// positions; the box-filtered pattern against a fine numerical integration; the image
// mean against hand values; bad settings and frames.
#include "cadinspect/inspect/lens/aspect_image.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"
#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

StripeOptions Stripes(int white, int period, int shift) {
  StripeOptions stripes;
  stripes.white_px = white;
  stripes.period_px = period;
  stripes.shift_px = shift;
  return stripes;
}

std::string KeyOf(const StripeOptions& stripes) {
  return testing::InputErrorKey([&] { stripes.Check(); }, "<stripes>");
}

TEST(StripeOptions, TableOneIsValid) {
  const StripeOptions stripes;  // table 1: T_B = 6, T = 18, Delta = 1
  EXPECT_NO_THROW(stripes.Check());
  EXPECT_EQ(stripes.Frames(), 18);
  EXPECT_DOUBLE_EQ(stripes.DutyCycle(), 1.0 / 3.0);
}

TEST(StripeOptions, RejectsBadSettings) {
  EXPECT_EQ(KeyOf(Stripes(0, 18, 1)), "white_px");
  EXPECT_EQ(KeyOf(Stripes(18, 18, 1)), "white_px");
  EXPECT_EQ(KeyOf(Stripes(1, 1, 1)), "period_px");
  EXPECT_EQ(KeyOf(Stripes(6, 18, 0)), "shift_px");
  // Delta = 4 divides T_B = 4 (eq. 10 with s = 1) but not T = 10: 10 / 4 frames.
  EXPECT_EQ(KeyOf(Stripes(4, 10, 4)), "shift_px");
  // Delta = 4 divides neither T_B = 6 nor T = 18 ... and Delta = 9 divides T, not T_B.
  EXPECT_EQ(KeyOf(Stripes(6, 18, 4)), "shift_px");
  EXPECT_EQ(KeyOf(Stripes(6, 18, 9)), "shift_px");
  EXPECT_EQ(KeyOf(Stripes(4, 10, 2)), "");
}

TEST(StripeValue, WhiteOnItsInterval) {
  const StripeOptions stripes;
  // Frame 0: white on [0, 6) + 18 k.
  EXPECT_EQ(StripeValue(stripes, 0.0, 0), 1.0);
  EXPECT_EQ(StripeValue(stripes, 5.999, 0), 1.0);
  EXPECT_EQ(StripeValue(stripes, 6.0, 0), 0.0);
  EXPECT_EQ(StripeValue(stripes, 17.999, 0), 0.0);
  EXPECT_EQ(StripeValue(stripes, 18.0, 0), 1.0);
  EXPECT_EQ(StripeValue(stripes, -0.001, 0), 0.0);
  EXPECT_EQ(StripeValue(stripes, -18.0, 0), 1.0);   // white on [-18, -12)
  EXPECT_EQ(StripeValue(stripes, -12.001, 0), 1.0);
  EXPECT_EQ(StripeValue(stripes, -12.0, 0), 0.0);
  // Frame 3 moved by 3 Delta: white on [3, 9).
  EXPECT_EQ(StripeValue(stripes, 2.999, 3), 0.0);
  EXPECT_EQ(StripeValue(stripes, 3.0, 3), 1.0);
  EXPECT_EQ(StripeValue(stripes, 8.999, 3), 1.0);
}

TEST(AspectValue, DutyCycleEverywhereForValidSettings) {
  const std::vector<StripeOptions> settings = {Stripes(6, 18, 1), Stripes(6, 18, 2), Stripes(6, 18, 3),
                                               Stripes(6, 18, 6), Stripes(4, 10, 2), Stripes(1, 2, 1),
                                               Stripes(3, 12, 3), Stripes(5, 7, 1)};
  for (const StripeOptions& stripes : settings) {
    ASSERT_NO_THROW(stripes.Check());
    double worst = 0;
    for (double x = -100.0; x <= 100.0; x += 0.0137) {
      worst = std::max(worst, std::abs(AspectValue(stripes, x) - stripes.DutyCycle()));
    }
    EXPECT_LT(worst, 1e-12) << stripes.white_px << "/" << stripes.period_px << "/" << stripes.shift_px;
  }
}

TEST(AspectValue, MissingPositionsAreNotHomogeneous) {
  // Delta = 4 with T = 10 (rejected by Check): the mean of 10 / 4 -> 2 frames leaves a
  // pattern, which is why N Delta = T is required.
  StripeOptions stripes = Stripes(4, 10, 4);
  double low = 1, high = 0;
  for (double x = 0; x < 10; x += 0.1) {
    const double m = 0.5 * (StripeValue(stripes, x, 0) + StripeValue(stripes, x, 1));
    low = std::min(low, m);
    high = std::max(high, m);
  }
  EXPECT_GT(high - low, 0.4);
}

TEST(StripeCoverage, MatchesNumericalIntegration) {
  const std::vector<StripeOptions> settings = {Stripes(6, 18, 1), Stripes(4, 10, 2), Stripes(5, 7, 1)};
  Random random(7);
  for (const StripeOptions& stripes : settings) {
    for (int trial = 0; trial < 60; ++trial) {
      const double x0 = random.Uniform(-100.0, 100.0);
      const double length = trial < 20 ? random.Uniform(0.01, 1.0) : random.Uniform(1.0, 40.0);
      const int frame = static_cast<int>(random.Below(stripes.Frames()));
      constexpr int kSteps = 200000;
      double sum = 0;
      for (int i = 0; i < kSteps; ++i) sum += StripeValue(stripes, x0 + (i + 0.5) * length / kSteps, frame);
      const double numeric = sum / kSteps;
      // Midpoint sampling errs by at most one step per edge inside the window.
      const double edges = 2.0 * (length / stripes.period_px + 1.0);
      EXPECT_NEAR(StripeCoverage(stripes, x0, x0 + length, frame), numeric, edges / kSteps + 1e-12)
          << x0 << " + " << length << " frame " << frame;
    }
  }
  const StripeOptions table1;
  // Hand values: [4, 8) holds the white [4, 6) of frame 0; [-13, -11) half in [-18, -12).
  EXPECT_DOUBLE_EQ(StripeCoverage(table1, 4.0, 8.0, 0), 0.5);
  EXPECT_DOUBLE_EQ(StripeCoverage(table1, -13.0, -11.0, 0), 0.5);
  EXPECT_DOUBLE_EQ(StripeCoverage(table1, 0.0, 18.0, 5), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(StripeCoverage(table1, 7.0, 8.0, 0), 0.0);
  EXPECT_DOUBLE_EQ(StripeCoverage(table1, 7.0, 8.0, 7), 1.0);  // frame 7: white on [7, 13)
}

TEST(AspectImage, MeanOfConstructedFrames) {
  cv::Mat a = (cv::Mat_<std::uint8_t>(2, 3) << 10, 0, 255, 1, 7, 100);
  cv::Mat b = (cv::Mat_<std::uint8_t>(2, 3) << 11, 0, 255, 2, 8, 0);
  cv::Mat c = (cv::Mat_<std::uint8_t>(2, 3) << 13, 1, 254, 2, 8, 0);
  // Means: 11.33, 0.33, 254.67, 1.67, 7.67, 33.33.
  const cv::Mat aspect = AspectImage({a, b, c});
  ASSERT_EQ(aspect.type(), CV_8UC1);
  const cv::Mat expected = (cv::Mat_<std::uint8_t>(2, 3) << 11, 0, 255, 2, 8, 33);
  EXPECT_EQ(cv::countNonZero(aspect != expected), 0) << aspect;
  // Halves round up: (1 + 2) / 2 = 1.5 -> 2, (7 + 8) / 2 = 7.5 -> 8.
  const cv::Mat two = AspectImage({a, b});
  EXPECT_EQ(two.at<std::uint8_t>(1, 0), 2);
  EXPECT_EQ(two.at<std::uint8_t>(1, 1), 8);
  EXPECT_EQ(two.at<std::uint8_t>(0, 0), 11);  // 10.5 -> 11
  // One frame is itself.
  EXPECT_EQ(cv::countNonZero(AspectImage({a}) != a), 0);
}

std::string AspectKey(const std::vector<cv::Mat>& frames) {
  return testing::InputErrorKey([&] { AspectImage(frames); }, "<aspect image>");
}

TEST(AspectImage, RejectsBadFrames) {
  const cv::Mat good(4, 5, CV_8UC1, cv::Scalar(3));
  EXPECT_EQ(AspectKey({}), "frames");
  EXPECT_EQ(AspectKey({cv::Mat()}), "frames[0]");
  EXPECT_EQ(AspectKey({good, cv::Mat()}), "frames[1]");
  EXPECT_EQ(AspectKey({good, good, cv::Mat(4, 5, CV_16UC1, cv::Scalar(3))}), "frames[2]");
  EXPECT_EQ(AspectKey({good, cv::Mat(4, 5, CV_8UC3, cv::Scalar(3, 3, 3))}), "frames[1]");
  EXPECT_EQ(AspectKey({good, cv::Mat(5, 4, CV_8UC1, cv::Scalar(3))}), "frames[1]");
  EXPECT_EQ(AspectKey({good, good}), "");
}

}  // namespace
}  // namespace cadinspect
