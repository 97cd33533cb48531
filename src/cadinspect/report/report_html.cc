#include "cadinspect/report/report_html.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>

#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/report/overlay.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

constexpr const char* kStyle = R"(
body { font-family: sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
h2 { font-size: 1.15em; margin-top: 1.6em; }
p.summary { font-size: 1.1em; }
p.options, p.figures { color: #555; font-size: 0.9em; }
table.elements { border-collapse: collapse; }
table.elements th, table.elements td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
table.elements th { background: #f0f0f0; }
table.elements td.name { text-align: left; font-family: monospace; }
span.badge { display: inline-block; min-width: 7.5em; text-align: center; border-radius: 0.8em;
             padding: 0.1em 0.6em; color: #fff; font-weight: bold; }
span.badge.ok { background: #2e8b3d; }
span.badge.nok { background: #c62828; }
span.badge.uninspectable { background: #e0a000; }
td.view.ok { color: #2e8b3d; }
td.view.nok { color: #c62828; }
td.view.uninspectable { color: #999; }
figure { margin: 0.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ccc; }
span.legend { display: inline-block; width: 0.8em; height: 0.8em; margin: 0 0.3em 0 1em; vertical-align: middle; }
table.elements td.why { text-align: left; max-width: 28em; font-size: 0.85em; color: #444; }
section.closeups figure { display: inline-block; margin: 0.3em; vertical-align: top; }
section.closeups figcaption { font-size: 0.8em; color: #555; }
)";

std::string Format(const char* format, double value) {
  if (!std::isfinite(value)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

int Rank(Decision decision) {
  switch (decision) {
    case Decision::kNok: return 0;
    case Decision::kUninspectable: return 1;
    case Decision::kOk: return 2;
  }
  return 3;
}

std::string DatasetName(const AssemblyInspectionResult& result, const Dataset& dataset) {
  const std::filesystem::path root = dataset.root.lexically_normal();
  std::string name = root.filename().string();
  if (name.empty() || name == ".") name = root.parent_path().filename().string();
  if (name.empty() || name == ".") name = result.dataset;
  return name;
}

// The view image with the edgelets drawn, at most max_width wide. The image is scaled
// first and the edgelets drawn on it at scaled positions, so the dots stay crisp.
cv::Mat ViewFigure(const cv::Mat& grey, const std::vector<const ElementView*>& views, const ReportOptions& report) {
  const double scale = report.max_image_width_px > 0 && grey.cols > report.max_image_width_px
                           ? static_cast<double>(report.max_image_width_px) / grey.cols
                           : 1.0;
  if (scale == 1.0) return DrawEdgelets(grey, views, report.edgelet_radius_px);
  cv::Mat small;
  cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<ElementView> scaled;
  scaled.reserve(views.size());
  for (const ElementView* view : views) {
    ElementView copy;
    copy.states = view->states;
    copy.pixels.reserve(view->pixels.size());
    // Pixel centres are at integers: scale about the image corner (-0.5, -0.5).
    for (const Eigen::Vector2f& p : view->pixels)
      copy.pixels.emplace_back(static_cast<float>((p.x() + 0.5) * scale - 0.5),
                               static_cast<float>((p.y() + 0.5) * scale - 0.5));
    scaled.push_back(std::move(copy));
  }
  std::vector<const ElementView*> pointers;
  for (const ElementView& view : scaled) pointers.push_back(&view);
  return DrawEdgelets(small, pointers, report.edgelet_radius_px);
}

// A close-up of one element in one view: the crop around its projected nominal
// edgelets (states as in the view figures) and, where its pose was measured, its
// static edgelets at the measured placement in blue. Empty when it is not in view.
cv::Mat CloseUp(const cv::Mat& grey, const ElementView& view, const std::vector<Eigen::Vector2f>& measured,
                int size_px) {
  if (view.pixels.empty()) return {};
  Eigen::AlignedBox2f box;
  for (const auto& p : view.pixels) box.extend(p);
  for (const auto& p : measured) box.extend(p);
  const float margin = 12 + 0.15f * box.sizes().maxCoeff();
  const int x0 = std::clamp(static_cast<int>(box.min().x() - margin), 0, grey.cols - 1);
  const int y0 = std::clamp(static_cast<int>(box.min().y() - margin), 0, grey.rows - 1);
  const int x1 = std::clamp(static_cast<int>(box.max().x() + margin), x0 + 1, grey.cols);
  const int y1 = std::clamp(static_cast<int>(box.max().y() + margin), y0 + 1, grey.rows);
  const double scale = std::min(4.0, static_cast<double>(size_px) / std::max(x1 - x0, y1 - y0));
  cv::Mat crop;
  cv::resize(grey(cv::Rect(x0, y0, x1 - x0, y1 - y0)), crop, cv::Size(), scale, scale,
             scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  auto to_crop = [&](const Eigen::Vector2f& p) {
    return Eigen::Vector2f(static_cast<float>((p.x() - x0 + 0.5) * scale - 0.5),
                           static_cast<float>((p.y() - y0 + 0.5) * scale - 0.5));
  };
  ElementView local;
  local.states = view.states;
  for (const auto& p : view.pixels) local.pixels.push_back(to_crop(p));
  cv::Mat figure = DrawEdgelets(crop, {&local}, 1);
  for (const auto& p : measured) {
    const Eigen::Vector2f q = to_crop(p);
    cv::circle(figure, cv::Point(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y()))), 1,
               cv::Scalar(230, 140, 20), cv::FILLED, cv::LINE_8);
  }
  return figure;
}

// The element's static edgelets at its measured placement, projected into a view.
std::vector<Eigen::Vector2f> MeasuredOutline(const Part& part, const EdgeletModel& model, const Rigid3& world_from_part,
                                             const Camera& camera, const Rigid3& cam_from_world) {
  std::vector<Eigen::Vector2f> pixels;
  FilterOptions filter;
  const std::size_t n = model.static_edgelets.size(), stride = std::max<std::size_t>(1, n / 800);
  std::vector<Edgelet> thinned;
  for (std::size_t i = 0; i < n; i += stride) thinned.push_back(model.static_edgelets[i]);
  for (const ProjectedEdgelet& e : ProjectEdgelets(thinned, world_from_part, camera, cam_from_world, filter))
    if (e.in_image) pixels.push_back(e.pixel.cast<float>());
  (void)part;
  return pixels;
}

std::string OffsetText(const ElementResult& element) {
  if (!element.pose.measured || element.reason == "missing") return "–";  // a fit on nothing measures nothing
  return Format("%.1f", element.pose.offset_mm) + " mm, " + Format("%.1f", element.pose.offset_deg) + "&deg; (&plusmn; " +
         Format("%.1f", element.pose.sigma_mm) + " mm, " + Format("%.1f", element.pose.sigma_deg) + "&deg;)";
}

}  // namespace

void ReportOptions::Check() const {
  if (max_image_width_px < 0) throw InputError("<options>", "max_image_width_px", "expected >= 0 (0: full size)");
  if (closeup_px < 32 || closeup_px > 2000) throw InputError("<options>", "closeup_px", "expected 32 to 2000 px");
  if (edgelet_radius_px < 0 || edgelet_radius_px > 10)
    throw InputError("<options>", "edgelet_radius_px", "expected 0 to 10 px");
}

const char* AssemblyReportStyle() { return kStyle; }

std::string Fixed(double value, int digits) {
  char text[400];
  std::snprintf(text, sizeof text, "%.*f", digits, value);
  return text;
}

std::string EscapeHtml(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Base64Encode(std::string_view bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16 | static_cast<unsigned char>(bytes[i + 1]) << 8 |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += kAlphabet[v >> 6 & 63];
    out += kAlphabet[v & 63];
  }
  const std::size_t rest = bytes.size() - i;
  if (rest > 0) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (rest == 2) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += rest == 2 ? kAlphabet[v >> 6 & 63] : '=';
    out += '=';
  }
  return out;
}

std::string AssemblyReportHtml(const AssemblyInspectionResult& result, const Dataset& dataset,
                               const AssemblyInspectionOptions& options, const ReportOptions& report) {
  report.Check();
  const std::string name = DatasetName(result, dataset);
  const bool paper = options.decision == DecisionRule::kPaper;
  std::string title = "cadinspect report: " + (result.dataset.empty() ? name : result.dataset);
  if (!report.timestamp.empty()) title += ", " + report.timestamp;

  // View ids in dataset order, then any the result has that the dataset lacks.
  std::vector<std::string> view_ids;
  for (const View& view : dataset.views.views) view_ids.push_back(view.id);
  for (const ElementResult& element : result.elements)
    for (const ElementView& view : element.views)
      if (std::find(view_ids.begin(), view_ids.end(), view.view) == view_ids.end()) view_ids.push_back(view.view);

  int ok = 0, nok = 0, uninspectable = 0;
  for (const ElementResult& element : result.elements) {
    ok += element.decision == Decision::kOk;
    nok += element.decision == Decision::kNok;
    uninspectable += element.decision == Decision::kUninspectable;
  }
  std::vector<const ElementResult*> order;
  for (const ElementResult& element : result.elements) order.push_back(&element);
  std::stable_sort(order.begin(), order.end(), [](const ElementResult* a, const ElementResult* b) {
    return Rank(a->decision) < Rank(b->decision);
  });

  std::string html;
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + EscapeHtml(title) +
          "</title>\n<style>" + kStyle + "</style>\n</head>\n<body>\n";
  html += "<h1>" + EscapeHtml(title) + "</h1>\n";
  html += "<p class=\"summary\">" + std::to_string(result.elements.size()) + " elements: <b>" + std::to_string(ok) +
          " ok</b>, <b>" + std::to_string(nok) + " nok</b>, <b>" + std::to_string(uninspectable) +
          " uninspectable</b> (dataset " + EscapeHtml(name) + ", " + std::to_string(view_ids.size()) +
          " views)</p>\n";
  if (paper)
    html += "<p class=\"options\">Decision rule: the paper's. ok needs matched ratio &ge; " +
            Format("%.2f", options.matched_th) + " and similarity &ge; " + Format("%.2f", options.similarity_th) +
            "; a view inspects an element with at least " + std::to_string(options.min_considered) +
            " considered edgelets.</p>\n";
  else
    html += "<p class=\"options\">Decision rule: a contrario. ok needs support beyond chance (log10 NFA &lt; " +
            Format("%.1f", options.log10_nfa) + ") of at least " + Format("%.0f", 100 * options.min_support_share) +
            " % of the outline at a pose within tolerance, no better placement beyond it, and no hidden context edge "
            "seen; a view inspects an element with at least " + std::to_string(options.min_considered) +
            " edgelets.</p>\n";

  // The table of elements, non-conforming first. Under the paper's rule one column per
  // view; under the a contrario rule the reason and the measured offset instead (the
  // per-view figures are in the close-ups and result.json), so that it fits a laptop.
  html += "<table class=\"elements\">\n<thead><tr><th>element</th><th>decision</th>";
  if (paper) {
    html += "<th>matched ratio</th><th>similarity</th><th>inspectable views</th>";
    for (const std::string& id : view_ids) html += "<th>" + EscapeHtml(id) + "<br>matched/considered</th>";
  } else {
    html += "<th>reason</th><th>measured offset</th><th>outline supported</th><th>inspectable views</th>";
  }
  html += "</tr></thead>\n<tbody>\n";
  for (const ElementResult* element : order) {
    const std::string decision = ToString(element->decision);
    html += "<tr class=\"element\"><td class=\"name\">" + EscapeHtml(element->name) +
            "</td><td><span class=\"badge " + decision + "\">" + decision + "</span></td>";
    if (!paper) {
      html += "<td class=\"why\" title=\"" + EscapeHtml(element->explanation) + "\">" + EscapeHtml(element->reason) +
              "</td><td>" + OffsetText(*element) + "</td><td>" + Format("%.0f", 100 * element->support_share) +
              " %</td><td>" + std::to_string(element->inspectable_views) + "</td></tr>\n";
      continue;
    }
    html += "<td>" + Format("%.3f", element->matched_ratio) + "</td><td>" + Format("%.3f", element->similarity) +
            "</td><td>" + std::to_string(element->inspectable_views) + "</td>";
    for (const std::string& id : view_ids) {
      const auto it = std::find_if(element->views.begin(), element->views.end(),
                                   [&](const ElementView& v) { return v.view == id; });
      if (it == element->views.end()) {
        html += "<td class=\"view\">–</td>";
        continue;
      }
      const std::string view_decision = ToString(it->decision);
      html += "<td class=\"view " + view_decision + "\" title=\"" + view_decision + ", ratio " +
              Format("%.3f", it->matched_ratio) + ", similarity " + Format("%.3f", it->similarity) + "\">" +
              std::to_string(it->matched) + "/" + std::to_string(it->considered) + "</td>";
    }
    html += "</tr>\n";
  }
  html += "</tbody>\n</table>\n";

  // Close-ups of the non-conforming elements: per view, the nominal outline and, where
  // measured, the measured pose's outline in blue.
  if (report.images && !paper) {
    std::map<std::string, const ViewInspection*> refined;
    for (const ViewInspection& view : result.views) refined[view.id] = &view;
    for (const ElementResult* element : order) {
      if (element->decision == Decision::kOk) continue;
      const Part& part = dataset.assembly.parts[static_cast<std::size_t>(element->part)];
      html += "<section class=\"closeups\">\n<h2>" + EscapeHtml(element->name) + ": " + ToString(element->decision) +
              (element->reason.empty() ? "" : " (" + EscapeHtml(element->reason) + ")") + "</h2>\n<p class=\"figures\">" +
              EscapeHtml(element->explanation) + "</p>\n";
      std::unique_ptr<EdgeletModel> model;
      if (element->pose.measured) model = std::make_unique<EdgeletModel>(ComputeEdgeletModel(*part.mesh, options.edgelets));
      for (const View& view : dataset.views.views) {
        const auto it = std::find_if(element->views.begin(), element->views.end(),
                                     [&](const ElementView& v) { return v.view == view.id; });
        if (it == element->views.end()) continue;
        const auto r = refined.find(view.id);
        const Rigid3 cam_from_world = r != refined.end() ? r->second->refinement.cam_from_world : view.cam_from_world;
        std::vector<Eigen::Vector2f> measured;
        if (model)
          measured = MeasuredOutline(part, *model, element->pose.world_from_part, dataset.views.CameraOf(view),
                                     cam_from_world);
        const cv::Mat figure = CloseUp(dataset.LoadImage(view), *it, measured, report.closeup_px);
        if (figure.empty()) continue;
        html += "<figure><img alt=\"close-up of " + EscapeHtml(element->name) + " in view " + EscapeHtml(view.id) +
                "\" width=\"" + std::to_string(figure.cols) + "\" height=\"" + std::to_string(figure.rows) +
                "\" src=\"" + PngDataUri(figure) + "\"><figcaption>" + EscapeHtml(view.id) + ": " +
                std::to_string(it->support.supported) + " of " + std::to_string(it->support.tested) +
                " supported</figcaption></figure>\n";
      }
      html += "<p class=\"figures\">Nominal outline:<span class=\"legend\" style=\"background:#3cc83c\"></span>"
              "supported<span class=\"legend\" style=\"background:#e62828\"></span>not supported"
              "<span class=\"legend\" style=\"background:#969696\"></span>hidden or parasitic"
              "<span class=\"legend\" style=\"background:#148ce6\"></span>at the measured pose</p>\n</section>\n";
    }
  }

  // Per view: the image with every element's edgelets, and the pose-refinement figures.
  html += "<h2>Views</h2>\n<p class=\"figures\">Edgelets:<span class=\"legend\" style=\"background:#3cc83c\"></span>"
          "matched<span class=\"legend\" style=\"background:#e62828\"></span>considered, not matched"
          "<span class=\"legend\" style=\"background:#969696\"></span>not considered (hidden or parasitic)</p>\n";
  std::map<std::string, const ViewInspection*> inspections;
  for (const ViewInspection& view : result.views) inspections[view.id] = &view;
  for (const View& view : dataset.views.views) {
    html += "<section class=\"view\">\n<h2>View " + EscapeHtml(view.id) + "</h2>\n";
    if (const auto it = inspections.find(view.id); it != inspections.end()) {
      const PoseRefinementResult& r = it->second->refinement;
      html += "<p class=\"figures\">pose " + std::string(r.refined ? "refined" : "not refined") + " (" +
              EscapeHtml(r.stop_reason) + ") on " + std::to_string(r.edgelets) + " edgelets" +
              (r.used_all_parts ? " of all parts" : " of the context") + ", " + std::to_string(r.inliers) +
              " inliers, " + std::to_string(r.iterations) + " iterations; median edge distance " +
              Format("%.2f", r.initial_median_px) + " px before, " + Format("%.2f", r.final_median_px) +
              " px after; inspected in " + Format("%.1f", it->second->seconds * 1000.0) + " ms</p>\n";
    }
    if (report.images) {
      std::vector<const ElementView*> views;
      for (const ElementResult& element : result.elements)
        for (const ElementView& v : element.views)
          if (v.view == view.id) views.push_back(&v);
      const cv::Mat figure = ViewFigure(dataset.LoadImage(view), views, report);
      html += "<figure><img class=\"view\" alt=\"view " + EscapeHtml(view.id) + " with edgelets\" width=\"" +
              std::to_string(figure.cols) + "\" height=\"" + std::to_string(figure.rows) + "\" src=\"" +
              PngDataUri(figure) + "\"></figure>\n";
    }
    html += "</section>\n";
  }
  html += "</body>\n</html>\n";
  return html;
}

void WriteAssemblyReport(const std::filesystem::path& path, const AssemblyInspectionResult& result,
                         const Dataset& dataset, const AssemblyInspectionOptions& options,
                         const ReportOptions& report) {
  WriteFileAtomically(path, AssemblyReportHtml(result, dataset, options, report));
}

std::string PngDataUri(const cv::Mat& image) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png, {cv::IMWRITE_PNG_COMPRESSION, 6}))
    throw RuntimeError("report: cannot encode an image as PNG");
  return "data:image/png;base64," +
         Base64Encode(std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

}  // namespace cadinspect
