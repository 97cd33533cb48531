#include "cadinspect/turntable/turntable_inspection.h"

#include <opencv2/imgproc.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <map>
#include <set>
#include <sstream>

#include "cadinspect/io/image_io.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/statistics.h"

namespace cadinspect {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class Stopwatch {
 public:
  double Lap() {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return seconds;
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

cv::Mat ReadFrame(const TurntableSequence& sequence, const std::vector<TurntableImage>& list, std::size_t k,
                  const char* key) {
  return ReadGreyImage(list[k].image, sequence.width, sequence.height, (sequence.folder / "turntable.json").string(),
                       std::string(key) + "[" + std::to_string(k) + "].image");
}


// median + mads * 1.4826 MAD of the finite values.
double RobustThreshold(const std::vector<double>& values, double mads) {
  std::vector<double> finite;
  for (double v : values) {
    if (std::isfinite(v)) finite.push_back(v);
  }
  return Median(finite) + mads * 1.4826 * MedianAbsoluteDeviation(finite);
}

// The longest circular run of true values: (start, length); the whole ring gives (0, n).
std::pair<int, int> LongestRun(const std::vector<bool>& ring) {
  const int n = static_cast<int>(ring.size());
  if (std::all_of(ring.begin(), ring.end(), [](bool b) { return b; })) return {0, n};
  int best_start = 0, best_length = 0;
  for (int start = 0; start < n; ++start) {
    if (!ring[start] || ring[(start + n - 1) % n]) continue;  // runs start after a false
    int length = 0;
    while (length < n && ring[(start + length) % n]) ++length;
    if (length > best_length) best_start = start, best_length = length;
  }
  return {best_start, best_length};
}

// Above the table's grey: the image border's median + max(10, 6 * 1.4826 MAD).
int BorderThreshold(const cv::Mat& image) {
  std::vector<double> border;
  for (int u = 0; u < image.cols; ++u) {
    border.push_back(image.at<std::uint8_t>(0, u));
    border.push_back(image.at<std::uint8_t>(image.rows - 1, u));
  }
  for (int v = 1; v + 1 < image.rows; ++v) {
    border.push_back(image.at<std::uint8_t>(v, 0));
    border.push_back(image.at<std::uint8_t>(v, image.cols - 1));
  }
  const double median = Median(border);
  const double spread = RobustThreshold(border, 6.0) - median;
  return static_cast<int>(std::clamp(std::ceil(median + std::max(10.0, spread)), 1.0, 254.0));
}

// The defects among the flagged points: clusters of at least min_defect_points points
// holding a point of ratio (value / threshold) at least defect_peak_lambdas.
std::vector<PointCluster> DefectClusters(const SurfaceGrid& grid, const std::vector<std::uint8_t>& flagged,
                                         const std::vector<double>& ratio, const TurntableInspectionOptions& options,
                                         int* dropped_clusters = nullptr, int* weak_clusters = nullptr) {
  return KeepPeakedClusters(ClusterPoints(grid, flagged, options.min_defect_points, dropped_clusters), ratio,
                            options.defect_peak_lambdas, weak_clusters);
}

}  // namespace

void SingleShotOptions::Check() const {
  if (!(blur_sigma_px >= 0 && blur_sigma_px <= 20)) throw InputError("<options>", "baseline.blur_sigma_px", "expected 0..20");
  if (laplacian_ksize != 1 && laplacian_ksize != 3 && laplacian_ksize != 5 && laplacian_ksize != 7) {
    throw InputError("<options>", "baseline.laplacian_ksize", "expected 1, 3, 5 or 7");
  }
  if (!(threshold_mads > 0)) throw InputError("<options>", "baseline.threshold_mads", "expected a number > 0");
}

void TurntableInspectionOptions::Check() const {
  calibration.Check();
  pose.Check();
  grid.Check();
  tracking.Check();
  // DiscriminationOptions are checked by DiscriminateSurface.
  if (!(min_window_fraction > 0 && min_window_fraction <= 1)) {
    throw InputError("<options>", "min_window_fraction", "expected 0 < fraction <= 1");
  }
  if (min_defect_points < 1) throw InputError("<options>", "min_defect_points", "expected >= 1");
  if (!(edge_break_mm >= 0 && edge_break_mm <= 10)) throw InputError("<options>", "edge_break_mm", "expected 0..10 mm");
  if (!(defect_peak_lambdas >= 1 && std::isfinite(defect_peak_lambdas))) {
    throw InputError("<options>", "defect_peak_lambdas", "expected a number >= 1 (1: every cluster is a defect)");
  }
  baseline.Check();
  for (double f : lambda_factors) {
    if (!(f > 0 && std::isfinite(f))) throw InputError("<options>", "lambda_factors", "expected numbers > 0");
  }
}

std::string TransitionsCsv(const TurntableInspectionResult& result) {
  std::ostringstream csv;
  csv << "point,surface,i,j,x_mm,y_mm,z_mm,status,distance,lambda";
  for (int f = 0; f < result.transitions.cols; ++f) csv << ",f" << f;
  csv << "\n";
  for (std::size_t p = 0; p < result.grid.points.size(); ++p) {
    const GridPoint& g = result.grid.points[p];
    const PointStatus status = p < result.status.size() ? result.status[p] : PointStatus::kUninspected;
    csv << p << ',' << g.surface << ',' << g.i << ',' << g.j << ',' << g.point_in_part.x() << ','
        << g.point_in_part.y() << ',' << g.point_in_part.z() << ','
        << (status == PointStatus::kAbnormal ? "abnormal" : status == PointStatus::kNormal ? "normal" : "uninspected")
        << ',' << (p < result.distance.size() ? result.distance[p] : kNaN) << ','
        << (p < result.lambda.size() ? result.lambda[p] : kNaN);
    if (static_cast<int>(p) < result.transitions.rows)
      for (int f = 0; f < result.transitions.cols; ++f) {
        const float v = result.transitions.at<float>(static_cast<int>(p), f);
        csv << ',';
        if (std::isfinite(v)) csv << v;
      }
    csv << "\n";
  }
  return csv.str();
}

Rigid3 CamFromPart(const TurntableInspectionResult& result, double angle_deg) {
  // The pose was found in frame 0, at the first frame's angle (kept in pose.theta's frame).
  return result.calibration.cam_from_table * Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), angle_deg / kRadToDeg) *
         result.pose.table_from_part;
}

TurntableInspectionResult InspectTurntable(const TurntableSequence& sequence,
                                           const TurntableInspectionOptions& options) {
  options.Check();
  TurntableInspectionResult result;
  Stopwatch total, stage;
  // Calibration.
  {
    std::vector<cv::Mat> boards;
    std::vector<double> angles;
    for (std::size_t k = 0; k < sequence.calibration.size(); ++k) {
      boards.push_back(ReadFrame(sequence, sequence.calibration, k, "calibration"));
      angles.push_back(sequence.calibration[k].angle_deg);
    }
    result.calibration = CalibrateTurntable(boards, angles, sequence.board, options.calibration);
  }
  result.seconds.calibration = stage.Lap();
  if (!result.calibration.ok) {
    result.message = "calibration failed: " + result.calibration.message;
    return result;
  }
  // Pose in the first frame, then taken back to table angle 0.
  const double first_angle = sequence.frames.front().angle_deg;
  {
    const cv::Mat first = ReadFrame(sequence, sequence.frames, 0, "frames");
    TablePoseOptions pose_options = options.pose;
    if (pose_options.threshold < 0 && options.threshold_from_border) pose_options.threshold = BorderThreshold(first);
    // The guess is the pose at table angle 0; the first frame sees it turned.
    const Rigid3 turn = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), first_angle / kRadToDeg);
    const Eigen::Vector3d guess = turn * Eigen::Vector3d(sequence.guess_x_mm, sequence.guess_y_mm, 0);
    result.pose = EstimateTablePose(first, *sequence.part, result.calibration.camera, result.calibration.cam_from_table,
                                    sequence.table_from_rest, guess.x(), guess.y(),
                                    sequence.guess_theta_deg + first_angle, pose_options);
    if (result.pose.found) result.pose.table_from_part = turn.Inverse() * result.pose.table_from_part;
  }
  result.seconds.pose = stage.Lap();
  if (!result.pose.found) {
    result.message = "part pose not found: " + result.pose.why;
    return result;
  }
  SurfaceGridOptions grid_options = options.grid;
  grid_options.edge_margin_mm += options.edge_break_mm;
  result.grid = MakeSurfaceGrid(*sequence.part, grid_options);
  result.seconds.grid = stage.Lap();
  // Tracking, one frame at a time.
  const int frames = static_cast<int>(sequence.frames.size());
  {
    TransitionTracker tracker(result.grid, *sequence.part, result.calibration.camera, frames, options.tracking);
    for (int k = 0; k < frames; ++k) {
      Stopwatch read;
      const cv::Mat image = ReadFrame(sequence, sequence.frames, k, "frames");
      result.seconds.read_images += read.Lap();
      tracker.AddFrame(k, image, CamFromPart(result, sequence.frames[k].angle_deg));
    }
    result.transitions = tracker.transitions().clone();
  }
  result.seconds.tracking = stage.Lap() - result.seconds.read_images;
  // Whether the frames cover the whole turn evenly (then a window of all frames wraps).
  const double step = frames > 1 ? sequence.frames[1].angle_deg - sequence.frames[0].angle_deg : 0;
  bool whole_turn = frames > 1 && std::abs(step * frames - 360.0) < 1e-6 * 360;
  for (int k = 1; k < frames && whole_turn; ++k) {
    whole_turn = std::abs(sequence.frames[k].angle_deg - sequence.frames[0].angle_deg - k * step) < 1e-6;
  }
  // Discrimination per surface over its window.
  const std::size_t points = result.grid.points.size();
  result.status.assign(points, PointStatus::kUninspected);
  result.distance.assign(points, kNaN);
  result.lambda.assign(points, kNaN);
  for (std::size_t s = 0; s < result.grid.surfaces.size(); ++s) {
    const GridSurface& surface = result.grid.surfaces[s];
    TurntableSurfaceResult surface_result;
    surface_result.surface = static_cast<int>(s);
    std::vector<int> visible(frames, 0);
    for (int p = surface.first_point; p < surface.first_point + surface.point_count; ++p) {
      const float* row = result.transitions.ptr<float>(p);
      for (int k = 0; k < frames; ++k) visible[k] += std::isfinite(row[k]) ? 1 : 0;
    }
    const int most = *std::max_element(visible.begin(), visible.end());
    std::vector<bool> seen(frames);
    for (int k = 0; k < frames; ++k) seen[k] = most > 0 && visible[k] >= options.min_window_fraction * most;
    const auto [first, length] = most > 0 ? LongestRun(seen) : std::pair<int, int>{0, 0};
    surface_result.first_frame = first;
    surface_result.frames = length;
    surface_result.periodic = whole_turn && length == frames;
    cv::Mat window(surface.point_count, std::max(length, 1), CV_32F, cv::Scalar(kNaN));
    for (int i = 0; i < surface.point_count; ++i) {
      const float* row = result.transitions.ptr<float>(surface.first_point + i);
      for (int t = 0; t < length; ++t) window.at<float>(i, t) = row[(first + t) % frames];
    }
    if (length > 0) {
      surface_result.discrimination = DiscriminateSurface(window, surface_result.periodic, options.discrimination);
    } else {
      surface_result.discrimination.status.assign(surface.point_count, PointStatus::kUninspected);
      surface_result.discrimination.distance.assign(surface.point_count, kNaN);
      surface_result.discrimination.points = surface_result.discrimination.uninspected = surface.point_count;
      surface_result.discrimination.message = "never seen";
    }
    for (int i = 0; i < surface.point_count; ++i) {
      const int p = surface.first_point + i;
      result.status[p] = surface_result.discrimination.status[i];
      result.distance[p] = surface_result.discrimination.distance[i];
      result.lambda[p] = surface_result.discrimination.lambda;
    }
    result.surfaces.push_back(std::move(surface_result));
  }
  for (PointStatus status : result.status) {
    result.inspected += status != PointStatus::kUninspected;
    result.abnormal += status == PointStatus::kAbnormal;
  }
  result.uninspected = static_cast<int>(points) - result.inspected;
  result.seconds.discrimination = stage.Lap();
  // Defects: clusters of abnormal points.
  std::vector<std::uint8_t> flagged(points);
  std::vector<double> ratio(points);
  for (std::size_t p = 0; p < points; ++p) {
    flagged[p] = result.status[p] == PointStatus::kAbnormal;
    ratio[p] = result.distance[p] / result.lambda[p];
  }
  for (const PointCluster& cluster :
       DefectClusters(result.grid, flagged, ratio, options, &result.dropped_clusters, &result.weak_clusters)) {
    TurntableDefectFound defect;
    defect.surface = cluster.surface;
    defect.points = cluster.points;
    defect.centroid_in_part = cluster.centroid_in_part;
    defect.area_mm2 = cluster.area_mm2;
    defect.length_mm = cluster.length_mm;
    for (int p : cluster.points) defect.peak_ratio = std::max(defect.peak_ratio, ratio[p]);
    result.defects.push_back(std::move(defect));
  }
  result.seconds.clustering = stage.Lap();
  result.seconds.total = total.Lap();
  result.ok = true;
  return result;
}

namespace {

struct TruthLabels {
  std::vector<int> defect;  // per point: the defect its cell touches, -1 for none
  std::vector<bool> near;   // within a spacing of some defect (not a false positive)
};

// A point is on a defect when its cell overlaps the defect by a pixel (pixel_mm): the
// circle inscribed in the cell, shrunk by a pixel, touches it.
TruthLabels LabelPoints(const SurfaceGrid& grid, const std::vector<TurntableDefect>& defects, double pixel_mm) {
  TruthLabels labels;
  labels.defect.assign(grid.points.size(), -1);
  labels.near.assign(grid.points.size(), false);
  for (std::size_t p = 0; p < grid.points.size(); ++p) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t d = 0; d < defects.size(); ++d) {
      const double distance = defects[d].Distance(grid.points[p].point_in_part);
      if (distance < best) {
        best = distance;
        if (distance <= 0.5 * grid.spacing_mm - pixel_mm) labels.defect[p] = static_cast<int>(d);
      }
    }
    labels.near[p] = best <= grid.spacing_mm;
  }
  return labels;
}

// Defects found among the flagged points (as InspectTurntable finds them) that touch no
// true defect.
int FalseDefects(const SurfaceGrid& grid, const std::vector<std::uint8_t>& flagged, const std::vector<double>& ratio,
                 const TruthLabels& labels, const TurntableInspectionOptions& options) {
  int count = 0;
  for (const PointCluster& cluster : DefectClusters(grid, flagged, ratio, options)) {
    count += std::none_of(cluster.points.begin(), cluster.points.end(), [&](int p) { return labels.near[p]; });
  }
  return count;
}

}  // namespace

TurntableEvaluation EvaluateTurntable(const TurntableInspectionResult& result, const TurntableSequence& sequence,
                                      const TurntableTruth& truth, const TurntableInspectionOptions& options) {
  options.Check();
  TurntableEvaluation evaluation;
  if (!result.ok) return evaluation;
  // Calibration and pose.
  evaluation.magnification_error = std::abs(result.calibration.calibration.fx / truth.fx - 1);
  const Eigen::Vector3d axis = result.calibration.cam_from_table.rotation().col(2);
  const Eigen::Vector3d true_axis = truth.cam_from_table.rotation().col(2);
  evaluation.axis_error_deg = std::acos(std::clamp(axis.dot(true_axis), -1.0, 1.0)) * kRadToDeg;
  evaluation.centre_error_px = (result.calibration.centre_px - truth.centre_px).norm();
  const Rigid3 estimate = CamFromPart(result, 0.0);
  const Rigid3 exact = truth.cam_from_table * truth.table_from_part;
  evaluation.pose_position_error_mm = (estimate.translation() - exact.translation()).head<2>().norm();
  evaluation.pose_angle_error_deg =
      Eigen::AngleAxisd(estimate.rotation().transpose() * exact.rotation()).angle() * kRadToDeg;

  const SurfaceGrid& grid = result.grid;
  const TruthLabels labels = LabelPoints(grid, truth.defects, 1.0 / result.calibration.calibration.fx);
  const std::size_t points = grid.points.size();
  const auto score = [&](const std::vector<std::uint8_t>& flagged, std::vector<double>* recall, int* false_points) {
    std::vector<int> found(truth.defects.size(), 0), total(truth.defects.size(), 0);
    *false_points = 0;
    for (std::size_t p = 0; p < points; ++p) {
      if (labels.defect[p] >= 0) {
        ++total[labels.defect[p]];
        found[labels.defect[p]] += flagged[p] != 0;
      }
      if (flagged[p] && !labels.near[p]) ++*false_points;
    }
    recall->clear();
    for (std::size_t d = 0; d < truth.defects.size(); ++d) {
      recall->push_back(total[d] > 0 ? static_cast<double>(found[d]) / total[d] : kNaN);
    }
    return std::make_pair(found, total);
  };
  std::vector<std::uint8_t> flagged(points);
  for (std::size_t p = 0; p < points; ++p) flagged[p] = result.status[p] == PointStatus::kAbnormal;
  std::vector<double> recall;
  const auto [found, total] = score(flagged, &recall, &evaluation.false_points);
  evaluation.precision = result.abnormal > 0 ? 1.0 - static_cast<double>(evaluation.false_points) / result.abnormal : kNaN;
  for (const TurntableDefectFound& defect : result.defects) {
    evaluation.false_defects +=
        std::none_of(defect.points.begin(), defect.points.end(), [&](int p) { return labels.near[p]; });
  }
  for (std::size_t d = 0; d < truth.defects.size(); ++d) {
    TurntableDefectScore s;
    s.name = truth.defects[d].name;
    s.kind = ToString(truth.defects[d].kind);
    s.area_mm2 = truth.defects[d].AreaMm2();
    s.truth_points = total[d];
    s.found_points = found[d];
    s.recall = recall[d];
    evaluation.defects.push_back(s);
  }
  // The lambda table.
  for (double factor : options.lambda_factors) {
    LambdaRow row;
    row.factor = factor;
    std::vector<std::uint8_t> at(points);
    std::vector<double> ratio(points);
    int flagged_count = 0;
    for (std::size_t p = 0; p < points; ++p) {
      ratio[p] = result.distance[p] / (factor * result.lambda[p]);
      at[p] = std::isfinite(ratio[p]) && ratio[p] > 1;
      flagged_count += at[p];
    }
    int false_points = 0;
    score(at, &row.recall, &false_points);
    row.precision = flagged_count > 0 ? 1.0 - static_cast<double>(false_points) / flagged_count : kNaN;
    row.false_defects = FalseDefects(grid, at, ratio, labels, options);
    evaluation.lambda_table.push_back(row);
  }
  // The single-shot baseline: per defect the frame where it shows best (frame 0 for a
  // part without defects).
  const int frames = result.transitions.cols;
  std::vector<int> chosen(truth.defects.size(), 0);
  for (std::size_t d = 0; d < truth.defects.size(); ++d) {
    int surface = -1;
    for (std::size_t p = 0; p < points && surface < 0; ++p) {
      if (labels.defect[p] == static_cast<int>(d)) surface = grid.points[p].surface;
    }
    if (surface < 0) continue;  // no grid point on it
    const GridSurface& on = grid.surfaces[surface];
    double best = -1;
    for (int k = 0; k < frames; ++k) {
      // Its points' mean grey against the median of the rest of its surface.
      double sum = 0;
      int count = 0;
      std::vector<double> rest;
      for (int p = on.first_point; p < on.first_point + on.point_count; ++p) {
        const float value = result.transitions.at<float>(p, k);
        if (!std::isfinite(value)) continue;
        if (labels.defect[p] == static_cast<int>(d)) {
          sum += value;
          ++count;
        } else if (!labels.near[p]) {
          rest.push_back(value);
        }
      }
      if (count == 0 || rest.empty()) continue;
      const double contrast = std::abs(sum / count - Median(rest));
      if (contrast > best) best = contrast, chosen[d] = k;
    }
  }
  if (truth.defects.empty()) chosen.push_back(0);
  std::set<int> baseline_frames(chosen.begin(), chosen.end());
  std::vector<std::uint8_t> baseline_any(points, 0);
  std::map<int, std::vector<std::uint8_t>> flagged_in;
  for (int k : baseline_frames) {
    const cv::Mat image = ReadFrame(sequence, sequence.frames, k, "frames");
    cv::Mat blurred, laplacian;
    image.convertTo(blurred, CV_32F);
    if (options.baseline.blur_sigma_px > 0) cv::GaussianBlur(blurred, blurred, cv::Size(), options.baseline.blur_sigma_px);
    cv::Laplacian(blurred, laplacian, CV_32F, options.baseline.laplacian_ksize);
    laplacian = cv::abs(laplacian);
    TransitionTracker tracker(grid, *sequence.part, result.calibration.camera, 1, options.tracking);
    tracker.AddFrame(0, laplacian, CamFromPart(result, sequence.frames[k].angle_deg));
    std::vector<double> values(points);
    for (std::size_t p = 0; p < points; ++p) values[p] = tracker.transitions().at<float>(static_cast<int>(p), 0);
    const double delta = RobustThreshold(values, options.baseline.threshold_mads);
    std::vector<std::uint8_t> at(points);
    std::vector<double> ratio(points);
    for (std::size_t p = 0; p < points; ++p) {
      ratio[p] = values[p] / delta;
      at[p] = std::isfinite(values[p]) && values[p] > delta;
    }
    // The same defect rule as ours (min_defect_points, defect_peak_lambdas of delta).
    evaluation.baseline_false_defects += FalseDefects(grid, at, ratio, labels, options);
    for (std::size_t p = 0; p < points; ++p) {
      if (at[p] && !labels.near[p]) ++evaluation.baseline_false_points;
    }
    flagged_in[k] = std::move(at);
  }
  evaluation.baseline_frames.assign(baseline_frames.begin(), baseline_frames.end());
  for (std::size_t d = 0; d < truth.defects.size(); ++d) {
    const std::vector<std::uint8_t>& at = flagged_in[chosen[d]];
    int hit = 0;
    for (std::size_t p = 0; p < points; ++p) hit += labels.defect[p] == static_cast<int>(d) && at[p];
    evaluation.defects[d].baseline_frame = chosen[d];
    evaluation.defects[d].baseline_found = hit;
    evaluation.defects[d].baseline_recall = total[d] > 0 ? static_cast<double>(hit) / total[d] : kNaN;
  }
  return evaluation;
}

}  // namespace cadinspect
