#include "cadinspect/report/report_html.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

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

}  // namespace

void ReportOptions::Check() const {
  if (max_image_width_px < 0) throw InputError("<options>", "max_image_width_px", "expected >= 0 (0: full size)");
  if (edgelet_radius_px < 0 || edgelet_radius_px > 10)
    throw InputError("<options>", "edgelet_radius_px", "expected 0 to 10 px");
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
  std::string title = "cadinspect report: " + name;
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
          " uninspectable</b> (assembly " + EscapeHtml(result.dataset) + ", " + std::to_string(view_ids.size()) +
          " views)</p>\n";
  html += "<p class=\"options\">ok needs matched ratio &ge; " + Format("%.2f", options.matched_th) +
          " and similarity &ge; " + Format("%.2f", options.similarity_th) + "; a view inspects an element with at least " +
          std::to_string(options.min_considered) + " considered edgelets.</p>\n";

  // The table of elements, non-conforming first.
  html += "<table class=\"elements\">\n<thead><tr><th>element</th><th>decision</th><th>matched ratio</th>"
          "<th>similarity</th><th>inspectable views</th>";
  for (const std::string& id : view_ids) html += "<th>" + EscapeHtml(id) + "<br>matched/considered</th>";
  html += "</tr></thead>\n<tbody>\n";
  for (const ElementResult* element : order) {
    const std::string decision = ToString(element->decision);
    html += "<tr class=\"element\"><td class=\"name\">" + EscapeHtml(element->name) +
            "</td><td><span class=\"badge " + decision + "\">" + decision + "</span></td><td>" +
            Format("%.3f", element->matched_ratio) + "</td><td>" + Format("%.3f", element->similarity) + "</td><td>" +
            std::to_string(element->inspectable_views) + "</td>";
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
      html += "<figure><img alt=\"view " + EscapeHtml(view.id) + " with edgelets\" width=\"" +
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
