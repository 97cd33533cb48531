#include "cadinspect/report/lens_report.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "cadinspect/io/json_pose.h"
#include "cadinspect/lens/lens_dataset.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

Json GuidelineJson(const LensGuideline& guideline) {
  Json zones = Json::object();
  for (int z = 0; z < kLensZoneCount; ++z) {
    const ZoneLimits& l = guideline.zones[z];
    zones[ToString(static_cast<LensZone>(z))] = {{"max_punctual_mm", l.max_punctual_mm},
                                                 {"max_linear_mm", l.max_linear_mm},
                                                 {"max_surface_mm2", l.max_surface_mm2},
                                                 {"max_count", l.max_count}};
  }
  return zones;
}

Json ViewJson(int index, const ViewPose& view, const LensSensor& sensor, const LensSetup* setup) {
  const Viewpoint& v = view.viewpoint;
  Json json = {{"index", index},
               {"viewpoint", Json::array({v.x, v.y, v.z, v.theta_z})},
               {"cam_from_lens", PoseToJson(view.cam_from_lens)},
               {"aim_element", view.aim_element},
               {"distance_mm", view.aim_distance_mm},
               {"mm_per_px", sensor.MmPerPxAt(view.aim_distance_mm)}};
  if (setup != nullptr) {
    json["covered"] = setup->covered.at(index).size();
    json["owned"] = std::count(setup->plan.owner.begin(), setup->plan.owner.end(), index);
  }
  return json;
}

Json PlanJson(const LensSetup* setup, const std::vector<ViewPose>& poses, const LensSensor& sensor) {
  Json views = Json::array();
  for (std::size_t i = 0; i < poses.size(); ++i) views.push_back(ViewJson(static_cast<int>(i), poses[i], sensor, setup));
  Json plan = {{"views", views}};
  if (setup == nullptr) return plan;
  const LensPlan& p = setup->plan;
  plan["elements"] = setup->lens.elements.size();
  plan["lens_area_mm2"] = setup->model->lens_area_mm2();
  plan["genetic"] = {{"control_genes", p.genetic.control_genes},
                     {"fitness", p.genetic.fitness},
                     {"obj1", p.genetic.obj1},
                     {"obj2", p.genetic.obj2},
                     {"views_before_drop", p.genetic.views_before_drop},
                     {"generations", p.genetic.best_fitness.size()},
                     {"view_evaluations", p.genetic.view_evaluations},
                     {"seconds", p.genetic_seconds}};
  plan["greedy"] = {{"views", p.greedy_views}, {"complete", p.greedy_complete}, {"seconds", p.greedy_seconds}};
  plan["ilp"] = {{"views", p.ilp_views}, {"status", p.ilp_status}, {"seconds", p.ilp_seconds}};
  plan["candidates"] = p.candidates;
  plan["uncovered_elements"] = p.uncovered;
  plan["impossible_elements"] = p.impossible;
  plan["seconds"] = setup->seconds;
  return plan;
}

Json DefectJson(const FoundLensDefect& d) {
  return {{"pose", d.pose},
          {"lighting", ToString(d.lighting)},
          {"zone", ToString(d.measured.zone)},
          {"kind", ToString(d.measured.kind)},
          {"pixels", d.measured.pixels},
          {"area_mm2", d.measured.area_mm2},
          {"major_axis_mm", d.measured.major_axis_mm},
          {"mm_per_px", d.mm_per_px},
          {"centroid_px", Json::array({d.measured.centroid_px.x, d.measured.centroid_px.y})},
          {"centre_in_lens", VectorToJson(d.centre_in_lens)},
          {"cut_by_image_edge", d.cut_by_image_edge},
          {"ok", d.within_limits}};
}

Json RunJson(const LensRun& run) {
  const LensInspectionResult& r = run.result;
  Json defects = Json::array();
  for (const FoundLensDefect& d : r.defects) defects.push_back(DefectJson(d));
  Json poses = Json::array();
  int index = 0;
  for (const LensPoseResult& pose : r.poses) {
    Json owned = Json::array();
    for (const FoundLensDefect& d : pose.defects) {
      (void)d;
      owned.push_back(index++);
    }
    poses.push_back({{"pose", pose.pose},
                     {"threshold_stripes", pose.stripes.threshold},
                     {"threshold_uniform", pose.uniform.threshold},
                     {"regions_not_owned", pose.regions_not_owned},
                     {"defects", owned},
                     {"seconds", pose.seconds}});
  }
  Json violations = Json::array();
  for (const LensViolation& v : r.decision.violations) {
    violations.push_back({{"defect", v.defect},
                          {"zone", ToString(v.zone)},
                          {"limit", v.limit},
                          {"value", v.value},
                          {"limit_value", v.limit_value},
                          {"reason", v.reason}});
  }
  Json json = {{"name", run.name},
               {"kind", run.kind},
               {"decision", r.decision.accepted ? "accept" : "reject"},
               {"violations", violations},
               {"duplicates", r.duplicates},
               {"defects", defects},
               {"poses", poses},
               {"seconds", r.seconds}};
  if (run.truth) json["truth"] = LensDefectsToJson(*run.truth);
  if (run.evaluation) {
    const LensEvaluation& e = *run.evaluation;
    Json matches = Json::array();
    for (const LensDefectMatch& m : e.matches) {
      matches.push_back({{"truth", m.truth},
                         {"found", m.found},
                         {"above_limit", m.above_limit},
                         {"measured_mm", m.measured_mm}});
    }
    json["evaluation"] = {{"defects_total", e.defects_total},
                          {"defects_found", e.defects_found},
                          {"above_limit_total", e.above_total},
                          {"above_limit_found", e.above_found},
                          {"false_defects", e.false_defects},
                          {"should_reject", e.should_reject},
                          {"false_reject", e.false_reject},
                          {"false_accept", e.false_accept},
                          {"matches", matches}};
  }
  return json;
}

// A top view (x right, y up) of the elements coloured by zone, each outlined in the
// colour of the view that owns it, with the views' aims numbered.
std::string PlanSvg(const LensSetup& setup) {
  const Eigen::AlignedBox3d& box = setup.lens.mesh->bounding_box();
  const double scale = 900.0 / std::max(1.0, box.sizes().x());
  const double w = box.sizes().x() * scale + 20, h = box.sizes().y() * scale + 20;
  auto sx = [&](double x) { return 10 + (x - box.min().x()) * scale; };
  auto sy = [&](double y) { return 10 + (box.max().y() - y) * scale; };
  const char* zone_fill[] = {"#f4a6a6", "#f6e3a1", "#b9e4b0"};
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << Fixed(w, 0) << "\" height=\"" << Fixed(h, 0)
      << "\">";
  const double half = 0.5 * setup.lens.options.element_mm * scale;
  for (std::size_t e = 0; e < setup.lens.elements.size(); ++e) {
    const LensElement& el = setup.lens.elements[e];
    const int owner = setup.plan.owner.at(e);
    const int hue = owner < 0 ? 0 : (owner * 137) % 360;
    svg << "<rect x=\"" << Fixed(sx(el.centre_in_lens.x()) - half, 1) << "\" y=\""
        << Fixed(sy(el.centre_in_lens.y()) - half, 1) << "\" width=\"" << Fixed(2 * half, 1) << "\" height=\""
        << Fixed(2 * half, 1) << "\" fill=\"" << zone_fill[static_cast<int>(el.zone)] << "\" stroke=\""
        << (owner < 0 ? std::string("black") : "hsl(" + std::to_string(hue) + ",70%,35%)")
        << "\" stroke-width=\"1\"/>";
  }
  for (std::size_t v = 0; v < setup.plan.views.size(); ++v) {
    const int aim = setup.plan.views[v].aim_element;
    if (aim < 0) continue;
    const Eigen::Vector3d& c = setup.lens.elements[aim].centre_in_lens;
    svg << "<circle cx=\"" << Fixed(sx(c.x()), 1) << "\" cy=\"" << Fixed(sy(c.y()), 1)
        << "\" r=\"9\" fill=\"white\" stroke=\"black\"/><text x=\"" << Fixed(sx(c.x()), 1) << "\" y=\""
        << Fixed(sy(c.y()) + 4, 1) << "\" font-size=\"11\" text-anchor=\"middle\">" << v << "</text>";
  }
  svg << "</svg>";
  return svg.str();
}

// The pose image with each owned region boxed, green OK or red KO.
cv::Mat LabelledImage(const cv::Mat& grey, const std::vector<const FoundLensDefect*>& defects) {
  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  for (const FoundLensDefect* d : defects) {
    const cv::Scalar c = d->within_limits ? cv::Scalar(0, 180, 0) : cv::Scalar(0, 0, 255);
    cv::Rect box = d->measured.bbox_px;
    box.x -= 6;
    box.y -= 6;
    box.width += 12;
    box.height += 12;
    cv::rectangle(colour, box, c, 2);
    cv::putText(colour, d->within_limits ? "OK" : "KO", cv::Point(box.x, std::max(12, box.y - 4)),
                cv::FONT_HERSHEY_SIMPLEX, 0.6, c, 2);
  }
  return colour;
}

cv::Mat CropWithOutline(const FoundLensDefect& d) {
  cv::Mat colour;
  cv::cvtColor(d.crop, colour, cv::COLOR_GRAY2BGR);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(d.crop_mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::drawContours(colour, contours, -1, d.within_limits ? cv::Scalar(0, 180, 0) : cv::Scalar(0, 0, 255), 1);
  cv::Mat big;
  cv::resize(colour, big, cv::Size(), 2, 2, cv::INTER_NEAREST);
  return big;
}

}  // namespace

Json LensRunsToJson(const LensSetup* setup, const std::vector<ViewPose>& poses, const LensSensor& sensor,
                    const LensGuideline& guideline, const std::vector<LensRun>& runs) {
  Json root = {{"format", kLensResultFormat}, {"guideline", GuidelineJson(guideline)}};
  if (setup != nullptr) {
    Json zones = Json::object();
    for (int z = 0; z < kLensZoneCount; ++z) {
      const FuzzyResolutionResult& f = setup->zone_resolution[z];
      Json fired = Json::array();
      for (const FiredRule& rule : f.fired) fired.push_back({{"rule", rule.text}, {"strength", rule.strength}});
      zones[ToString(static_cast<LensZone>(z))] = {{"smallest_defect_mm", f.defect_mm},
                                                   {"mm_per_px", f.mm_per_px},
                                                   {"fired", fired}};
    }
    root["zone_resolution"] = zones;
  }
  root["plan"] = PlanJson(setup, poses, sensor);
  Json lenses = Json::array();
  int accepted = 0, found = 0, total = 0, above_found = 0, above_total = 0, false_rejects = 0,
      false_accepts = 0, false_defects = 0, poses_run = 0;
  double seconds = 0;
  bool evaluated = false;
  for (const LensRun& run : runs) {
    lenses.push_back(RunJson(run));
    accepted += run.result.decision.accepted ? 1 : 0;
    seconds += run.result.seconds;
    poses_run += static_cast<int>(run.result.poses.size());
    if (!run.evaluation) continue;
    evaluated = true;
    const LensEvaluation& e = *run.evaluation;
    found += e.defects_found;
    total += e.defects_total;
    above_found += e.above_found;
    above_total += e.above_total;
    false_rejects += e.false_reject ? 1 : 0;
    false_accepts += e.false_accept ? 1 : 0;
    false_defects += e.false_defects;
  }
  root["lenses"] = lenses;
  if (runs.size() == 1) root["decision"] = runs[0].result.decision.accepted ? "accept" : "reject";
  Json summary = {{"views", poses.size()},
                  {"lenses", runs.size()},
                  {"accepted", accepted},
                  {"rejected", static_cast<int>(runs.size()) - accepted},
                  {"seconds_per_pose", poses_run > 0 ? seconds / poses_run : 0.0}};
  if (setup != nullptr) {
    summary["ilp_bound"] = setup->plan.ilp_views >= 0 ? Json(setup->plan.ilp_views) : Json(nullptr);
    summary["greedy_views"] = setup->plan.greedy_views;
  }
  if (evaluated) {
    summary["defects_found"] = found;
    summary["defects_total"] = total;
    summary["above_limit_found"] = above_found;
    summary["above_limit_total"] = above_total;
    summary["false_rejects"] = false_rejects;
    summary["false_accepts"] = false_accepts;
    summary["false_defects"] = false_defects;
  }
  root["summary"] = summary;
  return root;
}

std::string LensReportHtml(const LensSetup* setup, const std::vector<ViewPose>& poses,
                           const LensGuideline& guideline, const std::vector<LensRun>& runs,
                           const std::string& title) {
  std::ostringstream page;
  page << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" << EscapeHtml(title)
       << "</title><style>body{font-family:sans-serif;margin:1em}table{border-collapse:collapse}"
          "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}.ko{color:#c00;font-weight:bold}"
          ".ok{color:#080}img{margin:2px;vertical-align:top}</style></head><body><h1>"
       << EscapeHtml(title) << "</h1>";
  int rejected = 0;
  for (const LensRun& run : runs) rejected += run.result.decision.accepted ? 0 : 1;
  page << "<p>" << poses.size() << " views; " << runs.size() << " lens(es): " << runs.size() - rejected
       << " accepted, " << rejected << " rejected.";
  if (setup != nullptr) {
    page << " Plan: genetic algorithm " << setup->plan.views.size() << " views (N = "
         << setup->plan.genetic.control_genes << " control genes), greedy " << setup->plan.greedy_views
         << ", ILP bound " << (setup->plan.ilp_views >= 0 ? std::to_string(setup->plan.ilp_views) : "not solved")
         << " (" << EscapeHtml(setup->plan.ilp_status) << "); " << setup->plan.uncovered.size()
         << " elements uncovered.";
  }
  page << "</p><h2>Guideline</h2><table><tr><th>zone</th><th>punctual mm</th><th>linear mm</th>"
          "<th>surface mm&sup2;</th><th>count</th>";
  if (setup != nullptr) page << "<th>required mm/px</th>";
  page << "</tr>";
  for (int z = 0; z < kLensZoneCount; ++z) {
    const ZoneLimits& l = guideline.zones[z];
    page << "<tr><td>" << ToString(static_cast<LensZone>(z)) << "</td><td>" << l.max_punctual_mm << "</td><td>"
         << l.max_linear_mm << "</td><td>" << Fixed(l.max_surface_mm2, 3) << "</td><td>" << l.max_count << "</td>";
    if (setup != nullptr) page << "<td>" << Fixed(setup->zone_resolution[z].mm_per_px, 3) << "</td>";
    page << "</tr>";
  }
  page << "</table>";
  if (setup != nullptr) {
    page << "<h2>Plan on the lens (top view)</h2><p>Elements coloured by zone, outlined in the colour of the "
            "view that owns them; circles: each view's aim.</p>"
         << PlanSvg(*setup);
  }
  page << "<h2>Lenses</h2><table><tr><th>lens</th><th>kind</th><th>decision</th><th>defects found</th>"
          "<th>true defects</th><th>score</th><th>reasons</th></tr>";
  for (const LensRun& run : runs) {
    const bool accepted = run.result.decision.accepted;
    page << "<tr><td>" << EscapeHtml(run.name) << "</td><td>" << EscapeHtml(run.kind) << "</td><td class=\""
         << (accepted ? "ok\">accept" : "ko\">reject") << "</td><td>" << run.result.defects.size() << "</td><td>"
         << (run.truth ? std::to_string(run.truth->size()) : "") << "</td><td>";
    if (run.evaluation) {
      const LensEvaluation& e = *run.evaluation;
      page << e.defects_found << "/" << e.defects_total << " found"
           << (e.false_reject ? ", <span class=\"ko\">false reject</span>" : "")
           << (e.false_accept ? ", <span class=\"ko\">false accept</span>" : "");
    }
    page << "</td><td style=\"text-align:left\">";
    for (const LensViolation& v : run.result.decision.violations) page << EscapeHtml(v.reason) << "<br>";
    page << "</td></tr>";
  }
  page << "</table><h2>Aspect images (figures 16-17)</h2>";
  for (const LensRun& run : runs) {
    if (run.result.defects.empty()) continue;
    page << "<h3>" << EscapeHtml(run.name) << "</h3>";
    for (const LensPoseResult& pose : run.result.poses) {
      if (pose.defects.empty()) continue;
      std::vector<const FoundLensDefect*> stripes, uniform;
      for (const FoundLensDefect& d : pose.defects) {
        (d.lighting == LensLighting::kStripes ? stripes : uniform).push_back(&d);
      }
      if (!pose.aspect.empty() && !stripes.empty()) {
        cv::Mat half;
        cv::resize(LabelledImage(pose.aspect, stripes), half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
        page << "<p>pose " << pose.pose << ", aspect image (stripes)</p><img src=\"" << PngDataUri(half) << "\">";
      }
      for (const FoundLensDefect& d : pose.defects) {
        page << "<img title=\"pose " << d.pose << ", " << ToString(d.lighting) << ", " << ToString(d.measured.zone)
             << ", " << ToString(d.measured.kind) << ", " << Fixed(d.measured.major_axis_mm, 2) << " mm, "
             << Fixed(d.measured.area_mm2, 2) << " mm2: " << (d.within_limits ? "OK" : "KO") << "\" src=\""
             << PngDataUri(CropWithOutline(d)) << "\">";
      }
    }
  }
  page << "</body></html>\n";
  return page.str();
}

void WriteLensReport(const std::filesystem::path& path, const LensSetup* setup,
                     const std::vector<ViewPose>& poses, const LensGuideline& guideline,
                     const std::vector<LensRun>& runs, const std::string& title) {
  WriteFileAtomically(path, LensReportHtml(setup, poses, guideline, runs, title));
}

}  // namespace cadinspect
