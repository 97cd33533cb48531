// Image keypoints in a fixed order and Lowe-ratio matching, shared by model-based PnP
// (AKAZE, model_pnp.h) and the top-view refinement (SIFT, top_view_refinement.h).
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>

#include <utility>
#include <vector>

namespace cadinspect {

// A one-channel image as 8-bit grey: CV_8U as it is, float (0..1) scaled and saturated.
cv::Mat ToGrey8(const cv::Mat& image);

// A one-channel image as CV_32F in 0..1 (CV_8U scaled by 1/255, float as it is),
// smoothed by a Gaussian of `sigma` pixels (0: none), borders replicated.
cv::Mat SmoothedFloat(const cv::Mat& grey, double sigma);

struct ImageFeatures {
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;  // one row per keypoint
};

// The strongest max_features (0: all) of a detector's keypoints, ordered by response,
// then position, size and orientation, so that the result does not depend on the order
// OpenCV's threads found them in.
ImageFeatures OrderedFeatures(const std::vector<cv::KeyPoint>& keypoints, const cv::Mat& descriptors, int max_features);

// (index in a, index in b) pairs whose best match in b passes Lowe's ratio test against
// the second best, and with `mutual` is also the best match back. norm: cv::NORM_L2
// (SIFT) or cv::NORM_HAMMING (binary descriptors).
std::vector<std::pair<int, int>> RatioMatches(const ImageFeatures& a, const ImageFeatures& b, int norm, double ratio,
                                              bool mutual);

}  // namespace cadinspect
