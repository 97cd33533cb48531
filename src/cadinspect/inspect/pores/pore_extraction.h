// Pore extraction (paper 003 §4.3.3, §5.4): the pores of a backlit mesh screen are the
// bright blobs of a grey image. Inside a rectangle (the inspectable region) the image is
// thresholded (Otsu inside the rectangle by default), split into 8-connected components
// (cv::connectedComponentsWithStats) and every component gives a pore: its sub-pixel
// centroid, its pixel area and its bounding box. Components touching the rectangle's
// border (a pore cut by the region: its centroid and area would be wrong) and components
// smaller than `min_area_px` (noise, specks) are dropped and counted.
//
// The same function extracts the designed pores from the rendered reference and the
// captured pores from the camera image, so both sets are measured the same way.
//
// Pixel coordinates are the renderer's: pixel (0, 0) is the centre of the top-left
// pixel, so a blob covering pixels 10..12 in x has centroid x = 11.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

namespace cadinspect {

struct PoreExtractionOptions {
  enum class Threshold {
    kOtsu,   // Otsu's threshold of the rectangle's pixels (256 bins over their range)
    kFixed,  // `threshold`
  };
  Threshold method = Threshold::kOtsu;
  // Fixed threshold on the 0..1 scale (CV_8U images are divided by 255); a pixel is a
  // pore pixel when it is above it (bright_pores) or below it (!bright_pores).
  double threshold = 0.5;
  bool bright_pores = true;  // backlight: pores are bright, the printed material dark
  // Otsu on a rectangle whose two classes differ by less than this (0..1 scale) finds
  // no pores: an all-dark (every pore clogged) or all-bright rectangle has nothing to split.
  double min_contrast = 0.1;
  double min_area_px = 4;    // smaller components are dropped
  bool drop_border = true;   // drop components touching the rectangle's border
  // Centroid weighted by how far each pixel is past the threshold instead of the plain
  // mean of the component's pixel centres.
  bool intensity_weighted = false;
  int connectivity = 8;      // 4 or 8

  void Check() const;  // InputError("<options>", field, ...)
};

struct ExtractedPore {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();  // image pixels (not ROI pixels)
  double area_px = 0;                                  // pixel count
  cv::Rect bbox;                                       // image pixels
  int label = 0;  // its label in PoreExtractionResult::labels: index in `pores` + 1
};

struct PoreExtractionResult {
  std::vector<ExtractedPore> pores;  // in row-major order of their first pixel
  cv::Rect roi;                      // the rectangle, clipped to the image
  cv::Mat labels;                    // CV_32S, roi-sized: pore index + 1, 0 = not a kept pore's pixel
  double threshold = 0;              // used (0..1 scale)
  bool low_contrast = false;         // Otsu found less than min_contrast: no pores
  int components = 0;                // connected components before dropping
  int dropped_border = 0;
  int dropped_small = 0;
};

// image: CV_8UC1 or CV_32FC1 (0..1 for the fixed threshold and min_contrast to mean
// what they say). roi: clipped to the image; an empty rectangle gives no pores.
PoreExtractionResult ExtractPores(const cv::Mat& image, const cv::Rect& roi,
                                  const PoreExtractionOptions& options = {});

// The centroids of a set of pores (for matching).
std::vector<Eigen::Vector2d> Centroids(const std::vector<ExtractedPore>& pores);

}  // namespace cadinspect
