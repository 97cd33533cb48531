#include "cadinspect/compare/image_edges.h"

#include <opencv2/imgproc.hpp>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void CannyOptions::Check() const {
  if (!(low_threshold >= 0)) throw InputError("<options>", "canny_low", "expected >= 0");
  if (!(high_threshold >= low_threshold)) throw InputError("<options>", "canny_high", "expected >= canny_low");
  if (!(blur_sigma_px >= 0 && blur_sigma_px < 20)) throw InputError("<options>", "canny_blur", "expected 0..20 px");
}

ImageEdges DetectEdges(const cv::Mat& grey, const CannyOptions& options) {
  CADINSPECT_CHECK(grey.type() == CV_8UC1) << "DetectEdges needs an 8-bit grey image";
  options.Check();
  // A fresh buffer for the blur: blurring into a header of `grey` would blur the
  // caller's image in place (each call blurred it further).
  cv::Mat smooth;
  if (options.blur_sigma_px > 0)
    cv::GaussianBlur(grey, smooth, cv::Size(0, 0), options.blur_sigma_px);
  else
    smooth = grey;
  ImageEdges out;
  cv::Mat dx, dy;
  cv::Sobel(smooth, dx, CV_16S, 1, 0, 3);
  cv::Sobel(smooth, dy, CV_16S, 0, 1, 3);
  cv::Canny(dx, dy, out.edges, options.low_threshold, options.high_threshold, options.l2_gradient);
  dx.convertTo(out.gx, CV_32F);
  dy.convertTo(out.gy, CV_32F);
  return out;
}

std::vector<cv::Mat> HalvingPyramid(const cv::Mat& grey, int levels) {
  std::vector<cv::Mat> pyramid = {grey};
  for (int l = 1; l < levels; ++l) {
    cv::Mat smaller;
    cv::pyrDown(pyramid.back(), smaller);
    pyramid.push_back(smaller);
  }
  return pyramid;
}

}  // namespace cadinspect
