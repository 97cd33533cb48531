#include "cadinspect/report/turntable_report.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

// NaN and infinity as JSON null.
Json Number(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

Json SecondsJson(const TurntableStageSeconds& s) {
  return {{"calibration", s.calibration}, {"pose", s.pose},   {"grid", s.grid},
          {"read_images", s.read_images}, {"tracking", s.tracking}, {"discrimination", s.discrimination},
          {"clustering", s.clustering},   {"total", s.total}};
}

Json EvaluationJson(const TurntableEvaluation& e) {
  Json defects = Json::array();
  for (const TurntableDefectScore& d : e.defects) {
    defects.push_back({{"name", d.name},
                       {"kind", d.kind},
                       {"area_mm2", d.area_mm2},
                       {"truth_points", d.truth_points},
                       {"found_points", d.found_points},
                       {"recall", Number(d.recall)},
                       {"baseline", {{"frame", d.baseline_frame},
                                     {"found_points", d.baseline_found},
                                     {"recall", Number(d.baseline_recall)}}}});
  }
  Json table = Json::array();
  for (const LambdaRow& row : e.lambda_table) {
    Json recall = Json::array();
    for (double r : row.recall) recall.push_back(Number(r));
    table.push_back({{"lambda_factor", row.factor},
                     {"recall", recall},
                     {"precision", Number(row.precision)},
                     {"false_defects", row.false_defects}});
  }
  return {{"defects", defects},
          {"false_defects", e.false_defects},
          {"false_points", e.false_points},
          {"precision", Number(e.precision)},
          {"baseline", {{"false_defects", e.baseline_false_defects},
                        {"false_points", e.baseline_false_points},
                        {"frames", e.baseline_frames}}},
          {"calibration", {{"magnification_error", e.magnification_error},
                           {"axis_error_deg", e.axis_error_deg},
                           {"centre_error_px", e.centre_error_px}}},
          {"pose", {{"position_error_mm", e.pose_position_error_mm}, {"angle_error_deg", e.pose_angle_error_deg}}},
          {"lambda_table", table}};
}

Json RunJson(const TurntableRun& run) {
  const TurntableInspectionResult& r = run.result;
  Json json = {{"name", run.sequence.name}, {"folder", run.sequence.folder.string()}, {"ok", r.ok}, {"message", r.message}};
  const TurntableCalibrationResult& c = r.calibration;
  json["calibration"] = {{"ok", c.ok},
                         {"fx", c.calibration.fx},
                         {"magnification", c.calibration.magnification},
                         {"rms_px", c.calibration.rms_px},
                         {"centre_px", {c.centre_px.x(), c.centre_px.y()}},
                         {"turn_rms_px", c.turn_rms_px},
                         {"images", c.images},
                         {"detected", c.detected},
                         {"message", c.message}};
  const TablePoseResult& p = r.pose;
  json["pose"] = {{"found", p.found},       {"why", p.why},
                  {"x_mm", p.x_mm},         {"y_mm", p.y_mm},
                  {"theta_deg", p.theta_deg}, {"rms_px", p.rms_px},
                  {"outline_rms_px", p.outline_rms_px}, {"matched_corners", p.matched_corners},
                  {"image_corners", p.image_corners}};
  json["seconds"] = SecondsJson(r.seconds);
  if (!r.ok) return json;
  json["points"] = {{"total", r.grid.points.size()},
                    {"inspected", r.inspected},
                    {"abnormal", r.abnormal},
                    {"uninspected", r.uninspected},
                    {"spacing_mm", r.grid.spacing_mm}};
  Json surfaces = Json::array();
  for (const TurntableSurfaceResult& s : r.surfaces) {
    const GridSurface& g = r.grid.surfaces[s.surface];
    const DiscriminationResult& d = s.discrimination;
    surfaces.push_back({{"surface", s.surface},
                        {"normal_in_part", VectorToJson(g.normal)},
                        {"points", g.point_count},
                        {"first_frame", s.first_frame},
                        {"frames", s.frames},
                        {"periodic", s.periodic},
                        {"lambda", Number(d.lambda)},
                        {"components", d.components},
                        {"inspected", d.inspected},
                        {"abnormal", d.abnormal},
                        {"message", d.message}});
  }
  json["surfaces"] = surfaces;
  Json defects = Json::array();
  for (const TurntableDefectFound& d : r.defects) {
    defects.push_back({{"surface", d.surface},
                       {"centroid_in_part", VectorToJson(d.centroid_in_part)},
                       {"area_mm2", d.area_mm2},
                       {"length_mm", d.length_mm},
                       {"points", d.points.size()},
                       {"peak_ratio", d.peak_ratio}});
  }
  json["defects"] = defects;
  json["dropped_clusters"] = r.dropped_clusters;
  json["weak_clusters"] = r.weak_clusters;
  Json abnormal = Json::array();
  for (std::size_t i = 0; i < r.status.size(); ++i) {
    if (r.status[i] == PointStatus::kAbnormal) abnormal.push_back(VectorToJson(r.grid.points[i].point_in_part));
  }
  json["abnormal_points_in_part"] = abnormal;
  if (run.evaluation) json["evaluation"] = EvaluationJson(*run.evaluation);
  return json;
}

std::string FixedOrDash(double value, int digits) { return std::isfinite(value) ? Fixed(value, digits) : "-"; }

// The first frame with the abnormal points (red), the other inspected points (faint
// green) and the true defects' points (yellow rings).
cv::Mat DefectMap(const TurntableRun& run) {
  const TurntableInspectionResult& r = run.result;
  const cv::Mat grey = ReadGreyImage(run.sequence.frames.front().image);
  cv::Mat map;
  cv::cvtColor(grey, map, cv::COLOR_GRAY2BGR);
  const Rigid3 cam_from_part = CamFromPart(r, run.sequence.frames.front().angle_deg);
  for (std::size_t i = 0; i < r.grid.points.size(); ++i) {
    if (!std::isfinite(r.transitions.at<float>(static_cast<int>(i), 0))) continue;  // not seen in it
    Eigen::Vector2d pixel;
    if (!r.calibration.camera.Project(cam_from_part * r.grid.points[i].point_in_part, &pixel)) continue;
    const cv::Point at(static_cast<int>(std::lround(pixel.x())), static_cast<int>(std::lround(pixel.y())));
    if (run.truth) {
      for (const TurntableDefect& d : run.truth->defects) {
        if (d.Distance(r.grid.points[i].point_in_part) <= 0.5 * r.grid.spacing_mm) {
          cv::circle(map, at, 4, cv::Scalar(0, 220, 255), 1, cv::LINE_AA);
        }
      }
    }
    if (r.status[i] == PointStatus::kAbnormal) {
      cv::circle(map, at, 2, cv::Scalar(0, 0, 255), cv::FILLED, cv::LINE_AA);
    } else if (r.status[i] == PointStatus::kNormal) {
      cv::circle(map, at, 1, cv::Scalar(60, 200, 60), cv::FILLED);
    }
  }
  return map;
}

// Transition plots like figure 5: up to 4 abnormal points (red) and 8 normal points of
// the same surface (grey), grey level over table angle.
std::string TransitionSvg(const TurntableRun& run, int surface) {
  const TurntableInspectionResult& r = run.result;
  const GridSurface& s = r.grid.surfaces[surface];
  std::vector<int> abnormal, normal;
  for (int p = s.first_point; p < s.first_point + s.point_count; ++p) {
    if (r.status[p] == PointStatus::kAbnormal) abnormal.push_back(p);
    else if (r.status[p] == PointStatus::kNormal) normal.push_back(p);
  }
  std::sort(abnormal.begin(), abnormal.end(), [&](int a, int b) { return r.distance[a] > r.distance[b]; });
  if (abnormal.size() > 4) abnormal.resize(4);
  std::vector<int> normal_pick;
  for (std::size_t i = 0; i < 8 && !normal.empty(); ++i) normal_pick.push_back(normal[i * normal.size() / 8]);
  const int frames = r.transitions.cols;
  const double width = 640, height = 220, left = 40, bottom = 20;
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" style=\"background:#fff;border:1px solid #ccc\">";
  const auto line = [&](int p, const char* colour) {
    svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1\" points=\"";
    bool open = false;
    for (int k = 0; k < frames; ++k) {
      const float v = r.transitions.at<float>(p, k);
      if (!std::isfinite(v)) {
        if (open) svg << "\"/><polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1\" points=\"";
        open = false;
        continue;
      }
      const double x = left + (width - left - 5) * k / std::max(1, frames - 1);
      const double y = (height - bottom) * (1.0 - v / 255.0);
      svg << FixedOrDash(x, 1) << "," << FixedOrDash(y, 1) << " ";
      open = true;
    }
    svg << "\"/>";
  };
  for (int p : normal_pick) line(p, "#999");
  for (int p : abnormal) line(p, "#d00");
  svg << "<text x=\"2\" y=\"12\" font-size=\"10\">255</text><text x=\"2\" y=\"" << height - bottom
      << "\" font-size=\"10\">0</text><text x=\"" << left << "\" y=\"" << height - 4
      << "\" font-size=\"10\">table angle 0 to 360 degrees (frames " << frames << ")</text></svg>";
  return svg.str();
}

}  // namespace

Json TurntableRunsToJson(const std::vector<TurntableRun>& runs) {
  Json sequences = Json::array();
  Json defects = Json::array();
  int false_defects = 0, baseline_false = 0;
  bool evaluated = false;
  for (const TurntableRun& run : runs) {
    sequences.push_back(RunJson(run));
    if (!run.evaluation) continue;
    evaluated = true;
    false_defects += run.evaluation->false_defects;
    baseline_false += run.evaluation->baseline_false_defects;
    for (const TurntableDefectScore& d : run.evaluation->defects) {
      defects.push_back({{"sequence", run.sequence.name},
                         {"name", d.name},
                         {"kind", d.kind},
                         {"recall", Number(d.recall)},
                         {"baseline_recall", Number(d.baseline_recall)}});
    }
  }
  Json summary = {{"sequences", runs.size()}};
  if (evaluated) {
    summary["defects"] = defects;
    summary["false_defects"] = false_defects;
    summary["baseline"] = {{"false_defects", baseline_false}};
  }
  return {{"format", kTurntableResultFormat}, {"sequences", sequences}, {"summary", summary}};
}

std::string TurntableReportHtml(const std::vector<TurntableRun>& runs, const std::string& title) {
  std::ostringstream page;
  page << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" << EscapeHtml(title)
       << "</title><style>body{font-family:sans-serif;margin:1.5em}table{border-collapse:collapse}"
          "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}th{background:#eee}"
          "img{max-width:100%}</style></head><body>";
  page << "<h1>" << EscapeHtml(title) << "</h1>";
  page << "<table><tr><th>sequence</th><th>status</th><th>defects found</th><th>abnormal points</th>"
          "<th>inspected points</th><th>not inspected</th><th>seconds</th></tr>";
  for (const TurntableRun& run : runs) {
    const TurntableInspectionResult& r = run.result;
    page << "<tr class=\"sequence\"><td>" << EscapeHtml(run.sequence.name) << "</td><td>"
         << (r.ok ? "inspected" : EscapeHtml(r.message)) << "</td><td>" << r.defects.size() << "</td><td>" << r.abnormal
         << "</td><td>" << r.inspected << "</td><td>" << r.uninspected << "</td><td>" << FixedOrDash(r.seconds.total, 1)
         << "</td></tr>";
  }
  page << "</table>";
  for (const TurntableRun& run : runs) {
    const TurntableInspectionResult& r = run.result;
    page << "<h2>" << EscapeHtml(run.sequence.name) << "</h2>";
    page << "<p>Calibration: " << r.calibration.detected << " of " << r.calibration.images
         << " board images, f = " << FixedOrDash(r.calibration.calibration.fx, 4) << " px/mm, RMS "
         << FixedOrDash(r.calibration.calibration.rms_px, 3) << " px, axis at (" << FixedOrDash(r.calibration.centre_px.x(), 2)
         << ", " << FixedOrDash(r.calibration.centre_px.y(), 2) << ") px. Pose: x " << FixedOrDash(r.pose.x_mm, 3) << " mm, y "
         << FixedOrDash(r.pose.y_mm, 3) << " mm, theta " << FixedOrDash(r.pose.theta_deg, 3) << " deg (corner RMS "
         << FixedOrDash(r.pose.rms_px, 2) << " px, outline RMS " << FixedOrDash(r.pose.outline_rms_px, 2) << " px).</p>";
    if (!r.ok) continue;
    if (run.evaluation) {
      const TurntableEvaluation& e = *run.evaluation;
      page << "<p>Against the truth: magnification error " << FixedOrDash(100 * e.magnification_error, 4)
           << " %, axis " << FixedOrDash(e.axis_error_deg, 4) << " deg, centre " << FixedOrDash(e.centre_error_px, 3)
           << " px; pose " << FixedOrDash(e.pose_position_error_mm, 3) << " mm, " << FixedOrDash(e.pose_angle_error_deg, 3)
           << " deg. False defects: " << e.false_defects << " (single shot: " << e.baseline_false_defects
           << ").</p><table><tr><th>defect</th><th>kind</th><th>area mm&sup2;</th><th>points</th><th>recall</th>"
              "<th>single-shot recall</th><th>its frame</th></tr>";
      for (const TurntableDefectScore& d : e.defects) {
        page << "<tr class=\"defect\"><td>" << EscapeHtml(d.name) << "</td><td>" << d.kind << "</td><td>"
             << FixedOrDash(d.area_mm2, 2) << "</td><td>" << d.truth_points << "</td><td>" << FixedOrDash(d.recall, 3)
             << "</td><td>" << FixedOrDash(d.baseline_recall, 3) << "</td><td>" << d.baseline_frame << "</td></tr>";
      }
      page << "</table><h3>Precision and recall against lambda</h3><table><tr><th>lambda / default</th>";
      for (const TurntableDefectScore& d : e.defects) page << "<th>recall " << EscapeHtml(d.name) << "</th>";
      page << "<th>precision</th><th>false defects</th></tr>";
      for (const LambdaRow& row : e.lambda_table) {
        page << "<tr><td>" << FixedOrDash(row.factor, 2) << "</td>";
        for (double v : row.recall) page << "<td>" << FixedOrDash(v, 3) << "</td>";
        page << "<td>" << FixedOrDash(row.precision, 3) << "</td><td>" << row.false_defects << "</td></tr>";
      }
      page << "</table>";
    }
    page << "<h3>Defect map</h3><p>First frame; red: abnormal points, green: inspected normal points"
         << (run.truth ? ", yellow rings: the true defects' points" : "") << ".</p><img alt=\"defect map\" src=\""
         << PngDataUri(DefectMap(run)) << "\">";
    page << "<table><tr><th>defect found</th><th>surface</th><th>centroid on the CAD (mm)</th><th>area mm&sup2;</th>"
            "<th>length mm</th><th>peak distance / lambda</th></tr>";
    for (std::size_t i = 0; i < r.defects.size(); ++i) {
      const TurntableDefectFound& d = r.defects[i];
      page << "<tr class=\"found\"><td>" << i << "</td><td>" << d.surface << "</td><td>(" << FixedOrDash(d.centroid_in_part.x(), 2)
           << ", " << FixedOrDash(d.centroid_in_part.y(), 2) << ", " << FixedOrDash(d.centroid_in_part.z(), 2) << ")</td><td>"
           << FixedOrDash(d.area_mm2, 2) << "</td><td>" << FixedOrDash(d.length_mm, 2) << "</td><td>" << FixedOrDash(d.peak_ratio, 2)
           << "</td></tr>";
    }
    page << "</table><p>Clusters of abnormal points not counted as defects: " << r.dropped_clusters
         << " below the minimum point count, " << r.weak_clusters
         << " whose peak stays below the defect rule's multiple of lambda (result.json: dropped_clusters, "
            "weak_clusters).</p>";
    page << "<h3>Transitions</h3><p>Grey level of surface points over the turn (the paper's figure 5): "
            "red the most abnormal points, grey normal points of the same surface.</p>";
    std::vector<int> shown;
    for (const TurntableDefectFound& d : r.defects) {
      if (std::find(shown.begin(), shown.end(), d.surface) == shown.end()) shown.push_back(d.surface);
    }
    if (shown.empty() && !r.surfaces.empty()) shown.push_back(0);
    for (int surface : shown) {
      page << "<p>Surface " << surface << "</p>" << TransitionSvg(run, surface);
    }
  }
  page << "</body></html>\n";
  return page.str();
}

void WriteTurntableReport(const std::filesystem::path& path, const std::vector<TurntableRun>& runs,
                          const std::string& title) {
  WriteFileAtomically(path, TurntableReportHtml(runs, title));
}

}  // namespace cadinspect
