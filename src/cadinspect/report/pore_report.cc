#include "cadinspect/report/pore_report.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <sstream>

#include "cadinspect/report/report_html.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

Json ScoreJson(const PoreScore& s) {
  return {{"tp", s.tp}, {"fp", s.fp}, {"fn", s.fn}, {"precision", s.precision}, {"recall", s.recall}};
}

}  // namespace

Json PoreResultToJson(const RoboCamResult& r, const MeshScreenModel& nominal, const std::optional<std::set<int>>& truth) {
  Json pores = Json::array();
  for (const PoreDecision& p : r.pores) {
    Json j = {{"id", p.id},
              {"screen", nominal.assembly.parts[static_cast<std::size_t>(nominal.pores[static_cast<std::size_t>(p.id)].screen)].name},
              {"position", {p.position_in_world.x(), p.position_in_world.y(), p.position_in_world.z()}},
              {"inspected", p.inspected},
              {"clogged", p.inspected ? Json(p.clogged) : Json(nullptr)},
              {"observations", p.observations},
              {"clogged_votes", p.clogged_votes},
              {"measured_area_mm2", std::isfinite(p.measured_area_mm2) ? Json(p.measured_area_mm2) : Json(nullptr)}};
    pores.push_back(j);
  }
  Json summary = {{"loop", ToString(r.loop)},
                  {"pores", r.pores.size()},
                  {"coverage", r.coverage},
                  {"pore_coverage", r.pore_coverage},
                  {"iterations", r.iterations},
                  {"captures", r.captures},
                  {"seconds", r.seconds}};
  int decided_clogged = 0;
  for (const PoreDecision& p : r.pores) decided_clogged += p.inspected && p.clogged;
  summary["clogged"] = decided_clogged;
  if (truth) {
    const PoreScore s = ScoreAgainstTruth(r.pores, *truth);
    summary["recall"] = s.recall;
    summary["precision"] = s.precision;
    summary["true_clogged"] = truth->size();
    summary["by_id"] = ScoreJson(s);
    summary["by_distance"] = ScoreJson(ScoreAggregation(r.by_distance, *truth));
    summary["union"] = ScoreJson(ScoreAggregation(r.union_all, *truth));
    Json curve = Json::array();
    for (std::size_t k = 0; k < r.sweep_thresholds.size() && k < r.sweep_by_id.size(); ++k) {
      const PoreScore sk = ScoreAggregation(r.sweep_by_id[k], *truth);
      curve.push_back({{"threshold", r.sweep_thresholds[k]}, {"precision", sk.precision}, {"recall", sk.recall}});
    }
    summary["precision_recall"] = curve;
  } else {
    summary["recall"] = nullptr;
    summary["precision"] = nullptr;
  }
  // Figure 12: how far the inspected images were from their planned poses, and how
  // much of each planned window they covered.
  double overlap_sum = 0, distance_sum = 0;
  int overlap_n = 0, distance_n = 0;
  for (const CoveragePlan& plan : r.screens)
    for (const CoveragePose& pose : plan.poses) {
      overlap_sum += pose.window_overlap;
      ++overlap_n;
    }
  for (const RoboCamImage& im : r.images)
    if (im.pnp_ok) {
      distance_sum += PlannedToEstimatedMm(im);
      ++distance_n;
    }
  summary["mean_window_overlap"] = overlap_n ? Json(overlap_sum / overlap_n) : Json(nullptr);
  summary["mean_planned_to_estimated_mm"] = distance_n ? Json(distance_sum / distance_n) : Json(nullptr);
  Json screens = Json::array();
  for (std::size_t s = 0; s < r.screens.size(); ++s) {
    std::vector<double> overlap;
    for (const CoveragePose& pose : r.screens[s].poses) overlap.push_back(pose.window_overlap);
    screens.push_back({{"name", nominal.assembly.parts[s].name},
                       {"poses", r.screens[s].poses.size()},
                       {"coverage_after_each", r.screens[s].coverage},
                       {"window_overlap_each", overlap},
                       {"final_coverage", r.screens[s].final_coverage},
                       {"stop", ToString(r.screens[s].stop)}});
  }
  Json images = Json::array();
  for (const RoboCamImage& im : r.images)
    images.push_back({{"screen", nominal.assembly.parts[static_cast<std::size_t>(im.screen)].name},
                      {"iteration", im.iteration},
                      {"pnp_ok", im.pnp_ok},
                      {"pnp", im.pnp_message},
                      {"rectification_mm", im.rectification_mm},
                      {"planned_to_estimated_mm", im.pnp_ok ? Json(PlannedToEstimatedMm(im)) : Json(nullptr)},
                      {"mask_error", im.mask_error},
                      {"rectangle", {im.rectangle.x, im.rectangle.y, im.rectangle.width, im.rectangle.height}},
                      {"reference_pores", im.reference_pores},
                      {"captured_pores", im.captured_pores},
                      {"clogged", im.clogged},
                      {"gate_px", im.gate_px}});
  return {{"format", kPoresResultFormat}, {"summary", summary}, {"screens", screens}, {"images", images}, {"pores", pores}};
}

cv::Mat DrawPoreMap(const RoboCamResult& r, const MeshScreenModel& nominal, const std::optional<std::set<int>>& truth,
                    int size_px) {
  Eigen::AlignedBox2d box;
  for (const Pore& p : nominal.pores) box.extend(p.centre_in_world.head<2>());
  cv::Mat map(size_px, size_px, CV_8UC3, cv::Scalar(255, 255, 255));
  if (box.isEmpty()) return map;
  const double scale = 0.94 * size_px / std::max(box.sizes().x(), box.sizes().y());
  const Eigen::Vector2d centre = box.center();
  for (const PoreDecision& p : r.pores) {
    const Eigen::Vector2d q = (p.position_in_world.head<2>() - centre) * scale;
    const cv::Point at(static_cast<int>(std::lround(0.5 * size_px + q.x())), static_cast<int>(std::lround(0.5 * size_px - q.y())));
    const bool clogged = truth && truth->count(p.id) > 0;
    cv::Scalar colour(200, 200, 200);                                     // open, right
    if (!p.inspected) colour = cv::Scalar(40, 40, 40);                    // not inspected
    else if (p.clogged && (!truth || clogged)) colour = cv::Scalar(40, 170, 40);  // found
    else if (p.clogged) colour = cv::Scalar(30, 30, 220);                 // false alarm
    else if (clogged) colour = cv::Scalar(0, 140, 255);                   // missed
    const int radius = (p.inspected && (p.clogged || clogged)) ? 3 : 1;
    cv::circle(map, at, radius, colour, cv::FILLED, cv::LINE_AA);
  }
  return map;
}

void WritePoreReport(const std::filesystem::path& html, const RoboCamResult& r, const MeshScreenModel& nominal,
                     const std::optional<std::set<int>>& truth, const std::string& title) {
  std::ostringstream page;
  page << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>" << EscapeHtml(title) << "</title><style>"
       << "body{font-family:sans-serif;margin:1.5em;color:#222}table{border-collapse:collapse}"
       << "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}"
       << ".dot{display:inline-block;width:10px;height:10px;border-radius:5px;margin:0 4px}</style></head><body>";
  page << "<h1>" << EscapeHtml(title) << "</h1>";
  int clogged = 0;
  for (const PoreDecision& p : r.pores) clogged += p.inspected && p.clogged;
  page << "<p class=\"summary\">Loop <b>" << ToString(r.loop) << "</b>: " << r.pores.size() << " pores on "
       << nominal.assembly.parts.size() << " screen(s), " << r.iterations << " poses, " << r.captures
       << " images; coverage " << Fixed(r.coverage, 4) << " of the screens' surface, " << Fixed(r.pore_coverage, 4)
       << " of the pores; " << clogged << " pores called clogged.</p>";
  if (truth) {
    page << "<h2>Precision and recall</h2><table><tr><th>joining</th><th>TP</th><th>FP</th><th>FN</th><th>precision</th>"
            "<th>recall</th></tr>";
    const std::pair<const char*, PoreScore> rows[] = {
        {"by CAD pore id, majority vote", ScoreAgainstTruth(r.pores, *truth)},
        {"by distance (the paper)", ScoreAggregation(r.by_distance, *truth)},
        {"Union (repeats kept)", ScoreAggregation(r.union_all, *truth)}};
    for (const auto& [name, s] : rows)
      page << "<tr><td style=\"text-align:left\">" << name << "</td><td>" << s.tp << "</td><td>" << s.fp << "</td><td>"
           << s.fn << "</td><td>" << Fixed(s.precision, 4) << "</td><td>" << Fixed(s.recall, 4) << "</td></tr>";
    page << "</table><p>" << truth->size() << " pores were clogged in the simulated print.</p>";
    // The precision-recall sweep over the capture's threshold (the paper's figure 17).
    if (!r.sweep_thresholds.empty() && r.sweep_by_id.size() == r.sweep_thresholds.size()) {
      const int w = 420, h = 320, left = 50, bottom = 40;
      cv::Mat plot(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
      const auto at = [&](double recall, double precision) {
        return cv::Point(left + static_cast<int>(std::lround(recall * (w - left - 20))),
                         h - bottom - static_cast<int>(std::lround(precision * (h - bottom - 20))));
      };
      cv::rectangle(plot, at(0, 0), at(1, 1), cv::Scalar(160, 160, 160));
      cv::putText(plot, "recall", cv::Point(w / 2 - 20, h - 8), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(60, 60, 60));
      cv::putText(plot, "precision", cv::Point(2, 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(60, 60, 60));
      cv::putText(plot, "0", at(0, 0) + cv::Point(-12, 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60));
      cv::putText(plot, "1", at(1, 0) + cv::Point(-4, 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60));
      cv::putText(plot, "1", at(0, 1) + cv::Point(-14, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(60, 60, 60));
      page << "<h3>Precision and recall over the capture's threshold</h3><table><tr><th>threshold</th><th>precision</th>"
              "<th>recall</th></tr>";
      for (std::size_t k = 0; k < r.sweep_thresholds.size(); ++k) {
        const PoreScore sk = ScoreAggregation(r.sweep_by_id[k], *truth);
        cv::circle(plot, at(sk.recall, sk.precision), 4, cv::Scalar(200, 90, 20), cv::FILLED, cv::LINE_AA);
        page << "<tr><td>" << Fixed(r.sweep_thresholds[k], 2) << "</td><td>" << Fixed(sk.precision, 4) << "</td><td>"
             << Fixed(sk.recall, 4) << "</td></tr>";
      }
      page << "</table><img alt=\"precision-recall\" width=\"" << w << "\" height=\"" << h << "\" src=\""
           << PngDataUri(plot) << "\">";
    }
  }
  page << "<h2>Coverage after each iteration</h2><p>The overlap is the share of the planned window w<sub>k</sub> the "
          "image inspected (the paper's figure 12(b)); physical rectification raises it.</p><table><tr><th>screen</th>"
          "<th>poses</th><th>coverage after each pose</th><th>overlap with its window</th><th>stop</th></tr>";
  for (std::size_t s = 0; s < r.screens.size(); ++s) {
    page << "<tr><td style=\"text-align:left\">" << EscapeHtml(nominal.assembly.parts[s].name) << "</td><td>"
         << r.screens[s].poses.size() << "</td><td style=\"text-align:left\">";
    for (double c : r.screens[s].coverage) page << Fixed(c, 3) << " ";
    page << "</td><td style=\"text-align:left\">";
    for (const CoveragePose& pose : r.screens[s].poses) page << Fixed(pose.window_overlap, 2) << " ";
    page << "</td><td>" << ToString(r.screens[s].stop) << "</td></tr>";
  }
  page << "</table>";
  page << "<h2>Detections on the screens (seen from above)</h2><p>"
       << "<span class=\"dot\" style=\"background:#28aa28\"></span>clogged, found "
       << "<span class=\"dot\" style=\"background:#dc1e1e\"></span>called clogged, open "
       << "<span class=\"dot\" style=\"background:#ff8c00\"></span>clogged, missed "
       << "<span class=\"dot\" style=\"background:#c8c8c8\"></span>open "
       << "<span class=\"dot\" style=\"background:#282828\"></span>not inspected</p>";
  const cv::Mat map = DrawPoreMap(r, nominal, truth);
  page << "<img alt=\"pore map\" width=\"" << map.cols << "\" height=\"" << map.rows << "\" src=\"" << PngDataUri(map)
       << "\">";
  page << "<h2>Images</h2><table><tr><th>screen</th><th>iteration</th><th>PnP</th><th>rectified by (mm)</th>"
          "<th>planned to estimated (mm)</th><th>mask error</th>"
          "<th>rectangle</th><th>reference pores</th><th>captured pores</th><th>clogged</th></tr>";
  for (const RoboCamImage& im : r.images)
    page << "<tr><td style=\"text-align:left\">" << EscapeHtml(nominal.assembly.parts[static_cast<std::size_t>(im.screen)].name)
         << "</td><td>" << im.iteration << "</td><td style=\"text-align:left\">" << (im.pnp_ok ? "ok: " : "failed: ")
         << EscapeHtml(im.pnp_message) << "</td><td>" << Fixed(im.rectification_mm, 2) << "</td><td>"
         << (im.pnp_ok ? Fixed(PlannedToEstimatedMm(im), 2) : std::string("–")) << "</td><td>" << Fixed(im.mask_error, 4) << "</td><td>"
         << im.rectangle.width << "×" << im.rectangle.height << "</td><td>" << im.reference_pores << "</td><td>"
         << im.captured_pores << "</td><td>" << im.clogged << "</td></tr>";
  page << "</table><h2>Timings</h2><table><tr><th>stage</th><th>seconds</th></tr>";
  for (const auto& [stage, seconds] : r.seconds)
    page << "<tr><td style=\"text-align:left\">" << stage << "</td><td>" << Fixed(seconds, 3) << "</td></tr>";
  page << "</table></body></html>\n";
  WriteFileAtomically(html, page.str());
}

}  // namespace cadinspect
