#include "cadinspect/localize/image_features.h"

#include <algorithm>
#include <numeric>

#include "cadinspect/util/check.h"

namespace cadinspect {

cv::Mat ToGrey8(const cv::Mat& image) {
  CADINSPECT_CHECK(image.channels() == 1) << "grey images only";
  if (image.type() == CV_8U) return image;
  CADINSPECT_CHECK(image.depth() == CV_32F || image.depth() == CV_64F) << "CV_8U or float images";
  cv::Mat grey;
  image.convertTo(grey, CV_8U, 255.0);  // saturating
  return grey;
}

ImageFeatures OrderedFeatures(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors, int max_features) {
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint& ka = keypoints[static_cast<std::size_t>(a)];
    const cv::KeyPoint& kb = keypoints[static_cast<std::size_t>(b)];
    if (ka.response != kb.response) return ka.response > kb.response;
    if (ka.pt.y != kb.pt.y) return ka.pt.y < kb.pt.y;
    if (ka.pt.x != kb.pt.x) return ka.pt.x < kb.pt.x;
    if (ka.size != kb.size) return ka.size < kb.size;
    return ka.angle < kb.angle;
  });
  if (max_features > 0 && static_cast<int>(order.size()) > max_features) order.resize(static_cast<std::size_t>(max_features));
  ImageFeatures features;
  features.keypoints.reserve(order.size());
  if (order.empty()) return features;
  features.descriptors.create(static_cast<int>(order.size()), descriptors.cols, descriptors.type());
  for (std::size_t i = 0; i < order.size(); ++i) {
    features.keypoints.push_back(keypoints[static_cast<std::size_t>(order[i])]);
    descriptors.row(order[i]).copyTo(features.descriptors.row(static_cast<int>(i)));
  }
  return features;
}

std::vector<std::pair<int, int>> RatioMatches(const ImageFeatures& a, const ImageFeatures& b, int norm, double ratio,
                                              bool mutual) {
  std::vector<std::pair<int, int>> pairs;
  if (a.keypoints.size() < 2 || b.keypoints.size() < 2) return pairs;
  cv::BFMatcher matcher(norm, false);
  std::vector<std::vector<cv::DMatch>> forward;
  matcher.knnMatch(a.descriptors, b.descriptors, forward, 2);
  std::vector<cv::DMatch> backward;
  if (mutual) matcher.match(b.descriptors, a.descriptors, backward);
  for (const auto& knn : forward) {
    if (knn.size() < 2) continue;
    const cv::DMatch& best = knn[0];
    if (!(best.distance < ratio * knn[1].distance)) continue;
    if (mutual && backward[static_cast<std::size_t>(best.trainIdx)].trainIdx != best.queryIdx) continue;
    pairs.emplace_back(best.queryIdx, best.trainIdx);
  }
  return pairs;
}

}  // namespace cadinspect
