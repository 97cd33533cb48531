#include "cadinspect/inspect/pores/inspectable_region.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <tuple>
#include <vector>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void InspectableRegionOptions::Check() const {
  if (!(max_cosine_distance >= 0 && max_cosine_distance <= 1))
    throw InputError("<options>", "max_cosine_distance", "expected 0..1");
  if (part < -1) throw InputError("<options>", "part", "expected -1 (any) or a part index");
  if (closing_diameter_px < 0 || closing_diameter_px > 1001)
    throw InputError("<options>", "closing_diameter_px", "expected 0..1001 px");
}

cv::Rect LargestInscribedRectangle(const cv::Mat& mask) {
  CADINSPECT_CHECK(mask.type() == CV_8UC1) << "expected a CV_8U mask";
  const int width = mask.cols;
  std::vector<int> height(static_cast<std::size_t>(width) + 1, 0);  // sentinel 0 at width
  std::vector<int> stack;
  stack.reserve(static_cast<std::size_t>(width) + 1);
  cv::Rect best;
  long best_area = 0;
  // Key of a candidate: larger area first, then smaller bottom row (rows are visited in
  // order, so an equal area of a later row never wins), smaller left, greater height.
  for (int y = 0; y < mask.rows; ++y) {
    const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < width; ++x) height[static_cast<std::size_t>(x)] = row[x] ? height[static_cast<std::size_t>(x)] + 1 : 0;
    stack.clear();
    bool best_in_row = false;
    for (int x = 0; x <= width; ++x) {
      const int h = height[static_cast<std::size_t>(x)];
      while (!stack.empty() && height[static_cast<std::size_t>(stack.back())] >= h) {
        const int bar = height[static_cast<std::size_t>(stack.back())];
        stack.pop_back();
        const int left = stack.empty() ? 0 : stack.back() + 1;
        const long area = static_cast<long>(bar) * (x - left);
        if (area <= 0) continue;
        const bool better = area > best_area ||
                            (area == best_area && best_in_row &&
                             std::make_tuple(left, -bar) < std::make_tuple(best.x, -best.height));
        if (better) {
          best_area = area;
          best = cv::Rect(left, y - bar + 1, x - left, bar);
          best_in_row = true;
        }
      }
      stack.push_back(x);
    }
  }
  return best;
}

InspectableRegion FindInspectableRegion(const cv::Mat& normal, const cv::Mat& part_id,
                                        const InspectableRegionOptions& options) {
  options.Check();
  CADINSPECT_CHECK(normal.type() == CV_32FC3) << "expected the CV_32FC3 normal buffer";
  if (options.part >= 0) {
    CADINSPECT_CHECK(part_id.type() == CV_32SC1 && part_id.size() == normal.size()) << "part_id buffer needed";
  }
  InspectableRegion region;
  region.facing = cv::Mat::zeros(normal.size(), CV_8U);
  const float limit = static_cast<float>(1.0 - options.max_cosine_distance);
  for (int y = 0; y < normal.rows; ++y) {
    const cv::Vec3f* n = normal.ptr<cv::Vec3f>(y);
    const int* part = options.part >= 0 ? part_id.ptr<int>(y) : nullptr;
    std::uint8_t* out = region.facing.ptr<std::uint8_t>(y);
    for (int x = 0; x < normal.cols; ++x) {
      // Background has n = 0: |n . z| = 0, cosine distance 1, never inside unless T1 = 1.
      const bool hit = part ? part[x] == options.part : (n[x][0] != 0 || n[x][1] != 0 || n[x][2] != 0);
      out[x] = hit && std::abs(n[x][2]) >= limit ? 1 : 0;
    }
  }
  region.facing_pixels = cv::countNonZero(region.facing);
  if (options.closing_diameter_px > 1) {
    const cv::Mat disc = cv::getStructuringElement(
        cv::MORPH_ELLIPSE, cv::Size(options.closing_diameter_px, options.closing_diameter_px));
    // OpenCV's default border (neutral for dilation and for erosion): the image border
    // neither fills nor erodes the mask.
    cv::morphologyEx(region.facing, region.mask, cv::MORPH_CLOSE, disc);
  } else {
    region.mask = region.facing.clone();
  }
  region.mask_pixels = cv::countNonZero(region.mask);
  region.rectangle = LargestInscribedRectangle(region.mask);
  return region;
}

}  // namespace cadinspect
