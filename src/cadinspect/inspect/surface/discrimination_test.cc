// Abnormality discrimination (eq. 4-5) on analytic transitions and seeded synthetic
// surfaces. Golden values: the Fourier feature of a pure cosine (A^2, or k^2 A^2 with the
// index weighting), the circular Gaussian's transfer function exp(-(2 pi k sigma / D)^2 / 2),
// OpenCV's filter2D as an independent smoothing, a naive DFT as an independent feature.
#include "cadinspect/inspect/surface/discrimination.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cadinspect/sim/random.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

// One row: A cos(2 pi k t / D + phase) + c.
// The paper's feature, without our gain normalisation: the synthetic surfaces below
// model a point's own colour as an additive offset, which the k-weighting removes.
DiscriminationOptions PaperOptions() {
  DiscriminationOptions options;
  options.normalize_gain = false;
  return options;
}

cv::Mat Cosine(int frames, int k, double amplitude, double offset, double phase = 0.0) {
  cv::Mat row(1, frames, CV_32F);
  for (int t = 0; t < frames; ++t) {
    row.at<float>(0, t) =
        static_cast<float>(amplitude * std::cos(2 * kPi * k * t / frames + phase) + offset);
  }
  return row;
}

// A synthetic surface seen over the whole turn: every point shares the shading of a flat
// face under a turning light, has its own brightness offset (its colour) and noise; the
// abnormal ones add a glint, a narrow Gaussian peak of amplitude in [glint_low,
// glint_high] and width (sigma) in [1, 2] frames at a random angle.
struct Surface {
  cv::Mat transitions;
  std::vector<bool> abnormal;
};

Surface MakeSurface(int normal, int glints, int frames, double noise, std::uint64_t seed,
                    double glint_low = 60.0, double glint_high = 100.0) {
  Surface surface;
  surface.transitions.create(normal + glints, frames, CV_32F);
  surface.abnormal.assign(normal + glints, false);
  Random random(seed);
  for (int i = 0; i < normal + glints; ++i) {
    const bool glint = i >= normal;
    surface.abnormal[i] = glint;
    const double offset = random.Uniform(60.0, 160.0);
    const double centre = random.Uniform(0.0, frames);
    const double amplitude = random.Uniform(glint_low, glint_high);
    const double width = random.Uniform(1.0, 2.0);
    for (int t = 0; t < frames; ++t) {
      double value = offset + 30.0 * std::cos(2 * kPi * t / frames) +
                     10.0 * std::cos(4 * kPi * t / frames + 0.5) + random.Normal(0.0, noise);
      if (glint) {
        double dt = std::abs(t - centre);
        dt = std::min(dt, frames - dt);  // wraps around the turn
        value += amplitude * std::exp(-0.5 * dt * dt / (width * width));
      }
      surface.transitions.at<float>(i, t) = static_cast<float>(value);
    }
  }
  return surface;
}

int CountFlagged(const DiscriminationResult& result, const std::vector<bool>& truth, bool which) {
  int count = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (truth[i] == which && result.status[i] == PointStatus::kAbnormal) ++count;
  }
  return count;
}

// Largest (d - median) / (1.4826 MAD) over the surface: the lambda_mads it would take to
// flag nothing.
double LargestNormalisedDistance(const DiscriminationResult& result) {
  double largest = 0;
  for (const double d : result.distance) {
    if (std::isfinite(d)) largest = std::max(largest, d);
  }
  return (largest - result.distance_median) / (1.4826 * result.distance_mad);
}

// (1) A pure cosine has energy at k0 only: A^2 without, k0^2 A^2 with the index
// weighting; its offset c is a_0 = c (c^2 unweighted) and vanishes with the weighting.
TEST(DiscriminationTest, CosineFeatureIsAnalytic) {
  constexpr int kFrames = 360;
  constexpr double kAmplitude = 25.0;
  DiscriminationOptions options = PaperOptions();
  options.sigma_frames = 0;
  options.normalize_gain = false;  // the paper's feature, in grey levels
  for (const int k0 : {1, 7, 60, 179}) {
    for (const bool weighted : {false, true}) {
      options.weight_by_index = weighted;
      const cv::Mat feature =
          TransitionFeatures(Cosine(kFrames, k0, kAmplitude, 100.0, 0.3), true, options);
      ASSERT_EQ(feature.cols, kFrames / 2);
      const double expected = (weighted ? k0 * k0 : 1.0) * kAmplitude * kAmplitude;
      for (int k = 0; k < feature.cols; ++k) {
        double golden = k == k0 ? expected : 0.0;
        if (k == 0 && !weighted) golden = 100.0 * 100.0;
        EXPECT_NEAR(feature.at<double>(0, k), golden, 1e-6 * expected) << "k0 " << k0 << " k " << k;
      }
    }
  }
  // The offset changes nothing with the weighting, also with smoothing and on a window.
  options = PaperOptions();
  for (const bool periodic : {true, false}) {
    const cv::Mat base = TransitionFeatures(Cosine(200, 9, 20.0, 0.0), periodic, options);
    const cv::Mat shifted = TransitionFeatures(Cosine(200, 9, 20.0, 130.0), periodic, options);
    EXPECT_LT(cv::norm(base, shifted, cv::NORM_INF), 1e-6 * cv::norm(base, cv::NORM_INF))
        << "periodic " << periodic;
  }
  // Odd D: k < D / 2 keeps (D + 1) / 2 harmonics; the cap keeps k <= max_harmonic.
  EXPECT_EQ(TransitionFeatures(Cosine(91, 3, 1.0, 0.0), true, options).cols, 46);
  options.max_harmonic = 10;
  EXPECT_EQ(TransitionFeatures(Cosine(91, 3, 1.0, 0.0), true, options).cols, 11);
}

// The feature against a naive DFT (the a_k, b_k sums of the header) on noise, with the
// smoothing of SmoothTransitions; and the smoothed cosine's energy with the Gaussian's
// transfer function.
TEST(DiscriminationTest, FeatureMatchesNaiveFourierSeries) {
  constexpr int kFrames = 120;
  DiscriminationOptions options = PaperOptions();
  options.sigma_frames = 1.5;
  options.max_harmonic = 40;
  options.normalize_gain = false;
  cv::Mat rows(3, kFrames, CV_32F);
  Random random(7);
  for (int i = 0; i < rows.rows; ++i) {
    for (int t = 0; t < kFrames; ++t)
      rows.at<float>(i, t) = static_cast<float>(random.Uniform(0, 255));
  }
  for (const bool periodic : {true, false}) {
    const cv::Mat smoothed = SmoothTransitions(rows, periodic, options);
    const cv::Mat feature = TransitionFeatures(rows, periodic, options);
    ASSERT_EQ(feature.cols, 41);
    for (int i = 0; i < rows.rows; ++i) {
      for (int k = 0; k < feature.cols; ++k) {
        double a = 0, b = 0;
        for (int t = 0; t < kFrames; ++t) {
          a += smoothed.at<double>(i, t) * std::cos(2 * kPi * k * t / kFrames);
          b += smoothed.at<double>(i, t) * std::sin(2 * kPi * k * t / kFrames);
        }
        a *= (k == 0 ? 1.0 : 2.0) / kFrames * k;
        b *= 2.0 / kFrames * k;
        EXPECT_NEAR(feature.at<double>(i, k), a * a + b * b, 1e-9 * (1 + a * a + b * b));
      }
    }
  }
  // Smoothing a cosine multiplies it by H_k = exp(-(2 pi k sigma / D)^2 / 2) (a wide kernel,
  // so that its truncation is negligible): the weighted feature is (k A H_k)^2.
  options.radius_sigmas = 10;
  options.max_harmonic = 0;
  for (const int k0 : {2, 10, 30}) {
    const cv::Mat feature = TransitionFeatures(Cosine(kFrames, k0, 10.0, 50.0), true, options);
    const double h = std::exp(-0.5 * std::pow(2 * kPi * k0 * options.sigma_frames / kFrames, 2));
    const double golden = std::pow(k0 * 10.0 * h, 2);
    EXPECT_NEAR(feature.at<double>(0, k0), golden, 1e-6 * golden) << "k0 " << k0;
  }
}

// (2) Rotation invariance: a circularly shifted transition has the same feature.
TEST(DiscriminationTest, CircularShiftKeepsFeature) {
  const Surface surface = MakeSurface(4, 4, 360, 3.0, 11);
  const DiscriminationOptions options = PaperOptions();
  const cv::Mat base = TransitionFeatures(surface.transitions, true, options);
  for (const int shift : {1, 37, 180, 359}) {
    cv::Mat shifted(surface.transitions.size(), CV_32F);
    for (int t = 0; t < 360; ++t) {
      surface.transitions.col(t).copyTo(shifted.col((t + shift) % 360));
    }
    const cv::Mat feature = TransitionFeatures(shifted, true, options);
    EXPECT_LT(cv::norm(base, feature, cv::NORM_INF), 1e-8 * cv::norm(base, cv::NORM_INF))
        << "shift " << shift;
  }
}

// (3) The smoothing against filter2D with OpenCV's own Gaussian kernel on a wrapped or
// replicated border, and an impulse against the analytic sampled Gaussian.
// (d) A point of another albedo reflects a scaled transition: with normalize_gain its
// feature is the same; without, it is the scale squared times the other.
TEST(DiscriminationTest, GainNormalisationRemovesAlbedo) {
  DiscriminationOptions options;  // normalize_gain on, the default
  options.sigma_frames = 0;
  const cv::Mat base = Cosine(120, 3, 20.0, 100.0, 0.4);
  const cv::Mat darker = base * 0.7;
  const cv::Mat a = TransitionFeatures(base, true, options), b = TransitionFeatures(darker, true, options);
  EXPECT_LT(cv::norm(a, b, cv::NORM_INF), 1e-6 * cv::norm(a, cv::NORM_INF));
  // The feature is that of the transition over its mean: at k = 3, (3 * 20 / 100)^2.
  EXPECT_NEAR(a.at<double>(0, 3), std::pow(3 * 20.0 / 100.0, 2), 1e-6);
  options.normalize_gain = false;
  const cv::Mat c = TransitionFeatures(base, true, options), d = TransitionFeatures(darker, true, options);
  EXPECT_NEAR(d.at<double>(0, 3) / c.at<double>(0, 3), 0.49, 1e-6);
}

TEST(DiscriminationTest, SmoothingMatchesIndependentFilter) {
  constexpr int kFrames = 50;
  DiscriminationOptions options = PaperOptions();
  options.sigma_frames = 2.0;
  options.radius_sigmas = 4.0;  // radius 8: ksize 17
  cv::Mat rows(2, kFrames, CV_32F);
  Random random(3);
  for (int t = 0; t < kFrames; ++t) {
    rows.at<float>(0, t) = t < 10 ? 200.0f : 20.0f;  // a step near the start
    rows.at<float>(1, t) = static_cast<float>(random.Uniform(0, 255));
  }
  cv::Mat rows_double;
  rows.convertTo(rows_double, CV_64F);
  const cv::Mat kernel = cv::getGaussianKernel(17, 2.0, CV_64F).t();
  for (const bool periodic : {true, false}) {
    cv::Mat padded, reference;
    cv::copyMakeBorder(rows_double, padded, 0, 0, 8, 8,
                       periodic ? cv::BORDER_WRAP : cv::BORDER_REPLICATE);
    cv::filter2D(padded, reference, CV_64F, kernel, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
    reference = reference.colRange(8, 8 + kFrames);
    const cv::Mat smoothed = SmoothTransitions(rows, periodic, options);
    EXPECT_LT(cv::norm(smoothed, reference, cv::NORM_INF), 1e-9) << "periodic " << periodic;
  }
  // An impulse at t = 1 spreads to exp(-(t - 1)^2 / 8) / Z, wrapping to the end (periodic)
  // or piling the weight of j < -1 onto t = 0 (replicated border).
  cv::Mat impulse = cv::Mat::zeros(1, kFrames, CV_32F);
  impulse.at<float>(0, 1) = 1.0f;
  double z = 0;
  for (int j = -8; j <= 8; ++j) z += std::exp(-j * j / 8.0);
  const cv::Mat wrapped = SmoothTransitions(impulse, true, options);
  const cv::Mat replicated = SmoothTransitions(impulse, false, options);
  for (int t = 0; t < kFrames; ++t) {
    const int j = t <= 9 ? t - 1 : t - 1 - kFrames;  // signed offset from the impulse
    const double golden = std::abs(j) <= 8 ? std::exp(-j * j / 8.0) / z : 0.0;
    EXPECT_NEAR(wrapped.at<double>(0, t), golden, 1e-12) << t;
    if (t > 0) {
      EXPECT_NEAR(replicated.at<double>(0, t), t <= 9 ? golden : 0.0, 1e-12) << t;
    }
  }
  // A point at t = 0 smoothed sees the impulse only from the replicated frame 0's side:
  // sum over the source frames -8..0 clamped to 0, which hold 0, plus frame 1 at j = 1.
  EXPECT_NEAR(replicated.at<double>(0, 0), std::exp(-1 / 8.0) / z, 1e-12);
  // sigma = 0: a copy.
  options.sigma_frames = 0;
  EXPECT_EQ(cv::norm(SmoothTransitions(rows, true, options), rows_double, cv::NORM_INF), 0.0);
}

// (4) 3000 normal points with colour variation and noise, 30 with a short glint: all 30
// flagged and no normal point at the default lambda; precision-recall over lambda.
TEST(DiscriminationTest, SyntheticSurfaceFindsGlints) {
  const Surface surface = MakeSurface(3000, 30, 360, 3.0, 2024);
  const auto start = std::chrono::steady_clock::now();
  const DiscriminationResult result = DiscriminateSurface(surface.transitions, true, PaperOptions());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(result.points, 3030);
  EXPECT_EQ(result.inspected, 3030);
  EXPECT_EQ(result.uninspected, 0);
  EXPECT_TRUE(result.lambda_from_spread);
  EXPECT_EQ(result.feature_dimension, 180);
  EXPECT_GT(result.components, 0);
  EXPECT_GE(result.explained_variance, 0.95);
  EXPECT_EQ(CountFlagged(result, surface.abnormal, true), 30);
  EXPECT_EQ(CountFlagged(result, surface.abnormal, false), 0);
  EXPECT_EQ(result.abnormal, 30);
  EXPECT_NEAR(result.lambda, result.distance_median + 10.0 * 1.4826 * result.distance_mad,
              1e-9 * result.lambda);
  double weakest_glint = std::numeric_limits<double>::infinity(), strongest_normal = 0;
  for (int i = 0; i < result.points; ++i) {
    if (surface.abnormal[i]) {
      weakest_glint = std::min(weakest_glint, result.distance[i]);
    } else {
      strongest_normal = std::max(strongest_normal, result.distance[i]);
    }
  }
  std::cout << "3030 x 360 surface: " << seconds << " s, " << result.components << " components ("
            << result.explained_variance << " of the variance), lambda " << result.lambda
            << ", median d " << result.distance_median << ", MAD " << result.distance_mad
            << ", largest normal d " << strongest_normal << ", smallest glint d " << weakest_glint
            << "\n";

  // Precision and recall over lambda: everything flagged at 0, nothing far above the glints.
  const std::vector<double> lambdas = {0.0, strongest_normal, result.lambda, weakest_glint,
                                       1e3 * weakest_glint};
  const std::vector<PrecisionRecall> table =
      PrecisionRecallOverLambda(result.distance, surface.abnormal, lambdas);
  ASSERT_EQ(table.size(), lambdas.size());
  EXPECT_EQ(table[0].true_positives, 30);
  EXPECT_EQ(table[0].false_positives, 3000);
  EXPECT_NEAR(table[0].precision, 30.0 / 3030, 1e-12);
  EXPECT_EQ(table[1].precision, 1.0);  // strictly above the largest normal distance
  EXPECT_EQ(table[1].recall, 1.0);
  EXPECT_EQ(table[2].f_measure, 1.0);
  EXPECT_EQ(table[3].true_positives, 29);  // the weakest glint is not above itself
  EXPECT_EQ(table[3].false_negatives, 1);
  EXPECT_NEAR(table[3].recall, 29.0 / 30, 1e-12);
  EXPECT_TRUE(std::isnan(table[4].precision));  // nothing flagged
  EXPECT_EQ(table[4].recall, 0.0);
  for (const PrecisionRecall& row : table) {
    std::cout << "lambda " << row.lambda << ": precision " << row.precision << ", recall "
              << row.recall << ", F " << row.f_measure << "\n";
  }

  // Weaker glints (20 to 60 grey levels over noise of 3): still no false positive, and the
  // strongest ones are found.
  const Surface weak = MakeSurface(3000, 30, 360, 3.0, 2025, 20.0, 60.0);
  const DiscriminationResult weak_result = DiscriminateSurface(weak.transitions, true, PaperOptions());
  const int weak_found = CountFlagged(weak_result, weak.abnormal, true);
  std::cout << "glints of 20-60: " << weak_found << " / 30 flagged, "
            << CountFlagged(weak_result, weak.abnormal, false) << " normal points flagged\n";
  EXPECT_EQ(CountFlagged(weak_result, weak.abnormal, false), 0);
  EXPECT_GE(weak_found, 5);
}

// The default lambda_mads flags nothing on pure-noise surfaces of 5000 points, with and
// without smoothing and on a window of the turn; the time of 5000 x 360.
TEST(DiscriminationTest, NoiseSurfaceFlagsNothing) {
  struct Case {
    double sigma;
    bool periodic;
    int frames;
  };
  double worst = 0;
  for (const Case& c : {Case{1.0, true, 360}, Case{0.0, true, 360}, Case{2.0, true, 360},
                        Case{1.0, false, 120}, Case{1.0, false, 40}}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      const Surface surface = MakeSurface(5000, 0, c.frames, 3.0, 100 * c.frames + seed);
      DiscriminationOptions options = PaperOptions();
      options.sigma_frames = c.sigma;
      const auto start = std::chrono::steady_clock::now();
      const DiscriminationResult result =
          DiscriminateSurface(surface.transitions, c.periodic, options);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double largest = LargestNormalisedDistance(result);
      worst = std::max(worst, largest);
      std::cout << "noise 5000 x " << c.frames << " sigma " << c.sigma << " periodic " << c.periodic
                << " seed " << seed << ": " << seconds << " s, " << result.components
                << " components, largest (d - median) / (1.4826 MAD) " << largest << "\n";
      EXPECT_EQ(result.abnormal, 0);
    }
  }
  std::cout << "worst normalised distance on noise: " << worst << " (default lambda_mads "
            << DiscriminationOptions().lambda_mads << ")\n";
}

// (5) With 20% outliers the median centroid stays with the normal points: the outliers
// are flagged and the normal points are not; the mean is pulled towards the outliers.
TEST(DiscriminationTest, RobustCentroidResistsOutliers) {
  const Surface surface = MakeSurface(800, 200, 360, 3.0, 99, 100.0, 150.0);
  DiscriminationOptions options = PaperOptions();
  const DiscriminationResult median = DiscriminateSurface(surface.transitions, true, options);
  EXPECT_EQ(CountFlagged(median, surface.abnormal, true), 200);
  EXPECT_EQ(CountFlagged(median, surface.abnormal, false), 0);
  options.centroid = SurfaceCentroid::kTrimmedMean;
  const DiscriminationResult trimmed = DiscriminateSurface(surface.transitions, true, options);
  EXPECT_EQ(CountFlagged(trimmed, surface.abnormal, true), 200);
  EXPECT_EQ(CountFlagged(trimmed, surface.abnormal, false), 0);
  // The mean centroid, with the same threshold: the normal points' distances grow by the
  // pull, the outliers' shrink.
  options.centroid = SurfaceCentroid::kMean;
  options.lambda = median.lambda;
  const DiscriminationResult mean = DiscriminateSurface(surface.transitions, true, options);
  EXPECT_EQ(mean.components, median.components);  // the PCA does not depend on the centroid
  std::vector<double> normal_median, normal_mean, outlier_median, outlier_mean;
  for (int i = 0; i < median.points; ++i) {
    (surface.abnormal[i] ? outlier_median : normal_median).push_back(median.distance[i]);
    (surface.abnormal[i] ? outlier_mean : normal_mean).push_back(mean.distance[i]);
  }
  auto middle = [](std::vector<double> values) {
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return values[values.size() / 2];
  };
  const double pulled = middle(normal_mean) / middle(normal_median);
  const double outliers_closer = middle(outlier_median) / middle(outlier_mean);
  const int normals_flagged = CountFlagged(mean, surface.abnormal, false);
  const int outliers_found = CountFlagged(mean, surface.abnormal, true);
  std::cout << "20% outliers: median centroid flags "
            << CountFlagged(median, surface.abnormal, true) << " / 200 outliers, "
            << CountFlagged(median, surface.abnormal, false) << " normal; mean centroid "
            << "at the same lambda " << median.lambda << " flags " << outliers_found
            << " outliers, " << normals_flagged << " normal points; normal median distance x"
            << pulled << ", outlier median distance / " << outliers_closer << "\n";
  EXPECT_GT(pulled, 2.0);
  EXPECT_GT(outliers_closer, 1.1);
  EXPECT_GT(normals_flagged, 400);  // the pull alone puts most normal points beyond lambda
}

// (6) Rows with NaN (not visible in some frame) are uninspected, left out of the counts and
// the statistics; a surface seen in too few frames is not judged at all.
TEST(DiscriminationTest, NaNRowsAreUninspected) {
  Surface surface = MakeSurface(500, 5, 90, 3.0, 5);
  const DiscriminationResult clean = DiscriminateSurface(surface.transitions, false, PaperOptions());
  cv::Mat with_nan;
  cv::vconcat(surface.transitions, cv::Mat(3, 90, CV_32F, cv::Scalar(100.0f)), with_nan);
  with_nan.at<float>(505, 0) = std::numeric_limits<float>::quiet_NaN();
  with_nan.at<float>(506, 45) = std::numeric_limits<float>::quiet_NaN();
  with_nan.at<float>(507, 89) = std::numeric_limits<float>::infinity();
  with_nan.at<float>(3, 10) = std::numeric_limits<float>::quiet_NaN();  // a normal point
  const DiscriminationResult result = DiscriminateSurface(with_nan, false, PaperOptions());
  EXPECT_EQ(result.points, 508);
  EXPECT_EQ(result.inspected, 504);
  EXPECT_EQ(result.uninspected, 4);
  for (const int row : {3, 505, 506, 507}) {
    EXPECT_EQ(result.status[row], PointStatus::kUninspected) << row;
    EXPECT_TRUE(std::isnan(result.distance[row])) << row;
  }
  EXPECT_EQ(result.abnormal, 5);
  for (int row = 500; row < 505; ++row) EXPECT_EQ(result.status[row], PointStatus::kAbnormal);
  // Only the inspected points count: the statistics equal those of the clean surface
  // without row 3.
  cv::Mat without_3;
  cv::vconcat(surface.transitions.rowRange(0, 3), surface.transitions.rowRange(4, 505), without_3);
  const DiscriminationResult reference = DiscriminateSurface(without_3, false, PaperOptions());
  EXPECT_DOUBLE_EQ(result.lambda, reference.lambda);
  EXPECT_DOUBLE_EQ(result.distance_median, reference.distance_median);
  EXPECT_DOUBLE_EQ(result.distance[4], reference.distance[3]);
  EXPECT_EQ(result.components, reference.components);
  EXPECT_EQ(clean.inspected, 505);
  // The NaN rows' features are NaN.
  const cv::Mat features = TransitionFeatures(with_nan, false, PaperOptions());
  EXPECT_TRUE(std::isnan(features.at<double>(505, 1)));
  EXPECT_FALSE(std::isnan(features.at<double>(504, 1)));
  // Too few frames, or too few inspected points: nothing is judged.
  const DiscriminationResult short_surface =
      DiscriminateSurface(surface.transitions.colRange(0, 3), true, PaperOptions());
  EXPECT_EQ(short_surface.inspected, 0);
  EXPECT_EQ(short_surface.uninspected, 505);
  EXPECT_FALSE(short_surface.message.empty());
  EXPECT_EQ(short_surface.status[0], PointStatus::kUninspected);
  const DiscriminationResult few = DiscriminateSurface(surface.transitions.rowRange(0, 9), true, PaperOptions());
  EXPECT_EQ(few.inspected, 0);
  EXPECT_EQ(few.uninspected, 9);
  EXPECT_FALSE(few.message.empty());
}

// A fixed lambda is used as given; identical points have MAD 0 and nothing is flagged.
TEST(DiscriminationTest, FixedLambdaAndDegenerateSpread) {
  const Surface surface = MakeSurface(300, 3, 72, 2.0, 8);
  DiscriminationOptions options = PaperOptions();
  options.lambda = 1e12;
  const DiscriminationResult none = DiscriminateSurface(surface.transitions, true, options);
  EXPECT_EQ(none.lambda, 1e12);
  EXPECT_FALSE(none.lambda_from_spread);
  EXPECT_EQ(none.abnormal, 0);
  options.max_components = 2;
  const DiscriminationResult capped = DiscriminateSurface(surface.transitions, true, options);
  EXPECT_EQ(capped.components, 2);
  cv::Mat same;
  cv::repeat(Cosine(72, 3, 20.0, 90.0), 50, 1, same);
  const DiscriminationResult flat = DiscriminateSurface(same, true, PaperOptions());
  EXPECT_EQ(flat.inspected, 50);
  EXPECT_EQ(flat.abnormal, 0);
  EXPECT_EQ(flat.components, 0);
}

// (7) Bad options and input: InputError naming the field.
TEST(DiscriminationTest, BadOptionsThrowInputError) {
  const cv::Mat rows = Cosine(36, 2, 1.0, 0.0);
  auto with = [&](const std::function<void(DiscriminationOptions&)>& change) {
    return [&rows, change] {
      DiscriminationOptions options = PaperOptions();
      change(options);
      DiscriminateSurface(rows, true, options);
    };
  };
  const std::string file = "<options>";
  testing::ExpectInputErrorAt(with([](auto& o) { o.sigma_frames = -1; }), file, "sigma_frames");
  testing::ExpectInputErrorAt(with([](auto& o) { o.sigma_frames = std::nan(""); }), file, "sigma_frames");
  testing::ExpectInputErrorAt(with([](auto& o) { o.radius_sigmas = 0; }), file, "radius_sigmas");
  testing::ExpectInputErrorAt(with([](auto& o) { o.max_harmonic = -1; }), file, "max_harmonic");
  testing::ExpectInputErrorAt(with([](auto& o) { o.variance_fraction = 0; }), file, "variance_fraction");
  testing::ExpectInputErrorAt(with([](auto& o) { o.variance_fraction = 1.5; }), file, "variance_fraction");
  testing::ExpectInputErrorAt(with([](auto& o) { o.max_components = -2; }), file, "max_components");
  testing::ExpectInputErrorAt(with([](auto& o) { o.centroid = static_cast<SurfaceCentroid>(7); }), file,
                   "centroid");
  testing::ExpectInputErrorAt(with([](auto& o) { o.trim_fraction = 0.5; }), file, "trim_fraction");
  testing::ExpectInputErrorAt(with([](auto& o) { o.lambda = std::nan(""); }), file, "lambda");
  testing::ExpectInputErrorAt(with([](auto& o) { o.lambda_mads = 0; }), file, "lambda_mads");
  testing::ExpectInputErrorAt(with([](auto& o) { o.min_frames = 1; }), file, "min_frames");
  testing::ExpectInputErrorAt(with([](auto& o) { o.min_inspected_points = 1; }), file, "min_inspected_points");
  testing::ExpectInputErrorAt([] { TransitionFeatures(cv::Mat(3, 10, CV_8U, cv::Scalar(0)), true); },
                   "<transitions>", "type");
  testing::ExpectInputErrorAt([] { TransitionFeatures(cv::Mat(), true); }, "<transitions>", "size");
  testing::ExpectInputErrorAt(
      [] {
        PrecisionRecallOverLambda({1.0, 2.0}, {true}, {1.0});
      },
      "<precision recall>", "truth");
}

}  // namespace
}  // namespace cadinspect
