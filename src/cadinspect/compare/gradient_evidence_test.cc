// Contrast-invariant evidence: the noise estimate against the sample statistics of pure
// noise, support of a step edge at any contrast above the noise, the chance level on
// noise and texture, and the binomial tail against a direct sum.
#include "cadinspect/compare/gradient_evidence.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <numbers>
#include <random>
#include <tuple>
#include <vector>
#include <algorithm>

#include "cadinspect/compare/image_edges.h"
#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

cv::Mat NoiseImage(int width, int height, double mean, double sigma, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal(mean, sigma);
  cv::Mat image(height, width, CV_8U);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::clamp(std::lround(normal(random)), 0L, 255L));
  return image;
}

// A vertical step at x = 160 (dark left, bright right) of the given contrast, with noise.
cv::Mat StepImage(double low, double high, double sigma, unsigned seed) {
  std::mt19937 random(seed);
  std::normal_distribution<double> normal(0, sigma);
  cv::Mat image(240, 320, CV_8U);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      image.at<std::uint8_t>(y, x) =
          static_cast<std::uint8_t>(std::clamp(std::lround((x < 160 ? low : high) + normal(random)), 0L, 255L));
  return image;
}

// Edgelets along x = 159.5 (normal +x), every 2 px.
std::vector<ProjectedEdgelet> VerticalEdgelets(double x) {
  std::vector<ProjectedEdgelet> edgelets;
  for (int y = 20; y < 220; y += 2) {
    ProjectedEdgelet e;
    e.pixel = {x, y};
    e.normal = {1, 0};
    e.in_image = true;
    edgelets.push_back(e);
  }
  return edgelets;
}

TEST(GradientEvidenceTest, NoiseLevelMatchesTheGradientsSampleDeviation) {
  for (double sigma : {2.0, 6.0}) {
    const cv::Mat image = NoiseImage(320, 240, 128, sigma, 7);
    EvidenceOptions options;
    const GradientEvidence evidence = ComputeGradientEvidence(image, options);
    // Independent: the sample standard deviation of one gradient component is the
    // Rayleigh scale of the magnitude.
    cv::Scalar mean, deviation;
    cv::meanStdDev(evidence.gx, mean, deviation);
    EXPECT_NEAR(evidence.median_noise, deviation[0], 0.15 * deviation[0]) << "sigma " << sigma;
    // Few edge pixels on pure noise at 3 noise levels: the Rayleigh tail is exp(-4.5) =
    // 1.1 %; with the estimate up to 15 % low (allowed above), exp(-3.25) = 3.9 %.
    EXPECT_LT(cv::countNonZero(evidence.edges), 0.045 * image.total()) << "sigma " << sigma;
  }
}

TEST(GradientEvidenceTest, AStepIsSupportedAtAnyContrastAboveTheNoise) {
  EvidenceOptions options;
  for (double scale : {1.0, 0.3}) {  // the same scene under dim light
    const cv::Mat image = StepImage(100 * scale, 140 * scale, 2 * scale, 3);
    const GradientEvidence evidence = ComputeGradientEvidence(image, options);
    const auto edgelets = VerticalEdgelets(159.5);
    const SupportCount count = CountSupport(evidence, edgelets, std::vector<std::uint8_t>(edgelets.size(), 1), options);
    EXPECT_EQ(count.tested, static_cast<int>(edgelets.size()));
    EXPECT_GE(count.supported, static_cast<int>(0.95 * edgelets.size())) << "scale " << scale;
    EXPECT_LT(count.chance, 0.1) << "scale " << scale;
    EXPECT_LT(Log10Nfa(count.tested, count.supported, count.chance, 1.0 / 3, 10), -10) << "scale " << scale;
  }
  // Canny at the paper's fixed 30/90 does not see the dim one.
  const ImageEdges dim = DetectEdges(StepImage(30, 42, 0.6, 3));
  EXPECT_EQ(cv::countNonZero(dim.edges), 0);
}

TEST(GradientEvidenceTest, OrientationAndDistanceDecideSupport) {
  const GradientEvidence evidence = ComputeGradientEvidence(StepImage(100, 140, 2, 5));
  EvidenceOptions options;
  const double cos_tol = std::cos(options.orientation_tolerance_deg * M_PI / 180);
  EXPECT_FALSE(std::isnan(SupportOffset(evidence, {157.5, 100}, {1, 0}, 3, cos_tol)));   // 2 px away, found
  EXPECT_NEAR(SupportOffset(evidence, {157, 100}, {1, 0}, 3, cos_tol), 2.0, 1.0);
  EXPECT_TRUE(std::isnan(SupportOffset(evidence, {150, 100}, {1, 0}, 3, cos_tol)));     // 10 px away
  EXPECT_TRUE(std::isnan(SupportOffset(evidence, {159.5, 100}, {0, 1}, 3, cos_tol)));   // wrong orientation
  const double d = std::sqrt(0.5);
  EXPECT_TRUE(std::isnan(SupportOffset(evidence, {159.5, 100}, {d, d}, 3, cos_tol)));   // 45 degrees off
}

TEST(GradientEvidenceTest, OnNoiseAndTextureSupportIsAtChanceLevel) {
  EvidenceOptions options;
  // Texture: noise smoothed to a few pixels' correlation, strong contrast.
  cv::Mat texture = NoiseImage(320, 240, 128, 40, 11);
  cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.5);
  for (const cv::Mat& image : {NoiseImage(320, 240, 128, 5, 9), texture}) {
    const GradientEvidence evidence = ComputeGradientEvidence(image, options);
    const auto edgelets = VerticalEdgelets(159.5);
    const SupportCount count = CountSupport(evidence, edgelets, std::vector<std::uint8_t>(edgelets.size(), 1), options);
    EXPECT_GT(Log10Nfa(count.tested, count.supported, count.chance, 1.0 / 3, 10), 0)
        << count.supported << " of " << count.tested << " at chance " << count.chance;
    EXPECT_NEAR(static_cast<double>(count.supported) / count.tested, count.chance, 0.15);
  }
}

// The fast paths (the tile quantile through a histogram, the non-maximum suppression
// four pixels at a time) against the definitions written directly: a full sort of each
// tile and a per-pixel comparison with the two neighbours across the gradient. Images
// with texture, steps, saturation and odd sizes (tiles cut at the border, a scalar tail
// in each row), noise tiles of several sizes, and one so noisy (no blur) that the tile
// quantiles lie beyond the histogram's clip.
TEST(GradientEvidenceTest, EqualsTheDirectDefinitionOnTexturedImages) {
  std::mt19937 random(11);
  for (const auto& [width, height, tile, sigma, blur] :
       {std::tuple{333, 201, 48, 3.0, 1.0}, std::tuple{640, 480, 17, 3.0, 1.0}, std::tuple{97, 53, 64, 3.0, 1.0},
        std::tuple{200, 150, 32, 30.0, 0.0}, std::tuple{150, 333, 48, 3.0, 2.6}}) {
    cv::Mat image = NoiseImage(width, height, 110, sigma, random());
    for (int i = 0; i < 12; ++i) {  // bright and dark rectangles, some saturated
      const int x = static_cast<int>(random() % width), y = static_cast<int>(random() % height);
      cv::rectangle(image, cv::Rect(x, y, 5 + static_cast<int>(random() % 80), 5 + static_cast<int>(random() % 60)),
                    cv::Scalar(static_cast<double>(random() % 256)), cv::FILLED);
    }
    cv::GaussianBlur(image, image, cv::Size(0, 0), 0.7);
    EvidenceOptions options;
    options.noise_tile_px = tile;
    options.blur_sigma_px = blur;
    const GradientEvidence evidence = ComputeGradientEvidence(image, options);
    if (sigma > 10) {
      EXPECT_GT(evidence.median_noise * std::sqrt(-2.0 * std::log(1.0 - options.noise_quantile)), 32.0);
    }
    // The gradient against OpenCV's whole-image calls (the evidence works in bands).
    cv::Mat smooth = image, gx, gy;
    if (blur > 0) cv::GaussianBlur(image, smooth, cv::Size(0, 0), blur, blur, cv::BORDER_REPLICATE);
    cv::Sobel(smooth, gx, CV_32F, 1, 0, 3, 1, 0, cv::BORDER_REPLICATE);
    cv::Sobel(smooth, gy, CV_32F, 0, 1, 3, 1, 0, cv::BORDER_REPLICATE);
    EXPECT_EQ(cv::norm(gx, evidence.gx, cv::NORM_INF), 0.0) << width << "x" << height;
    EXPECT_EQ(cv::norm(gy, evidence.gy, cv::NORM_INF), 0.0) << width << "x" << height;
    const double rayleigh = std::sqrt(-2.0 * std::log(1.0 - options.noise_quantile));
    const int tiles_x = (width + tile - 1) / tile, tiles_y = (height + tile - 1) / tile;
    cv::Mat tiles(tiles_y, tiles_x, CV_32F);
    for (int ty = 0; ty < tiles_y; ++ty)
      for (int tx = 0; tx < tiles_x; ++tx) {
        std::vector<float> values;
        for (int y = ty * tile; y < std::min(height, (ty + 1) * tile); ++y)
          for (int x = tx * tile; x < std::min(width, (tx + 1) * tile); ++x) values.push_back(evidence.magnitude.at<float>(y, x));
        std::sort(values.begin(), values.end());
        const float q = values[static_cast<std::size_t>(options.noise_quantile * (values.size() - 1))];
        tiles.at<float>(ty, tx) = static_cast<float>(std::max(options.min_noise, q / rayleigh));
      }
    cv::Mat noise;
    cv::resize(tiles, noise, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    EXPECT_EQ(cv::norm(noise, evidence.noise, cv::NORM_INF), 0.0) << width << "x" << height;
    int differing = 0, edges = 0;
    const cv::Mat& m = evidence.magnitude;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        bool edge = false;
        if (x > 0 && y > 0 && x < width - 1 && y < height - 1 && m.at<float>(y, x) > options.k_sigma * noise.at<float>(y, x)) {
          // The gradient's direction rounded to the nearest of the 8 neighbours, taken
          // pointing down (or right), so that `a` is the neighbour above (or left).
          const double angle = std::atan2(evidence.gy.at<float>(y, x), evidence.gx.at<float>(y, x));
          const double sector = std::lround(angle / (std::numbers::pi / 4)) * std::numbers::pi / 4;
          int dx = static_cast<int>(std::lround(std::cos(sector))), dy = static_cast<int>(std::lround(std::sin(sector)));
          if (dy < 0 || (dy == 0 && dx < 0)) dx = -dx, dy = -dy;
          const float v = m.at<float>(y, x), a = m.at<float>(y - dy, x - dx), b = m.at<float>(y + dy, x + dx);
          edge = v >= a && v > b;
        }
        edges += edge;
        differing += edge != evidence.IsEdge(x, y);
      }
    EXPECT_GT(edges, width * height / 100);
    // Rounding the angle and the code's tangent test can differ only on the 22.5 and
    // 67.5 degree lines.
    EXPECT_LE(differing, edges / 500) << width << "x" << height << ": " << differing << " of " << edges;
  }
}

TEST(GradientEvidenceTest, BinomialTailMatchesADirectSum) {
  for (int n : {1, 7, 40}) {
    for (double p : {0.05, 0.3, 0.8}) {
      for (int k = 0; k <= n; ++k) {
        double direct = 0;
        for (int i = k; i <= n; ++i)
          direct += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0)) * std::pow(p, i) *
                    std::pow(1 - p, n - i);
        EXPECT_NEAR(Log10BinomialTail(n, k, p), std::log10(std::min(1.0, direct)), 1e-9 + 1e-6 * std::abs(std::log10(direct)))
            << n << " " << k << " " << p;
      }
    }
  }
  EXPECT_EQ(Log10BinomialTail(10, 11, 0.5), -std::numeric_limits<double>::infinity());
  // Far in the tail: 500 of 500 at p = 0.1 is 10^-500.
  EXPECT_NEAR(Log10BinomialTail(500, 500, 0.1), -500, 1e-6);
}

TEST(GradientEvidenceTest, BadOptionsNameTheirField) {
  EvidenceOptions options;
  options.k_sigma = 0;
  testing::ExpectInputErrorKey([&] { options.Check(); }, "evidence.k_sigma");
  options = {};
  options.chance_shifts_px = {2};  // inside the search band
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace cadinspect

namespace cadinspect {
namespace {

// Both edge detectors leave the caller's image as it was (DetectEdges once blurred it in
// place, so that every later use of the image, and every later detector, saw it blurred
// once more).
TEST(EdgeDetectorsTest, LeaveTheirInputUntouched) {
  cv::Mat image(120, 160, CV_8U);
  cv::randu(image, 0, 255);
  image(cv::Rect(40, 30, 60, 50)).setTo(230);
  const cv::Mat before = image.clone();
  const ImageEdges canny = DetectEdges(image);
  EXPECT_EQ(cv::countNonZero(image != before), 0) << "DetectEdges changed its input";
  const GradientEvidence evidence = ComputeGradientEvidence(image);
  EXPECT_EQ(cv::countNonZero(image != before), 0) << "ComputeGradientEvidence changed its input";
  // And the same input gives the same edges again.
  EXPECT_EQ(cv::countNonZero(DetectEdges(image).edges != canny.edges), 0);
  EXPECT_EQ(cv::countNonZero(ComputeGradientEvidence(image).edges != evidence.edges), 0);
}

}  // namespace
}  // namespace cadinspect
