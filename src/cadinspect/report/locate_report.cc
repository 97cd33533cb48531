#include "cadinspect/report/locate_report.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "cadinspect/localize/model_database.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

const cv::Scalar kRecognised(60, 180, 60), kRejected(60, 60, 220), kUnmatched(40, 150, 255);
const cv::Scalar kModel(255, 255, 255), kBestModel(60, 230, 240);

bool Gated(const DetectedObject& o) { return o.model < 0 && o.outcome != "no alignment"; }

cv::Scalar OutcomeColour(const DetectedObject& o) {
  if (o.recognised) return kRecognised;
  return Gated(o) ? kRejected : kUnmatched;
}

std::string Css(const cv::Scalar& bgr) {
  char text[16];
  std::snprintf(text, sizeof text, "#%02x%02x%02x", static_cast<int>(bgr[2]), static_cast<int>(bgr[1]),
                static_cast<int>(bgr[0]));
  return text;
}

// Image coordinates of a point of the detection's (table) frame, or false.
struct Projection {
  std::optional<Camera> camera;
  Rigid3 sensor_from_table;
  // Without a camera: a view from above the table, `mm_per_px` a pixel, `origin` its
  // top-left corner in table x, y.
  double mm_per_px = 2;
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  cv::Size size;

  bool operator()(const Eigen::Vector3d& in_table, cv::Point* pixel) const {
    Eigen::Vector2d p;
    if (camera) {
      if (!camera->Project(sensor_from_table * in_table, &p)) return false;
    } else {
      p = Eigen::Vector2d((in_table.x() - origin.x()) / mm_per_px, (origin.y() - in_table.y()) / mm_per_px);
    }
    *pixel = cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    return pixel->x >= 0 && pixel->y >= 0 && pixel->x < size.width && pixel->y < size.height;
  }
};

}  // namespace

cv::Mat DrawLocateScene(const LocateReportInput& input) {
  CADINSPECT_CHECK(input.result && input.meshes) << "a result and its meshes";
  const RecordedLocateResult& r = *input.result;
  Projection project;
  cv::Mat image;
  if (input.camera && !input.depth_mm.empty()) {
    project.camera = input.camera;
    project.sensor_from_table = r.world_from_sensor.Inverse() * r.table.world_from_table;
    // Depth as grey: near bright, far dark over the 2-98 % range of the depths seen.
    std::vector<float> depths;
    for (int y = 0; y < input.depth_mm.rows; y += 2)
      for (int x = 0; x < input.depth_mm.cols; x += 2)
        if (const float z = input.depth_mm.at<float>(y, x); z > 0) depths.push_back(z);
    float low = 0, high = 1;
    if (!depths.empty()) {
      std::sort(depths.begin(), depths.end());
      low = depths[depths.size() / 50];
      high = std::max(low + 1, depths[depths.size() - 1 - depths.size() / 50]);
    }
    image = cv::Mat(input.depth_mm.size(), CV_8UC3, cv::Scalar(0, 0, 0));
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x)
        if (const float z = input.depth_mm.at<float>(y, x); z > 0) {
          const int g = static_cast<int>(std::lround(40 + 170 * std::clamp((high - z) / (high - low), 0.0f, 1.0f)));
          image.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(g), static_cast<std::uint8_t>(g), static_cast<std::uint8_t>(g));
        }
  } else {
    // From above: the work area (the table's crop) at 2 mm a pixel.
    const Eigen::AlignedBox3f& area = r.table.crop_in_table;
    project.origin = Eigen::Vector2d(area.min().x() - 20, area.max().y() + 20);
    image = cv::Mat(static_cast<int>((area.sizes().y() + 40) / project.mm_per_px),
                    static_cast<int>((area.sizes().x() + 40) / project.mm_per_px), CV_8UC3, cv::Scalar(60, 60, 60));
  }
  project.size = image.size();
  const auto& objects = r.detection.objects;
  for (const DetectedObject& o : objects) {
    const cv::Scalar colour = OutcomeColour(o);
    cv::Point pixel;
    for (const Eigen::Vector3f& p : o.cloud.points)
      if (project(p.cast<double>(), &pixel)) cv::circle(image, pixel, 1, colour, cv::FILLED);
  }
  for (const DetectedObject& o : objects) {
    if (o.model < 0 || o.model >= static_cast<int>(input.meshes->size())) continue;
    const PointCloud surface = SampleSurface(*(*input.meshes)[static_cast<std::size_t>(o.model)].mesh, 3.0);
    cv::Point pixel;
    for (const Eigen::Vector3f& q : surface.points)
      if (project(o.world_from_object * q.cast<double>(), &pixel))
        image.at<cv::Vec3b>(pixel) = o.recognised ? cv::Vec3b(255, 255, 255) : cv::Vec3b(60, 230, 240);
  }
  for (std::size_t i = 0; i < objects.size(); ++i) {
    cv::Point pixel;
    if (!project(objects[i].centroid, &pixel)) continue;
    const std::string label = std::to_string(i);
    cv::putText(image, label, pixel + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(image, label, pixel + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.5, OutcomeColour(objects[i]), 1,
                cv::LINE_AA);
  }
  return image;
}

std::string LocateReportHtml(const LocateReportInput& input) {
  CADINSPECT_CHECK(input.result && input.meshes) << "a result and its meshes";
  const RecordedLocateResult& r = *input.result;
  std::string h;
  h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + EscapeHtml(input.title) +
       "</title>\n<style>";
  h += AssemblyReportStyle();
  h += "</style></head><body>\n<h1>" + EscapeHtml(input.title) + "</h1>\n";
  int recognised = 0;
  for (const DetectedObject& o : r.detection.objects) recognised += o.recognised;
  h += "<p class=\"summary\">" + EscapeHtml(r.table.message) + ". " + std::to_string(recognised) + " of " +
       std::to_string(r.detection.objects.size()) + " clusters recognised as a model.</p>\n";
  if (!r.table.found) {
    h += "</body></html>\n";
    return h;
  }
  h += "<figure><img class=\"scene\" alt=\"the scene\" src=\"" + PngDataUri(DrawLocateScene(input)) + "\">";
  h += "<figcaption>" + std::string(input.camera ? "The depth image" : "The work area from above") +
       ": <span style=\"color:" + Css(kRecognised) + "\">recognised</span>, <span style=\"color:" + Css(kUnmatched) +
       "\">matched but unknown</span>, <span style=\"color:" + Css(kRejected) +
       "\">unknown before matching</span>; the models at their poses in white (recognised) or yellow (an unknown "
       "cluster's best fit).</figcaption></figure>\n";
  h += "<table class=\"objects\"><tr><th>#</th><th>model</th><th>outcome</th><th>reason</th><th>scene explained</th>"
       "<th>model explained</th><th>RMS mm</th><th>points</th><th>at (table frame, mm)</th></tr>\n";
  for (std::size_t i = 0; i < r.detection.objects.size(); ++i) {
    const DetectedObject& o = r.detection.objects[i];
    const Eigen::Vector3d at = o.model >= 0 ? o.world_from_object.translation() : o.centroid;
    h += "<tr class=\"object\" data-outcome=\"" + EscapeHtml(o.outcome) + "\"><td>" + std::to_string(i) + "</td><td>" +
         EscapeHtml(o.recognised ? o.name : "unknown") + "</td><td style=\"color:" + Css(OutcomeColour(o)) + "\">" +
         EscapeHtml(o.outcome) + "</td><td>" + EscapeHtml(o.message) + "</td><td>" +
         (o.model >= 0 ? Fixed(o.scene_explained, 2) : "") + "</td><td>" + (o.model >= 0 ? Fixed(o.model_explained, 2) : "") +
         "</td><td>" + (o.model >= 0 ? Fixed(o.rms_mm, 2) : "") + "</td><td>" + std::to_string(o.points) + "</td><td>" +
         Fixed(at.x(), 0) + ", " + Fixed(at.y(), 0) + ", " + Fixed(at.z(), 0) + "</td></tr>\n";
  }
  h += "</table>\n";
  if (!input.stage_seconds.empty()) {
    h += "<h2>Time</h2>\n<table class=\"stages\"><tr><th>stage</th><th>seconds</th></tr>\n";
    for (const auto& [stage, seconds] : input.stage_seconds)
      h += "<tr><td>" + EscapeHtml(stage) + "</td><td>" + Fixed(seconds, 3) + "</td></tr>\n";
    h += "</table>\n";
  }
  h += "</body></html>\n";
  return h;
}

void WriteLocateReport(const std::filesystem::path& path, const LocateReportInput& input) {
  WriteFileAtomically(path, LocateReportHtml(input));
}

}  // namespace cadinspect
