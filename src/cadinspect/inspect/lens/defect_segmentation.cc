#include "cadinspect/inspect/lens/defect_segmentation.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr char kSegmentation[] = "<segmentation>";

std::string Number(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// Eq. 11 on a histogram whose tail lies to the right of its peak.
// last_max: the peak is the last bin of the maximum count (else the first).
RosinResult RosinRight(const std::vector<double>& h, bool opencv_triangle, bool last_max) {
  RosinResult result;
  const int n = static_cast<int>(h.size());
  int peak = -1;
  for (int i = 0; i < n; ++i) {
    if (h[i] > 0 && (peak < 0 || h[i] > h[peak] || (last_max && h[i] == h[peak]))) peak = i;
  }
  if (peak < 0) {
    result.message = "empty histogram";
    return result;
  }
  int last = peak;
  for (int i = n - 1; i > peak; --i) {
    if (h[i] > 0) {
      last = i;
      break;
    }
  }
  result.peak = peak;
  result.end = last;
  if (last == peak) {
    result.message = "no tail beyond the peak";
    return result;
  }
  const double xs = peak, ys = h[peak];
  double xf = last, yf = h[last];
  if (opencv_triangle) {
    xf = std::min(last + 1, n - 1);
    yf = 0;
  }
  const double length = std::hypot(xf - xs, yf - ys);
  const int g_end = opencv_triangle ? static_cast<int>(xf) - 1 : last;
  double best = -1;
  int best_g = -1;
  for (int g = peak; g <= g_end; ++g) {
    double d = ((xf - xs) * (ys - h[g]) - (xs - g) * (yf - ys)) / length;
    if (!opencv_triangle) {
      d = std::abs(d);
    } else if (d <= 0) {
      continue;  // OpenCV counts only points below the line
    }
    // >=: a tie goes to the bin farthest from the peak (as OpenCV's scan does).
    if (d >= best) {
      best = d;
      best_g = g;
    }
  }
  if (best_g < 0) {
    result.message = "no histogram point below the line";
    return result;
  }
  result.found = true;
  result.threshold = best_g;
  result.distance = best;
  return result;
}

void CheckMat8u(const cv::Mat& m, const char* file, const char* key) {
  if (m.empty() || m.type() != CV_8UC1 || m.dims != 2) {
    throw InputError(file, key, "expected a non-empty CV_8UC1 image");
  }
}

void CheckMask(const cv::Mat& mask, const cv::Mat& image, const char* file, const char* key) {
  if (mask.empty()) return;
  if (mask.type() != CV_8UC1 || mask.dims != 2) {
    throw InputError(file, key, "expected an empty mask or a CV_8UC1 image");
  }
  if (mask.size() != image.size()) {
    std::ostringstream what;
    what << "expected the image's size " << image.cols << " x " << image.rows << ", got "
         << mask.cols << " x " << mask.rows;
    throw InputError(file, key, what.str());
  }
}

bool Exceeds(double value, double limit) { return value > limit * (1 + 1e-9) + 1e-12; }

}  // namespace

std::string ToString(LensDefectKind kind) {
  return kind == LensDefectKind::kLinear ? "linear" : "punctual";
}

void RosinOptions::Check() const {
  if (side != RosinSide::kBright && side != RosinSide::kDark && side != RosinSide::kAuto) {
    throw InputError("<options>", "side", "expected bright, dark or auto");
  }
}

void LensSegmentationOptions::Check() const {
  if (fixed_threshold < -1 || fixed_threshold > 255) {
    throw InputError("<options>", "fixed_threshold",
                     "expected -1 (Rosin) or a value in [0, 255], got " +
                         Number(fixed_threshold));
  }
  rosin.Check();
  if (min_region_px < 1) {
    throw InputError("<options>", "min_region_px", "expected >= 1, got " + Number(min_region_px));
  }
  if (!(linear_elongation >= 1 && std::isfinite(linear_elongation))) {
    throw InputError("<options>", "linear_elongation", "expected a finite value >= 1");
  }
  if (min_contrast < 0 || min_contrast > 255) {
    throw InputError("<options>", "min_contrast", "expected a value in [0, 255], got " + Number(min_contrast));
  }
}

RosinResult RosinUnimodal(const std::vector<double>& histogram, const RosinOptions& options) {
  options.Check();
  for (size_t i = 0; i < histogram.size(); ++i) {
    if (!(histogram[i] >= 0 && std::isfinite(histogram[i]))) {
      throw InputError("<histogram>", "histogram[" + std::to_string(i) + "]",
                       "expected a finite count >= 0, got " + Number(histogram[i]));
    }
  }
  const int n = static_cast<int>(histogram.size());
  bool bright = true;
  if (options.side == RosinSide::kDark) {
    bright = false;
  } else if (options.side == RosinSide::kAuto) {
    int first = -1, last = -1, peak = -1;
    for (int i = 0; i < n; ++i) {
      if (histogram[i] > 0) {
        if (first < 0) first = i;
        last = i;
        if (peak < 0 || histogram[i] > histogram[peak]) peak = i;
      }
    }
    if (peak >= 0) bright = last - peak >= peak - first;
  }
  if (bright) {
    RosinResult result = RosinRight(histogram, options.opencv_triangle, false);
    result.bright = true;
    return result;
  }
  std::vector<double> mirrored(histogram.rbegin(), histogram.rend());
  RosinResult result = RosinRight(mirrored, options.opencv_triangle, true);
  auto back = [n](int i) { return i < 0 ? -1 : n - 1 - i; };
  result.bright = false;
  result.threshold = back(result.threshold);
  result.end = back(result.end);
  result.peak = back(result.peak);
  return result;
}

int RosinThreshold(const std::vector<double>& histogram, const RosinOptions& options) {
  const RosinResult result = RosinUnimodal(histogram, options);
  return result.found ? result.threshold : -1;
}

RosinResult RosinUnimodal(const cv::Mat& image_8u, const cv::Mat& mask,
                          const RosinOptions& options) {
  CheckMat8u(image_8u, "<image>", "image");
  CheckMask(mask, image_8u, "<image>", "mask");
  std::vector<double> histogram(256, 0.0);
  for (int y = 0; y < image_8u.rows; ++y) {
    const uchar* row = image_8u.ptr<uchar>(y);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
    for (int x = 0; x < image_8u.cols; ++x) {
      if (m == nullptr || m[x] != 0) histogram[row[x]] += 1;
    }
  }
  return RosinUnimodal(histogram, options);
}

int RosinThreshold(const cv::Mat& image_8u, const cv::Mat& mask, const RosinOptions& options) {
  const RosinResult result = RosinUnimodal(image_8u, mask, options);
  return result.found ? result.threshold : -1;
}

double LargestFeretDistance(const std::vector<cv::Point>& points) {
  if (points.size() < 2) return 0;
  std::vector<cv::Point> hull;
  cv::convexHull(points, hull);
  double best = 0;
  for (size_t i = 0; i < hull.size(); ++i) {
    for (size_t j = i + 1; j < hull.size(); ++j) {
      const double dx = hull[i].x - hull[j].x, dy = hull[i].y - hull[j].y;
      best = std::max(best, dx * dx + dy * dy);
    }
  }
  return std::sqrt(best);
}

LensDefectResult SegmentDefects(const cv::Mat& aspect_8u, const cv::Mat& roi_mask,
                                const cv::Mat& zone_map, double mm_per_px,
                                const LensSegmentationOptions& options) {
  options.Check();
  CheckMat8u(aspect_8u, kSegmentation, "aspect");
  CheckMask(roi_mask, aspect_8u, kSegmentation, "roi_mask");
  CheckMat8u(zone_map, kSegmentation, "zone_map");
  CheckMask(zone_map, aspect_8u, kSegmentation, "zone_map");
  if (!(mm_per_px > 0 && std::isfinite(mm_per_px))) {
    throw InputError(kSegmentation, "mm_per_px",
                     "expected a finite value > 0, got " + Number(mm_per_px));
  }
  cv::Mat roi = roi_mask.empty() ? cv::Mat(aspect_8u.size(), CV_8UC1, cv::Scalar(255))
                                 : (roi_mask != 0);
  for (int y = 0; y < zone_map.rows; ++y) {
    const uchar* z = zone_map.ptr<uchar>(y);
    const uchar* r = roi.ptr<uchar>(y);
    for (int x = 0; x < zone_map.cols; ++x) {
      if (r[x] != 0 && z[x] >= kLensZoneCount) {
        std::ostringstream what;
        what << "expected 0 (red), 1 (yellow) or 2 (green) inside the ROI, got "
             << int{z[x]} << " at (" << x << ", " << y << ")";
        throw InputError(kSegmentation, "zone_map", what.str());
      }
    }
  }

  LensDefectResult result;
  result.roi_pixels = cv::countNonZero(roi);
  result.labels = cv::Mat::zeros(aspect_8u.size(), CV_32S);
  if (options.fixed_threshold >= 0) {
    result.threshold_found = true;
    result.threshold = options.fixed_threshold;
    result.bright = true;
  } else {
    result.rosin = RosinUnimodal(aspect_8u, roi, options.rosin);
    result.threshold_found = result.rosin.found;
    result.threshold = result.rosin.threshold;
    result.bright = result.rosin.bright;
    if (!result.rosin.found) {
      result.message = "no threshold: " + result.rosin.message;
      return result;
    }
    // On a defect-free image Rosin's line still ends at the noise's last bin, so its
    // threshold lies within the noise; a minimum contrast from the background peak keeps
    // the noise out.
    if (options.min_contrast > 0) {
      result.threshold = result.bright
                             ? std::max(result.threshold, result.rosin.peak + options.min_contrast)
                             : std::min(result.threshold, result.rosin.peak - options.min_contrast);
    }
  }

  cv::Mat binary;
  if (result.bright) {
    binary = aspect_8u > result.threshold;
  } else {
    binary = aspect_8u < result.threshold;
  }
  binary &= roi;
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S);

  // Pixels of each region, in raster order of first pixel (OpenCV labels that way).
  std::vector<std::vector<cv::Point>> pixels(count);
  std::vector<std::array<int, kLensZoneCount>> zone_votes(count, {0, 0, 0});
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    const uchar* z = zone_map.ptr<uchar>(y);
    for (int x = 0; x < labels.cols; ++x) {
      if (l[x] > 0) {
        pixels[l[x]].emplace_back(x, y);
        ++zone_votes[l[x]][z[x]];
      }
    }
  }
  std::vector<int> new_label(count, 0);
  for (int label = 1; label < count; ++label) {
    const int area = stats.at<int>(label, cv::CC_STAT_AREA);
    CADINSPECT_CHECK_EQ(area, static_cast<int>(pixels[label].size()));
    if (area < options.min_region_px) {
      ++result.noise_regions;
      continue;
    }
    if (options.half_contrast_sizing && result.rosin.found) {
      // Keep the pixels at least half as far from the background as the region's
      // extreme: the edge of a defect whose image is blurred or partly covers its
      // boundary pixels lies at half its contrast, wherever the threshold was.
      const int background = result.rosin.peak;
      int extreme = 0;
      for (const cv::Point& p : pixels[label]) {
        extreme = std::max(extreme, std::abs(aspect_8u.at<uchar>(p) - background));
      }
      std::vector<cv::Point> kept;
      for (const cv::Point& p : pixels[label]) {
        if (2 * std::abs(aspect_8u.at<uchar>(p) - background) >= extreme) {
          kept.push_back(p);
        } else {
          labels.at<int>(p) = 0;
        }
      }
      pixels[label] = std::move(kept);
    }
    const std::vector<cv::Point>& region = pixels[label];
    LensDefect defect;
    defect.pixels = static_cast<int>(region.size());
    defect.area_mm2 = defect.pixels * mm_per_px * mm_per_px;
    const double feret_px = LargestFeretDistance(region) + 1.0;
    defect.major_axis_mm = feret_px * mm_per_px;
    defect.equivalent_diameter_mm = std::sqrt(4.0 * defect.area_mm2 / std::numbers::pi);
    defect.elongation = defect.major_axis_mm / defect.equivalent_diameter_mm;
    cv::Point2d sum(0, 0);
    for (const cv::Point& p : region) sum += cv::Point2d(p.x, p.y);
    defect.centroid_px = sum / static_cast<double>(region.size());
    defect.bbox_px = cv::boundingRect(region);
    int zone = 0;
    for (int z = 1; z < kLensZoneCount; ++z) {
      if (zone_votes[label][z] > zone_votes[label][zone]) zone = z;
    }
    defect.zone = static_cast<LensZone>(zone);
    defect.kind = defect.elongation > options.linear_elongation ? LensDefectKind::kLinear
                                                                : LensDefectKind::kPunctual;
    result.defects.push_back(defect);
    new_label[label] = static_cast<int>(result.defects.size());
  }
  for (int y = 0; y < labels.rows; ++y) {
    const int* l = labels.ptr<int>(y);
    int* out = result.labels.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x) out[x] = new_label[l[x]];
  }
  return result;
}

LensDecision JudgeDefects(const std::vector<LensDefect>& defects,
                          const LensGuideline& guideline) {
  CheckLensGuideline(guideline);
  LensDecision decision;
  auto violate = [&](int index, LensZone zone, const char* limit, double value,
                     double limit_value, const std::string& what) {
    LensViolation v;
    v.defect = index;
    v.zone = zone;
    v.limit = limit;
    v.value = value;
    v.limit_value = limit_value;
    std::ostringstream reason;
    if (index >= 0) reason << "defect " << index << " ";
    reason << "in the " << ToString(zone) << " zone: " << what << " " << value << " > "
           << limit << " " << limit_value;
    v.reason = reason.str();
    decision.violations.push_back(v);
    decision.accepted = false;
  };
  for (size_t i = 0; i < defects.size(); ++i) {
    const LensDefect& d = defects[i];
    const int z = static_cast<int>(d.zone);
    CADINSPECT_CHECK(z >= 0 && z < kLensZoneCount) << "zone " << z;
    ++decision.count_per_zone[z];
    const ZoneLimits& limits = guideline[d.zone];
    const int index = static_cast<int>(i);
    if (d.kind == LensDefectKind::kLinear) {
      if (Exceeds(d.major_axis_mm, limits.max_linear_mm)) {
        violate(index, d.zone, "max_linear_mm", d.major_axis_mm, limits.max_linear_mm,
                "linear defect of length (mm)");
      }
    } else if (Exceeds(d.major_axis_mm, limits.max_punctual_mm)) {
      violate(index, d.zone, "max_punctual_mm", d.major_axis_mm, limits.max_punctual_mm,
              "punctual defect of diameter (mm)");
    }
    if (Exceeds(d.area_mm2, limits.max_surface_mm2)) {
      violate(index, d.zone, "max_surface_mm2", d.area_mm2, limits.max_surface_mm2,
              "defect of area (mm^2)");
    }
  }
  for (int z = 0; z < kLensZoneCount; ++z) {
    const int limit = guideline.zones[z].max_count;
    if (decision.count_per_zone[z] > limit) {
      violate(-1, static_cast<LensZone>(z), "max_count", decision.count_per_zone[z], limit,
              "defect count");
    }
  }
  return decision;
}

}  // namespace cadinspect
