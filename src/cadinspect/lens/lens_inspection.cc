#include "cadinspect/lens/lens_inspection.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "cadinspect/inspect/lens/aspect_image.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// The size a defect is judged by: a punctual one by its diameter, a linear one by its
// length (both the major axis, defect_segmentation.h).
double JudgedSize(const LensDefect& defect) { return defect.major_axis_mm; }

bool WithinLimits(const LensDefect& defect, const LensGuideline& guideline) {
  const ZoneLimits& limits = guideline[defect.zone];
  const double tolerance = 1 + 1e-9;  // as JudgeDefects: a figure at its limit is accepted
  const double size_limit =
      defect.kind == LensDefectKind::kLinear ? limits.max_linear_mm : limits.max_punctual_mm;
  return JudgedSize(defect) <= size_limit * tolerance &&
         defect.area_mm2 <= limits.max_surface_mm2 * tolerance;
}

}  // namespace

void LensInspectionOptions::Check() const { segmentation.Check(); }

std::string ToString(LensLighting lighting) {
  return lighting == LensLighting::kStripes ? "stripes" : "uniform";
}

LensPoseSetup MakeLensPoseSetup(int index, const LensPoseGeometry& geometry,
                                const std::vector<int>& covered, const std::vector<int>& owner,
                                const std::vector<LensElement>& elements, const LensSensor& sensor,
                                double roi_margin_mm) {
  CADINSPECT_CHECK(owner.size() == elements.size());
  CADINSPECT_CHECK(geometry.element.type() == CV_32SC1);
  CADINSPECT_CHECK(roi_margin_mm >= 0);
  std::vector<std::uint8_t> is_covered(elements.size(), 0);
  for (int e : covered) is_covered.at(e) = 1;
  LensPoseSetup setup;
  setup.index = index;
  setup.view = geometry.view;
  setup.mm_per_px = sensor.MmPerPxAt(geometry.view.aim_distance_mm);
  const cv::Size size = geometry.element.size();
  setup.roi = cv::Mat::zeros(size, CV_8UC1);
  setup.owned = cv::Mat::zeros(size, CV_8UC1);
  setup.zones = cv::Mat::zeros(size, CV_8UC1);
  setup.depth_mm = geometry.depth_mm.clone();
  for (int y = 0; y < size.height; ++y) {
    const int* element = geometry.element.ptr<int>(y);
    for (int x = 0; x < size.width; ++x) {
      const int e = element[x];
      if (e < 0) continue;
      setup.zones.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(elements[e].zone);
      if (is_covered[e]) setup.roi.at<std::uint8_t>(y, x) = 255;
      if (owner[e] == index) setup.owned.at<std::uint8_t>(y, x) = 255;
    }
  }
  const int margin = static_cast<int>(std::ceil(roi_margin_mm / setup.mm_per_px));
  if (margin > 0) {
    cv::Mat grown;
    cv::dilate(setup.roi, grown,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin + 1, 2 * margin + 1)));
    setup.roi = grown & (geometry.element >= 0);
  }
  return setup;
}

LensPoseResult InspectLensPose(const LensPoseSetup& setup, const LensPoseImages& images,
                               const LensSensor& sensor, const LensGuideline& guideline,
                               const LensInspectionOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  LensPoseResult result;
  result.pose = setup.index;
  result.aspect = AspectImage(images.stripes);
  const Camera camera = sensor.MakeCamera();
  const Rigid3 lens_from_cam = setup.view.cam_from_lens.Inverse();

  auto take = [&](const LensDefectResult& segmentation, const cv::Mat& image, LensLighting lighting) {
    for (std::size_t i = 0; i < segmentation.defects.size(); ++i) {
      const LensDefect& region = segmentation.defects[i];
      const int label = static_cast<int>(i) + 1;
      const int cx = std::clamp(static_cast<int>(std::lround(region.centroid_px.x)), 0, setup.owned.cols - 1);
      const int cy = std::clamp(static_cast<int>(std::lround(region.centroid_px.y)), 0, setup.owned.rows - 1);
      if (setup.owned.at<std::uint8_t>(cy, cx) == 0) {
        ++result.regions_not_owned;
        continue;
      }
      // The local scale: the depth under the centroid (the paper's poses are normal to
      // the lens, so no perspective correction beyond it).
      double depth = setup.depth_mm.at<float>(cy, cx);
      if (!(depth > 0)) depth = setup.view.aim_distance_mm;
      const double local = sensor.MmPerPxAt(depth);
      const double ratio = local / setup.mm_per_px;
      FoundLensDefect found;
      found.pose = setup.index;
      found.lighting = lighting;
      found.measured = region;
      found.measured.area_mm2 *= ratio * ratio;
      found.measured.major_axis_mm *= ratio;
      found.measured.equivalent_diameter_mm *= ratio;
      found.mm_per_px = local;
      const Ray3 ray = camera.Unproject(Eigen::Vector2d(region.centroid_px.x, region.centroid_px.y));
      const Eigen::Vector3d point_in_cam = ray.origin + ray.direction * (depth / ray.direction.z());
      found.centre_in_lens = lens_from_cam * point_in_cam;
      found.within_limits = WithinLimits(found.measured, guideline);
      const cv::Rect box = region.bbox_px;
      found.cut_by_image_edge = box.x <= 0 || box.y <= 0 || box.x + box.width >= image.cols ||
                                box.y + box.height >= image.rows;
      const int m = options.crop_margin_px;
      const cv::Rect crop = cv::Rect(box.x - m, box.y - m, box.width + 2 * m, box.height + 2 * m) &
                            cv::Rect(0, 0, image.cols, image.rows);
      found.crop = image(crop).clone();
      found.crop_mask = segmentation.labels(crop) == label;
      found.crop_origin = crop.tl();
      result.defects.push_back(found);
    }
  };

  LensSegmentationOptions bright = options.segmentation;
  bright.rosin.side = RosinSide::kBright;
  result.stripes = SegmentDefects(result.aspect, setup.roi, setup.zones, setup.mm_per_px, bright);
  take(result.stripes, result.aspect, LensLighting::kStripes);
  LensSegmentationOptions dark = options.segmentation;
  dark.rosin.side = RosinSide::kDark;
  result.uniform = SegmentDefects(images.uniform, setup.roi, setup.zones, setup.mm_per_px, dark);
  take(result.uniform, images.uniform, LensLighting::kUniform);
  if (!options.keep_images || result.defects.empty()) {
    // 4 bytes a pixel for each label image: 50 lenses of 20 poses would hold gigabytes.
    result.aspect.release();
    result.stripes.labels.release();
    result.uniform.labels.release();
  }
  result.seconds = SecondsSince(start);
  return result;
}

LensInspectionResult JudgeLens(std::vector<LensPoseResult> poses, const LensGuideline& guideline) {
  LensInspectionResult result;
  std::vector<const FoundLensDefect*> all;
  for (const LensPoseResult& pose : poses) {
    result.seconds += pose.seconds;
    for (const FoundLensDefect& defect : pose.defects) all.push_back(&defect);
  }
  std::vector<LensDefect> measured;
  for (const FoundLensDefect* defect : all) {
    bool part = false;
    if (defect->cut_by_image_edge) {
      for (const FoundLensDefect* other : all) {
        if (other->pose == defect->pose || other->lighting != defect->lighting) continue;
        const double reach = 0.5 * (defect->measured.major_axis_mm + other->measured.major_axis_mm) + 1.0;
        if ((other->centre_in_lens - defect->centre_in_lens).norm() > reach) continue;
        // The other view saw more of it: whole, or cut less (ties to the lower pose).
        const double a = defect->measured.major_axis_mm, b = other->measured.major_axis_mm;
        if (!other->cut_by_image_edge || b > a || (b == a && other->pose < defect->pose)) part = true;
      }
    }
    if (part) {
      ++result.duplicates;
      continue;
    }
    result.defects.push_back(*defect);
    measured.push_back(defect->measured);
  }
  result.poses = std::move(poses);
  result.decision = JudgeDefects(measured, guideline);
  return result;
}

LensEvaluation EvaluateLens(const LensInspectionResult& result,
                            const std::vector<SimulatedLensDefect>& truth,
                            const LensGuideline& guideline, double match_mm) {
  LensEvaluation evaluation;
  evaluation.defects_total = static_cast<int>(truth.size());
  std::vector<std::uint8_t> used(result.defects.size(), 0);
  std::array<int, kLensZoneCount> true_count{};
  for (std::size_t t = 0; t < truth.size(); ++t) {
    const SimulatedLensDefect& d = truth[t];
    LensDefectMatch match;
    match.truth = static_cast<int>(t);
    match.above_limit = d.AboveLimit(guideline);
    ++true_count[static_cast<int>(d.zone)];
    const LensLighting lighting =
        d.optics == LensDefectOptics::kTransparent ? LensLighting::kStripes : LensLighting::kUniform;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t f = 0; f < result.defects.size(); ++f) {
      const FoundLensDefect& found = result.defects[f];
      if (used[f] || found.lighting != lighting) continue;
      const double distance = (found.centre_in_lens - d.centre_in_lens).norm();
      if (distance <= match_mm + d.size_mm && distance < best) {
        best = distance;
        match.found = static_cast<int>(f);
      }
    }
    if (match.found >= 0) {
      used[match.found] = 1;
      ++evaluation.defects_found;
      match.measured_mm = JudgedSize(result.defects[match.found].measured);
    }
    if (match.above_limit) {
      ++evaluation.above_total;
      if (match.found >= 0) ++evaluation.above_found;
      evaluation.should_reject = true;
    }
    evaluation.matches.push_back(match);
  }
  for (int z = 0; z < kLensZoneCount; ++z) {
    if (true_count[z] > guideline.zones[z].max_count) evaluation.should_reject = true;
  }
  for (std::uint8_t u : used) evaluation.false_defects += u ? 0 : 1;
  evaluation.rejected = !result.decision.accepted;
  evaluation.false_reject = evaluation.rejected && !evaluation.should_reject;
  evaluation.false_accept = !evaluation.rejected && evaluation.should_reject;
  return evaluation;
}

}  // namespace cadinspect
