// The Hamming ratio matcher against OpenCV's brute-force matcher (the independent
// computation), and its independence of the thread count.
#include <gtest/gtest.h>

#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>

#include <random>

#include "cadinspect/localize/image_features.h"

namespace cadinspect {
namespace {

// `n` random 61-byte descriptors (AKAZE's MLDB size, not a multiple of 8).
ImageFeatures RandomFeatures(int n, std::mt19937* rng) {
  ImageFeatures f;
  f.descriptors.create(n, 61, CV_8U);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < 61; ++c) f.descriptors.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(byte(*rng));
    f.keypoints.emplace_back(cv::Point2f(static_cast<float>(r), 0.f), 5.f);
  }
  return f;
}

// Copies of a's rows with a few bits flipped, shuffled into b among random rows.
void PlantNearCopies(const ImageFeatures& a, ImageFeatures* b, std::mt19937* rng) {
  std::uniform_int_distribution<int> row(0, b->descriptors.rows - 1), bit(0, 61 * 8 - 1), flips(0, 40);
  for (int i = 0; i < a.descriptors.rows; i += 2) {
    const int target = row(*rng);
    a.descriptors.row(i).copyTo(b->descriptors.row(target));
    for (int k = flips(*rng); k > 0; --k) {
      const int which = bit(*rng);
      b->descriptors.at<std::uint8_t>(target, which / 8) ^= static_cast<std::uint8_t>(1 << (which % 8));
    }
  }
}

std::vector<std::pair<int, int>> OpenCvRatioMatches(const ImageFeatures& a, const ImageFeatures& b, double ratio,
                                                    bool mutual) {
  cv::BFMatcher matcher(cv::NORM_HAMMING, false);
  std::vector<std::vector<cv::DMatch>> forward;
  matcher.knnMatch(a.descriptors, b.descriptors, forward, 2);
  std::vector<cv::DMatch> backward;
  if (mutual) matcher.match(b.descriptors, a.descriptors, backward);
  std::vector<std::pair<int, int>> pairs;
  for (const auto& knn : forward) {
    if (knn.size() < 2 || !(knn[0].distance < ratio * knn[1].distance)) continue;
    if (mutual && backward[static_cast<std::size_t>(knn[0].trainIdx)].trainIdx != knn[0].queryIdx) continue;
    pairs.emplace_back(knn[0].queryIdx, knn[0].trainIdx);
  }
  return pairs;
}

TEST(ImageFeaturesTest, HammingRatioMatchesEqualOpenCvsBruteForce) {
  std::mt19937 rng(7);
  const ImageFeatures a = RandomFeatures(700, &rng);
  ImageFeatures b = RandomFeatures(900, &rng);
  PlantNearCopies(a, &b, &rng);
  for (bool mutual : {false, true})
    for (double ratio : {0.8, 0.95}) {
      const auto ours = RatioMatches(a, b, cv::NORM_HAMMING, ratio, mutual);
      const auto theirs = OpenCvRatioMatches(a, b, ratio, mutual);
      EXPECT_GT(ours.size(), 150u) << "the planted copies should match";
      EXPECT_EQ(ours, theirs) << "mutual " << mutual << ", ratio " << ratio;
    }
}

TEST(ImageFeaturesTest, HammingRatioMatchesDoNotDependOnTheThreadCount) {
  std::mt19937 rng(11);
  const ImageFeatures a = RandomFeatures(1200, &rng);
  ImageFeatures b = RandomFeatures(1100, &rng);
  PlantNearCopies(a, &b, &rng);
  // Exact duplicates in b: ties for the mutual check, resolved by the lower index.
  a.descriptors.row(4).copyTo(b.descriptors.row(10));
  a.descriptors.row(4).copyTo(b.descriptors.row(900));
  const auto all = RatioMatches(a, b, cv::NORM_HAMMING, 0.9, true);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const auto one = RatioMatches(a, b, cv::NORM_HAMMING, 0.9, true);
  cv::setNumThreads(threads);
  EXPECT_EQ(all, one);
  EXPECT_EQ(all, OpenCvRatioMatches(a, b, 0.9, true));
}

}  // namespace
}  // namespace cadinspect
