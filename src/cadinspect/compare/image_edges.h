// Image edges for edgelet matching (paper 000 §4.3): Canny edges and the gradient at
// every pixel, so that a match can be checked for orientation.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

namespace cadinspect {

struct CannyOptions {
  double low_threshold = 30;    // t_l of Canny's hysteresis
  double high_threshold = 90;   // t_h
  double blur_sigma_px = 1.0;   // Gaussian smoothing before Canny (0: none)
  bool l2_gradient = true;      // Canny's exact gradient magnitude

  void Check() const;  // InputError("<options>", field, ...)
};

struct ImageEdges {
  cv::Mat edges;  // CV_8U, 255 on an edge pixel
  cv::Mat gx;     // CV_32F Sobel x gradient of the smoothed image
  cv::Mat gy;     // CV_32F Sobel y gradient

  bool IsEdge(int x, int y) const { return edges.at<std::uint8_t>(y, x) != 0; }
};

// grey: 8-bit, one channel.
ImageEdges DetectEdges(const cv::Mat& grey, const CannyOptions& options = {});

// The image at scales 1, 1/2, 1/4, ... (`levels` images, cv::pyrDown each time; level
// 0 is `grey` itself): the levels of a coarse-to-fine edge pyramid.
std::vector<cv::Mat> HalvingPyramid(const cv::Mat& grey, int levels);

}  // namespace cadinspect
