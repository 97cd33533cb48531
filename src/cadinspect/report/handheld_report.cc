#include "cadinspect/report/handheld_report.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "cadinspect/report/report_html.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

const cv::Scalar kOk(60, 200, 60), kNok(40, 40, 230), kUndecided(170, 170, 170), kContext(230, 160, 40);

cv::Scalar StateColour(Decision decision) {
  return decision == Decision::kOk ? kOk : decision == Decision::kNok ? kNok : kUndecided;
}

void Label(cv::Mat* image, const std::string& text, cv::Point at, double scale, const cv::Scalar& colour) {
  const int thickness = std::max(1, static_cast<int>(std::lround(scale * 1.5)));
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5 * scale, cv::Scalar(0, 0, 0), thickness + 2, cv::LINE_AA);
  cv::putText(*image, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.5 * scale, colour, thickness, cv::LINE_AA);
}

// Beyond the assembly report's style (AssemblyReportStyle): the frames column, frames
// side by side, the video.
constexpr const char* kHandheldStyle = R"(
table.elements td.frames { text-align: left; font-size: 0.85em; max-width: 18em; }
section.frames figure { display: inline-block; margin: 0.3em; vertical-align: top; }
section.frames figcaption { font-size: 0.8em; color: #555; }
video { max-width: 100%; border: 1px solid #ccc; }
p.video-status { font-size: 0.85em; color: #555; }
)";

// Tracking quality over the frames: a polyline, lost frames as red ticks, inspected
// frames as blue dots.
std::string QualityPlot(const HandheldResult& result) {
  const int width = 800, height = 180, left = 40, bottom = 24, top = 10;
  const int n = static_cast<int>(result.frames.size());
  const double first = n > 0 ? result.frames.front().index : 0, last = n > 0 ? result.frames.back().index : 1;
  const double span = std::max(1.0, last - first);
  auto x = [&](double index) { return left + (width - left - 10) * (index - first) / span; };
  auto y = [&](double quality) { return top + (height - top - bottom) * (1 - std::clamp(quality, 0.0, 1.0)); };
  std::ostringstream svg;
  svg << "<svg class=\"quality\" xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" viewBox=\"0 0 " << width << " " << height << "\">";
  svg << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << width - left - 10 << "\" height=\""
      << height - top - bottom << "\" fill=\"#fafafa\" stroke=\"#ccc\"/>";
  for (double q : {0.0, 0.5, 1.0})
    svg << "<text x=\"4\" y=\"" << y(q) + 4 << "\" font-size=\"11\">" << Fixed(q, 1) << "</text>";
  svg << "<text x=\"" << left << "\" y=\"" << height - 6 << "\" font-size=\"11\">frame " << static_cast<int>(first)
      << "</text><text x=\"" << width - 80 << "\" y=\"" << height - 6 << "\" font-size=\"11\">frame "
      << static_cast<int>(last) << "</text>";
  for (const TrackedFrame& f : result.frames)
    if (f.state == TrackState::kLost)
      svg << "<line class=\"lost\" x1=\"" << x(f.index) << "\" y1=\"" << top << "\" x2=\"" << x(f.index) << "\" y2=\""
          << height - bottom << "\" stroke=\"#e57373\" stroke-width=\"2\"/>";
  svg << "<polyline fill=\"none\" stroke=\"#1565c0\" stroke-width=\"1.5\" points=\"";
  for (const TrackedFrame& f : result.frames) svg << Fixed(x(f.index), 1) << "," << Fixed(y(f.quality), 1) << " ";
  svg << "\"/>";
  for (std::size_t k = 0; k < result.inspected_frames.size(); ++k) {
    const int index = result.inspected_frames[k];
    for (const TrackedFrame& f : result.frames)
      if (f.index == index)
        svg << "<circle class=\"inspected\" cx=\"" << Fixed(x(f.index), 1) << "\" cy=\"" << Fixed(y(f.quality), 1)
            << "\" r=\"3\" fill=\"#2e8b3d\"/>";
  }
  svg << "</svg>";
  return svg.str();
}

}  // namespace

cv::Mat DrawHandheldFrame(const cv::Mat& grey, const Assembly& assembly, const std::vector<OutlinePoint>& outline,
                          const FrameUpdate& update, int stride) {
  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  const double scale = std::max(1.0, colour.cols / 640.0);
  std::vector<cv::Scalar> part_colour(assembly.parts.size(), kContext);
  for (const ElementLive& e : update.elements)
    if (e.part >= 0 && static_cast<std::size_t>(e.part) < part_colour.size())
      part_colour[static_cast<std::size_t>(e.part)] = StateColour(e.decision);
  const int thickness = std::max(1, static_cast<int>(std::lround(scale)));
  if (update.frame.state == TrackState::kTracked) {
    const double half = std::max(1.5 * scale, 1.1 * stride);  // each edgelet as a short stroke along its edge
    for (const OutlinePoint& p : outline) {
      if (p.part < 0 || static_cast<std::size_t>(p.part) >= part_colour.size()) continue;
      const cv::Point2d along(-p.normal.y() * half, p.normal.x() * half);
      const cv::Point2d c(p.pixel.x(), p.pixel.y());
      cv::line(colour, c - along, c + along, part_colour[static_cast<std::size_t>(p.part)], thickness, cv::LINE_AA);
    }
  }
  const int line = static_cast<int>(20 * scale);
  const TrackedFrame& f = update.frame;
  Label(&colour,
        "frame " + std::to_string(f.index) + "  " + ToString(f.state) + "  quality " + Fixed(f.quality, 2) +
            (update.inspected ? "  inspected" : ""),
        {static_cast<int>(8 * scale), line}, scale, f.state == TrackState::kTracked ? cv::Scalar(255, 255, 255) : kNok);
  int row = 2;
  for (const ElementLive& e : update.elements)
    Label(&colour, e.name + ": " + LiveStateName(e.decision), {static_cast<int>(8 * scale), row++ * line}, scale * 0.8,
          StateColour(e.decision));
  if (!update.guidance.empty() && f.state == TrackState::kTracked) {
    const Guidance& g = update.guidance.front();
    const cv::Point2d centre(colour.cols / 2.0, colour.rows / 2.0);
    const Eigen::Vector2d sideways(g.move_mm.x(), g.move_mm.y());
    const std::string name = assembly.parts[static_cast<std::size_t>(g.element)].name;
    std::string text = "to " + g.viewpoint + " for " + name + ": " + Fixed(g.distance_mm, 0) + " mm, turn " +
                       Fixed(g.angle_deg, 0) + " deg";
    if (sideways.norm() > 0.2 * g.distance_mm && sideways.norm() > 1.0) {
      const Eigen::Vector2d d = sideways.normalized() * (0.15 * std::min(colour.cols, colour.rows));
      cv::arrowedLine(colour, centre, centre + cv::Point2d(d.x(), d.y()), cv::Scalar(0, 215, 255), 3 * thickness,
                      cv::LINE_AA, 0, 0.25);
    } else if (g.distance_mm > 1.0) {
      text += g.move_mm.z() > 0 ? " (closer)" : " (back)";
    }
    Label(&colour, text, {static_cast<int>(8 * scale), colour.rows - static_cast<int>(10 * scale)}, scale * 0.8,
          cv::Scalar(0, 215, 255));
  }
  return colour;
}

std::string HandheldReportHtml(const HandheldReportInput& input) {
  CADINSPECT_CHECK(input.result != nullptr) << "a result";
  const HandheldResult& r = *input.result;
  int lost = 0;
  for (const TrackedFrame& f : r.frames) lost += f.state == TrackState::kLost;
  int ok = 0, nok = 0, other = 0;
  for (const ElementResult& e : r.inspection.elements)
    (e.decision == Decision::kOk ? ok : e.decision == Decision::kNok ? nok : other)++;
  std::string title = "Hand-held inspection of " + input.sequence;
  if (!input.timestamp.empty()) title += " (" + input.timestamp + ")";
  std::string html = "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
                     EscapeHtml(title) + "</title>\n<style>" + AssemblyReportStyle() + kHandheldStyle + "</style>\n</head>\n<body>\n";
  html += "<h1>" + EscapeHtml(title) + "</h1>\n";
  html += "<p class=\"summary\">" + std::to_string(r.frames.size()) + " frames, " + std::to_string(lost) +
          " lost, " + std::to_string(r.inspected_frames.size()) + " inspected; " + std::to_string(ok) + " ok, " +
          std::to_string(nok) + " nok, " + std::to_string(other) + " uninspectable.</p>\n";
  // Elements: the non-conforming first, then uninspectable, then ok.
  std::vector<std::size_t> order(r.inspection.elements.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  auto rank = [&](std::size_t i) {
    const Decision d = r.inspection.elements[i].decision;
    return d == Decision::kNok ? 0 : d == Decision::kUninspectable ? 1 : 2;
  };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return rank(a) < rank(b); });
  html += "<h2>Elements</h2>\n<table class=\"elements\">\n<tr><th>element</th><th>decision</th><th>reason</th>"
          "<th>support beyond chance</th><th>frames that decided it</th></tr>\n";
  for (std::size_t i : order) {
    const ElementResult& e = r.inspection.elements[i];
    const std::string decision = ToString(e.decision);
    std::string frames;
    if (i < r.element_frames.size())
      for (int index : r.element_frames[i]) frames += (frames.empty() ? "" : ", ") + std::to_string(index);
    html += "<tr class=\"element\"><td class=\"name\">" + EscapeHtml(e.name) + "</td><td><span class=\"badge " +
            decision + "\">" + decision + "</span></td><td class=\"why\">" +
            EscapeHtml(e.reason.empty() ? e.explanation : e.reason + ": " + e.explanation) + "</td><td>" +
            Fixed(100 * e.support_share, 0) + " %</td><td class=\"frames\">" +
            (frames.empty() ? "none" : frames) + "</td></tr>\n";
  }
  html += "</table>\n";
  html += "<h2>Tracking quality</h2>\n<p>The share of the visible outline supported by the frame's edges beyond "
          "chance; red: lost frames; green dots: inspected frames.</p>\n" +
          QualityPlot(r) + "\n";
  if (!input.video.empty()) {
    html += "<h2>Overlay video</h2>\n<video id=\"overlay\" class=\"overlay\" src=\"" + EscapeHtml(input.video) +
            "\" controls muted preload=\"auto\"></video>\n<p class=\"video-status\" id=\"video-status\">" +
            EscapeHtml(input.video) + ": loading</p>\n"
            "<script>\n(function() {\n  const v = document.getElementById('overlay');\n"
            "  const s = document.getElementById('video-status');\n"
            "  v.addEventListener('loadeddata', function() { s.textContent = 'playable: ' + v.videoWidth + 'x' + "
            "v.videoHeight + ', ' + v.duration.toFixed(2) + ' s'; s.dataset.state = 'playable'; });\n"
            "  v.addEventListener('error', function() { s.textContent = 'this browser cannot play the video (error ' + "
            "(v.error ? v.error.code : '?') + '); open it in a video player'; s.dataset.state = 'error'; });\n"
            "})();\n</script>\n";
  }
  html += "<h2>Inspected frames</h2>\n<section class=\"frames\">\n";
  for (const HandheldKeyFrame& k : input.key_frames) {
    cv::Mat image = k.drawn;
    if (input.max_image_width_px > 0 && image.cols > input.max_image_width_px) {
      const double f = static_cast<double>(input.max_image_width_px) / image.cols;
      cv::resize(k.drawn, image, cv::Size(), f, f, cv::INTER_AREA);
    }
    html += "<figure><img class=\"frame\" alt=\"frame " + std::to_string(k.index) + "\" src=\"" + PngDataUri(image) +
            "\"><figcaption>frame " + std::to_string(k.index) + "</figcaption></figure>\n";
  }
  html += "</section>\n</body>\n</html>\n";
  return html;
}

void WriteHandheldReport(const std::filesystem::path& path, const HandheldReportInput& input) {
  WriteFileAtomically(path, HandheldReportHtml(input));
}

}  // namespace cadinspect
