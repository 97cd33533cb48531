#include "cadinspect/inspect/pores/pore_extraction.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void PoreExtractionOptions::Check() const {
  if (method != Threshold::kOtsu && method != Threshold::kFixed)
    throw InputError("<options>", "method", "expected kOtsu or kFixed");
  if (!(threshold >= 0 && threshold <= 1)) throw InputError("<options>", "threshold", "expected 0..1");
  if (!(min_contrast >= 0 && min_contrast <= 1)) throw InputError("<options>", "min_contrast", "expected 0..1");
  if (!(min_area_px >= 0)) throw InputError("<options>", "min_area_px", "expected >= 0");
  if (connectivity != 4 && connectivity != 8) throw InputError("<options>", "connectivity", "expected 4 or 8");
}

namespace {

constexpr int kBins = 256;

struct Otsu {
  double threshold = 0;  // value between the classes
  double contrast = 0;   // mean of the upper class - mean of the lower class
};

// Otsu's threshold over kBins bins spanning [low, high] of the pixels.
Otsu OtsuThreshold(const cv::Mat& values) {
  double low = 0, high = 0;
  cv::minMaxLoc(values, &low, &high);
  Otsu result;
  result.threshold = low;
  if (!(high > low)) return result;
  const double width = (high - low) / kBins;
  std::array<double, kBins> count{};
  std::array<double, kBins> sum{};
  for (int y = 0; y < values.rows; ++y) {
    const float* row = values.ptr<float>(y);
    for (int x = 0; x < values.cols; ++x) {
      const int bin = std::clamp(static_cast<int>((row[x] - low) / width), 0, kBins - 1);
      count[static_cast<std::size_t>(bin)] += 1;
      sum[static_cast<std::size_t>(bin)] += row[x];
    }
  }
  double total = 0, total_sum = 0;
  for (int b = 0; b < kBins; ++b) {
    total += count[static_cast<std::size_t>(b)];
    total_sum += sum[static_cast<std::size_t>(b)];
  }
  double best = -1, below = 0, below_sum = 0;
  int best_bin = 0;
  for (int b = 0; b + 1 < kBins; ++b) {
    below += count[static_cast<std::size_t>(b)];
    below_sum += sum[static_cast<std::size_t>(b)];
    const double above = total - below;
    if (below <= 0 || above <= 0) continue;
    const double mean_below = below_sum / below;
    const double mean_above = (total_sum - below_sum) / above;
    const double between = below * above * (mean_above - mean_below) * (mean_above - mean_below);
    if (between > best) {  // strict: the first (lowest) of equal splits
      best = between;
      best_bin = b;
      result.contrast = mean_above - mean_below;
    }
  }
  result.threshold = low + (best_bin + 1) * width;  // the upper edge of the lower class
  return result;
}

}  // namespace

PoreExtractionResult ExtractPores(const cv::Mat& image, const cv::Rect& roi_in, const PoreExtractionOptions& options) {
  options.Check();
  CADINSPECT_CHECK(image.type() == CV_8UC1 || image.type() == CV_32FC1) << "expected CV_8UC1 or CV_32FC1 image";
  PoreExtractionResult result;
  result.roi = roi_in & cv::Rect(0, 0, image.cols, image.rows);
  const cv::Rect roi = result.roi;
  result.labels = cv::Mat::zeros(std::max(roi.height, 0), std::max(roi.width, 0), CV_32S);
  if (roi.width <= 0 || roi.height <= 0) return result;

  cv::Mat values;  // CV_32F, 0..1 scale
  if (image.type() == CV_8UC1)
    image(roi).convertTo(values, CV_32F, 1.0 / 255.0);
  else
    values = image(roi);

  if (options.method == PoreExtractionOptions::Threshold::kOtsu) {
    const Otsu otsu = OtsuThreshold(values);
    result.threshold = otsu.threshold;
    if (otsu.contrast < options.min_contrast) {
      result.low_contrast = true;
      return result;
    }
  } else {
    result.threshold = options.threshold;
  }
  const float threshold = static_cast<float>(result.threshold);
  cv::Mat binary(roi.height, roi.width, CV_8U);
  for (int y = 0; y < roi.height; ++y) {
    const float* v = values.ptr<float>(y);
    std::uint8_t* b = binary.ptr<std::uint8_t>(y);
    for (int x = 0; x < roi.width; ++x)
      b[x] = options.bright_pores ? (v[x] >= threshold ? 1 : 0) : (v[x] < threshold ? 1 : 0);
  }

  cv::Mat components;
  const int count = cv::connectedComponents(binary, components, options.connectivity, CV_32S);
  result.components = count - 1;
  // Our own statistics and numbering (row-major order of each component's first pixel),
  // whatever labelling algorithm OpenCV picked.
  struct Stats {
    int order = -1;
    double area = 0, sum_x = 0, sum_y = 0, weight = 0, weighted_x = 0, weighted_y = 0;
    int x0 = std::numeric_limits<int>::max(), y0 = std::numeric_limits<int>::max(), x1 = -1, y1 = -1;
  };
  std::vector<Stats> stats(static_cast<std::size_t>(count));
  std::vector<int> by_order;
  for (int y = 0; y < roi.height; ++y) {
    const int* l = components.ptr<int>(y);
    const float* v = values.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (l[x] == 0) continue;
      Stats& s = stats[static_cast<std::size_t>(l[x])];
      if (s.order < 0) {
        s.order = static_cast<int>(by_order.size());
        by_order.push_back(l[x]);
      }
      s.area += 1;
      s.sum_x += x;
      s.sum_y += y;
      const double w = std::abs(static_cast<double>(v[x]) - result.threshold);
      s.weight += w;
      s.weighted_x += w * x;
      s.weighted_y += w * y;
      s.x0 = std::min(s.x0, x);
      s.y0 = std::min(s.y0, y);
      s.x1 = std::max(s.x1, x);
      s.y1 = std::max(s.y1, y);
    }
  }
  std::vector<int> kept_label(static_cast<std::size_t>(count), 0);
  for (int label : by_order) {
    const Stats& s = stats[static_cast<std::size_t>(label)];
    const bool border = s.x0 == 0 || s.y0 == 0 || s.x1 == roi.width - 1 || s.y1 == roi.height - 1;
    if (options.drop_border && border) {
      ++result.dropped_border;
      continue;
    }
    if (s.area < options.min_area_px) {
      ++result.dropped_small;
      continue;
    }
    ExtractedPore pore;
    if (options.intensity_weighted && s.weight > 0)
      pore.centroid = Eigen::Vector2d(s.weighted_x / s.weight, s.weighted_y / s.weight);
    else
      pore.centroid = Eigen::Vector2d(s.sum_x / s.area, s.sum_y / s.area);
    pore.centroid += Eigen::Vector2d(roi.x, roi.y);
    pore.area_px = s.area;
    pore.bbox = cv::Rect(roi.x + s.x0, roi.y + s.y0, s.x1 - s.x0 + 1, s.y1 - s.y0 + 1);
    result.pores.push_back(pore);
    pore.label = static_cast<int>(result.pores.size());
    result.pores.back().label = pore.label;
    kept_label[static_cast<std::size_t>(label)] = pore.label;
  }
  for (int y = 0; y < roi.height; ++y) {
    const int* l = components.ptr<int>(y);
    int* out = result.labels.ptr<int>(y);
    for (int x = 0; x < roi.width; ++x) out[x] = kept_label[static_cast<std::size_t>(l[x])];
  }
  return result;
}

std::vector<Eigen::Vector2d> Centroids(const std::vector<ExtractedPore>& pores) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(pores.size());
  for (const auto& p : pores) out.push_back(p.centroid);
  return out;
}

}  // namespace cadinspect
