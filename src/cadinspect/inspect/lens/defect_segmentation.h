// Segmentation, measurement and judgement of the aesthetic defects of a headlamp lens
// in its aspect image (paper 004, §3.3.2-3.3.3 and the guideline of its figure 3).
//
// Segmentation: the aspect image has a unimodal histogram (a homogeneous grey
// background) and the defects are bright, so the threshold is Rosin's unimodal one
// (Rosin 2001, the paper's eq. 11): a straight line from the dominant peak (x_s, y_s) to
// the last non-empty bin (x_f, y_f) on the tail side; the threshold is the bin g between
// them whose histogram point (g, h(g)) lies farthest from that line,
//   U = argmax_g |(x_f - x_s)(y_s - h(g)) - (x_s - g)(y_f - y_s)| / |(x_f, y_f) - (x_s, y_s)|.
// Defect pixels are those brighter than U (value > U, cv::THRESH_BINARY's convention).
//
// How this differs from OpenCV's THRESH_TRIANGLE (Zack's triangle, getThreshVal_
// Triangle_8u): OpenCV (a) draws the line to the bin one past the last non-empty one, at
// height 0, instead of to (x_f, h(x_f)); (b) counts only points below the line (signed
// distance), where eq. 11 takes the absolute value; (c) returns the maximising bin moved
// one bin away from the peak; (d) always takes the side of the longer tail. With
// RosinOptions::opencv_triangle = true this code does (a) and (b) and returns the
// maximising bin itself, so OpenCV's threshold is exactly ours + 1 on the bright side
// (ours - 1 on the dark side), for a peak that is the first maximum of the histogram.
//
// Measurement: regions are 8-connected. The major axis is the largest Feret diameter:
// the largest distance between two pixel centres of the region plus one pixel (the
// extent of a pixel), so a row of n pixels measures n px and a filled disc drawn with
// radius r (2r + 1 pixels across) measures 2r + 1 px. The equivalent diameter is that of
// the disc of the same area, sqrt(4 A / pi).
//
// Judgement: a defect is linear when major axis / equivalent diameter exceeds
// LensSegmentationOptions::linear_elongation, else punctual. Punctual defects are judged by
// their diameter, taken as the major axis (an irregular spot by its largest extent),
// linear ones by their length (the major axis); every defect's area is judged against
// the surface limit. The paper's "50-pixel rule" (a region of more than 50 px rejects;
// 50 px matching a 1 mm defect in its set-up) is the surface limit 50 * mm_per_px^2:
// 0.5 mm^2 at 0.1 mm/px. As a punctual-diameter limit of 1 mm it would be a disc of
// pi / 4 mm^2, i.e. 78.5 px at 0.1 mm/px; the two agree at 0.1253 mm/px.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cadinspect/inspect/lens/guideline.h"

namespace cadinspect {

// Which side of the peak the objects lie on.
enum class RosinSide {
  kBright,  // objects brighter than the peak: pixels > threshold
  kDark,    // objects darker than the peak: pixels < threshold
  kAuto,    // the side with the longer tail (last non-empty bin farther from the peak);
            // bright on a tie
};

struct RosinOptions {
  RosinSide side = RosinSide::kBright;  // where the tail (the defects) lies
  bool opencv_triangle = false;         // OpenCV's variant of the line (see above)

  void Check() const;  // InputError("<options>", field, ...)
};

struct RosinResult {
  bool found = false;       // false: empty histogram, or no tail beyond the peak
  int threshold = -1;       // the bin U of eq. 11; -1 when not found
  bool bright = true;       // the tail side used (kAuto decides it)
  int peak = -1;            // x_s, the first bin of the maximum count
  int end = -1;             // x_f, the last non-empty bin on the tail side
  double distance = 0;      // the perpendicular distance of (U, h(U)) to the line
  std::string message;      // why not found
};

// Histogram bins 0..n-1, counts >= 0 (not necessarily integers). Throws
// InputError("<histogram>", "histogram[i]", ...) for a negative or non-finite count.
RosinResult RosinUnimodal(const std::vector<double>& histogram,
                          const RosinOptions& options = {});
// The threshold alone; -1 when not found.
int RosinThreshold(const std::vector<double>& histogram, const RosinOptions& options = {});
// On the 256-bin histogram of a CV_8UC1 image, over the pixels where mask (CV_8UC1, the
// same size; empty = all) is non-zero. Throws InputError("<image>", "image" / "mask", ...).
RosinResult RosinUnimodal(const cv::Mat& image_8u, const cv::Mat& mask = {},
                          const RosinOptions& options = {});
int RosinThreshold(const cv::Mat& image_8u, const cv::Mat& mask = {},
                   const RosinOptions& options = {});

// -----------------------------------------------------------------------------------

enum class LensDefectKind { kPunctual = 0, kLinear = 1 };
std::string ToString(LensDefectKind kind);

struct LensSegmentationOptions {
  int fixed_threshold = -1;        // -1: Rosin's threshold; 0..255: defects are > it
  RosinOptions rosin;              // the Rosin threshold's options (its side: bright
                                   // defects are > it, dark ones < it)
  int min_region_px = 1;           // regions of fewer pixels are noise and dropped
  double linear_elongation = 3.0;  // major axis / equivalent diameter above it: linear
  int min_contrast = 0;            // with Rosin: the threshold is at least this far from
                                   // the histogram's peak (0: Rosin's alone, the paper)
  bool half_contrast_sizing = false;  // with Rosin: measure each region on its pixels at
                                      // least half as far from the peak as its extreme
                                      // (beyond the paper; false: every thresholded pixel)

  void Check() const;  // InputError("<options>", field, ...)
};

struct LensDefect {
  int pixels = 0;                       // pixel count
  double area_mm2 = 0;                  // pixels * mm_per_px^2
  double major_axis_mm = 0;             // largest Feret diameter (see above)
  double equivalent_diameter_mm = 0;    // sqrt(4 area / pi)
  double elongation = 0;                // major axis / equivalent diameter
  cv::Point2d centroid_px;              // mean of the pixel centres (x right, y down)
  cv::Rect bbox_px;                     // bounding box
  LensZone zone = LensZone::kRed;       // the majority of the zone map under it; a tie
                                        // goes to the stricter (red before yellow)
  LensDefectKind kind = LensDefectKind::kPunctual;
};

struct LensDefectResult {
  bool threshold_found = false;  // false: Rosin found no threshold (a flat image); then
                                 // no defects
  int threshold = -1;            // the threshold used
  bool bright = true;            // defects are pixels > threshold (else < threshold)
  RosinResult rosin;             // when Rosin was used
  std::vector<LensDefect> defects;  // in the order of their first pixel (raster order)
  int noise_regions = 0;         // regions dropped by min_region_px
  int roi_pixels = 0;            // pixels inspected
  cv::Mat labels;                // CV_32S: 1 + index into defects, 0 elsewhere
  std::string message;
};

// aspect_8u: CV_8UC1. roi_mask: CV_8UC1, same size, non-zero = inspected (empty = all).
// zone_map: CV_8UC1, same size, a LensZone value (0 red, 1 yellow, 2 green) per pixel
// (checked inside the ROI). mm_per_px > 0, finite. Throws InputError("<segmentation>",
// "aspect" / "roi_mask" / "zone_map" / "mm_per_px", ...) and the options' InputError.
LensDefectResult SegmentDefects(const cv::Mat& aspect_8u, const cv::Mat& roi_mask,
                                const cv::Mat& zone_map, double mm_per_px,
                                const LensSegmentationOptions& options = {});

// The largest distance between two of the points (0 for fewer than two).
double LargestFeretDistance(const std::vector<cv::Point>& points);

// -----------------------------------------------------------------------------------

struct LensViolation {
  int defect = -1;             // index into the defects; -1 for a count violation
  LensZone zone = LensZone::kRed;
  std::string limit;           // "max_punctual_mm", "max_linear_mm", "max_surface_mm2",
                               // "max_count"
  double value = 0;            // the measured figure
  double limit_value = 0;      // the guideline's
  std::string reason;          // one line
};

struct LensDecision {
  bool accepted = true;
  std::vector<LensViolation> violations;  // every one, per defect then per zone
  std::array<int, kLensZoneCount> count_per_zone{};  // defects in each zone
};

// A figure rejects when it exceeds its limit by more than 1e-9 relative (round-off of
// pixels * mm_per_px^2: a figure at the limit is accepted); a zone rejects when it holds
// more defects than max_count. The guideline is checked first (CheckLensGuideline:
// InputError("<guideline>", "zones.red.max_linear_mm", ...)).
LensDecision JudgeDefects(const std::vector<LensDefect>& defects,
                          const LensGuideline& guideline);

}  // namespace cadinspect
