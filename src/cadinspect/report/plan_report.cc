#include "cadinspect/report/plan_report.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <span>

#include "cadinspect/render/renderer.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kText(40, 40, 40);

std::string Format(const char* format, double value) {
  if (!std::isfinite(value)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

// A frame for looking at something from (longitude, elevation) about `up`, with the
// longitudes of candidates.h: east = the world axis x (y when up is near x) made
// orthogonal to up, north = up x east.
struct ViewFrame {
  Eigen::Vector3d toward;  // unit, from the centre toward the viewer
  Eigen::Vector3d right;   // unit, the viewer's right
  Eigen::Vector3d up;      // unit, the viewer's up
};

ViewFrame MakeViewFrame(const Eigen::Vector3d& up_in_world, double longitude_deg, double elevation_deg) {
  const Eigen::Vector3d up = up_in_world.normalized();
  const Eigen::Vector3d seed = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d east = (seed - seed.dot(up) * up).normalized();
  const Eigen::Vector3d north = up.cross(east);
  const double p = longitude_deg * kDeg, e = elevation_deg * kDeg;
  ViewFrame f;
  f.toward = (std::cos(e) * (std::cos(p) * east + std::sin(p) * north) + std::sin(e) * up).normalized();
  f.right = up.cross(f.toward).normalized();
  f.up = f.toward.cross(f.right);
  return f;
}

// The camera's optical axis (its +z) in the world frame.
Eigen::Vector3d OpticalAxis(const Rigid3& cam_from_world) {
  return cam_from_world.rotation().row(2).transpose();
}

// The best f_score the element's ramp runs to: its best inspectable candidate's, else
// the best accessible one's, else 1.
double RampTop(const ElementPlan& element) {
  if (element.best_candidate >= 0) {
    const double best = element.candidates[static_cast<std::size_t>(element.best_candidate)].score.f_score;
    if (best > 0) return best;
  }
  double best = 0;
  for (const ScoredCandidate& s : element.candidates)
    if (s.candidate.accessible) best = std::max(best, s.score.f_score);
  return best > 0 ? best : 1.0;
}

cv::Scalar Faint(const cv::Scalar& colour, double keep) {
  return cv::Scalar(colour[0] * keep + 255 * (1 - keep), colour[1] * keep + 255 * (1 - keep),
                    colour[2] * keep + 255 * (1 - keep));
}

cv::Point ToPoint(const Eigen::Vector2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
}

void Cross(cv::Mat& image, const cv::Point& c, int half, const cv::Scalar& colour, int thickness) {
  cv::line(image, c + cv::Point(-half, -half), c + cv::Point(half, half), colour, thickness, cv::LINE_8);
  cv::line(image, c + cv::Point(-half, half), c + cv::Point(half, -half), colour, thickness, cv::LINE_8);
}

void Text(cv::Mat& image, const std::string& text, const cv::Point& at, double scale, const cv::Scalar& colour,
          bool halo = false) {
  if (halo) cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, kWhite, 3, cv::LINE_AA);
  cv::putText(image, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

std::string Img(const cv::Mat& image, const std::string& alt) {
  return "<img alt=\"" + EscapeHtml(alt) + "\" width=\"" + std::to_string(image.cols) + "\" height=\"" +
         std::to_string(image.rows) + "\" src=\"" + PngDataUri(image) + "\">";
}

std::string Swatch(const cv::Scalar& bgr) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "<span class=\"legend\" style=\"background:#%02x%02x%02x\"></span>",
                static_cast<int>(bgr[2]), static_cast<int>(bgr[1]), static_cast<int>(bgr[0]));
  return buffer;
}

constexpr const char* kPlanStyle = R"(
body { font-family: sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; margin-bottom: 0.2em; }
h2 { font-size: 1.15em; margin-top: 1.6em; }
h3 { font-size: 1em; margin: 0.4em 0; font-family: monospace; }
p.summary { font-size: 1.05em; line-height: 1.5; }
p.figures { color: #555; font-size: 0.9em; }
table { border-collapse: collapse; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; vertical-align: top; }
th { background: #f0f0f0; }
td.name, td.views, td.serves, td.reason { text-align: left; font-family: monospace; }
td.reason { font-family: sans-serif; }
td.short { color: #c62828; font-weight: bold; }
span.badge { display: inline-block; min-width: 7.5em; text-align: center; border-radius: 0.8em;
             padding: 0.1em 0.6em; color: #fff; font-weight: bold; }
span.badge.inspectable { background: #2e8b3d; }
span.badge.not-inspectable { background: #c62828; }
tr.element.not-inspectable td { background: #fdecea; }
figure { margin: 0.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ccc; }
section.sphere { display: inline-block; vertical-align: top; margin: 0 1em 1em 0; }
span.legend { display: inline-block; width: 0.8em; height: 0.8em; margin: 0 0.3em 0 1em; vertical-align: middle; }
)";

}  // namespace

cv::Scalar PlanViewColour() { return cv::Scalar(230, 60, 20); }   // blue
cv::Scalar PlanPathColour() { return cv::Scalar(0, 130, 255); }   // orange

cv::Scalar ScoreColour(double t) {
  if (!(t > 0)) t = 0;
  t = std::min(t, 1.0);
  const cv::Scalar red(40, 40, 220), yellow(0, 210, 240), green(40, 170, 40);
  const cv::Scalar& a = t < 0.5 ? red : yellow;
  const cv::Scalar& b = t < 0.5 ? yellow : green;
  const double u = t < 0.5 ? 2 * t : 2 * t - 1;
  return cv::Scalar(std::round(a[0] + u * (b[0] - a[0])), std::round(a[1] + u * (b[1] - a[1])),
                    std::round(a[2] + u * (b[2] - a[2])));
}

void PlanSphereOptions::Check() const {
  if (size_px < 160 || size_px > 4000) throw InputError("<options>", "sphere.size_px", "expected 160..4000");
  if (!(std::abs(view_elevation_deg) <= 90)) throw InputError("<options>", "sphere.view_elevation_deg", "expected -90..90");
  if (!std::isfinite(view_longitude_deg)) throw InputError("<options>", "sphere.view_longitude_deg", "expected a number");
  if (!(up_in_world.norm() > 0.5)) throw InputError("<options>", "sphere.up_in_world", "expected a non-zero direction");
}

void PlanPathOptions::Check() const {
  if (width_px < 64 || width_px > 8000 || height_px < 64 || height_px > 8000)
    throw InputError("<options>", "path_image.width_px/height_px", "expected 64..8000");
  if (!(fov_deg >= 5 && fov_deg <= 150)) throw InputError("<options>", "path_image.fov_deg", "expected 5..150");
  if (!(std::abs(view_elevation_deg) < 90)) throw InputError("<options>", "path_image.view_elevation_deg", "expected -90 < e < 90");
  if (!std::isfinite(view_longitude_deg)) throw InputError("<options>", "path_image.view_longitude_deg", "expected a number");
  if (!(margin >= 0 && margin < 0.4)) throw InputError("<options>", "path_image.margin", "expected 0 <= m < 0.4");
  path.Check();
}

void PlanReportOptions::Check() const {
  sphere.Check();
  path_image.Check();
}

// ---------------------------------------------------------------------------------
// The candidate sphere.

cv::Mat DrawCandidateSphere(const PlanResult& plan, int element_index, const PlanSphereOptions& options) {
  options.Check();
  CADINSPECT_CHECK(element_index >= 0 && element_index < static_cast<int>(plan.elements.size()))
      << "element " << element_index << " of " << plan.elements.size();
  const ElementPlan& element = plan.elements[static_cast<std::size_t>(element_index)];
  const int size = options.size_px;
  const double s = size / 360.0;  // layout unit
  const double font = 0.38 * s;
  const ViewFrame frame = MakeViewFrame(options.up_in_world, options.view_longitude_deg, options.view_elevation_deg);
  const Eigen::Vector2d centre_px(0.5 * size, 0.43 * size);
  const double radius_px = 0.35 * size;
  auto project = [&](const Eigen::Vector3d& d) {
    return Eigen::Vector2d(centre_px.x() + radius_px * d.dot(frame.right), centre_px.y() - radius_px * d.dot(frame.up));
  };
  auto in_front = [&](const Eigen::Vector3d& d) { return d.dot(frame.toward) >= 0; };

  cv::Mat image(size, size, CV_8UC3, kWhite);
  // The sphere's disk and outline, its equator (dim behind) and pole.
  cv::circle(image, ToPoint(centre_px), static_cast<int>(std::lround(radius_px)), cv::Scalar(244, 244, 244), cv::FILLED,
             cv::LINE_AA);
  cv::circle(image, ToPoint(centre_px), static_cast<int>(std::lround(radius_px)), cv::Scalar(170, 170, 170), 1,
             cv::LINE_AA);
  const Eigen::Vector3d up = options.up_in_world.normalized();
  {
    const Eigen::Vector3d seed = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    const Eigen::Vector3d east = (seed - seed.dot(up) * up).normalized(), north = up.cross(east);
    constexpr int kSegments = 120;
    for (int i = 0; i < kSegments; ++i) {
      const double a = 2 * std::numbers::pi * i / kSegments, b = 2 * std::numbers::pi * (i + 1) / kSegments;
      const Eigen::Vector3d da = std::cos(a) * east + std::sin(a) * north, db = std::cos(b) * east + std::sin(b) * north;
      const bool front = in_front(0.5 * (da + db));
      if (!front && !options.back_hemisphere) continue;
      cv::line(image, ToPoint(project(da)), ToPoint(project(db)), front ? cv::Scalar(180, 180, 180) : cv::Scalar(222, 222, 222),
               1, cv::LINE_AA);
    }
    if (in_front(up)) {
      const cv::Point pole = ToPoint(project(up));
      cv::drawMarker(image, pole, cv::Scalar(150, 150, 150), cv::MARKER_CROSS, static_cast<int>(8 * s), 1, cv::LINE_8);
      Text(image, "up", pole + cv::Point(static_cast<int>(5 * s), static_cast<int>(-4 * s)), 0.8 * font,
           cv::Scalar(150, 150, 150));
    }
  }

  // The element's centre: each candidate looks at it from radius_mm away.
  bool have_centre = false;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  if (!element.candidates.empty()) {
    const Candidate& c = element.candidates.front().candidate;
    centre = c.eye_in_world + element.radius_mm * OpticalAxis(c.cam_from_world);
    have_centre = true;
  }

  // Candidates, far to near.
  const double top = RampTop(element);
  struct Mark {
    double depth;
    Eigen::Vector3d d;
    const ScoredCandidate* s;
  };
  std::vector<Mark> marks;
  for (const ScoredCandidate& sc : element.candidates) {
    const Eigen::Vector3d d = -OpticalAxis(sc.candidate.cam_from_world);
    marks.push_back({d.dot(frame.toward), d, &sc});
  }
  std::stable_sort(marks.begin(), marks.end(), [](const Mark& a, const Mark& b) { return a.depth < b.depth; });
  const int dot = std::max(2, static_cast<int>(std::lround(3 * s)));
  for (const Mark& m : marks) {
    const bool front = m.depth >= 0;
    if (!front && !options.back_hemisphere) continue;
    const double keep = front ? 1.0 : 0.35;
    const cv::Point p = ToPoint(project(m.d));
    const ScoredCandidate& sc = *m.s;
    if (!sc.candidate.accessible) {
      Cross(image, p, std::max(2, dot), Faint(cv::Scalar(40, 40, 140), keep), 1);
    } else if (!sc.figures.inspectable) {
      cv::circle(image, p, std::max(1, dot - 1), Faint(cv::Scalar(140, 140, 140), keep), cv::FILLED, cv::LINE_AA);
    } else {
      cv::circle(image, p, front ? dot : dot - 1, Faint(ScoreColour(sc.score.f_score / top), keep), cv::FILLED,
                 cv::LINE_AA);
      if (sc.good && front) cv::circle(image, p, dot + 1, cv::Scalar(100, 100, 100), 1, cv::LINE_AA);
    }
  }

  // The chosen views serving the element: rings with their ids.
  for (std::size_t v = 0; v < plan.views.size(); ++v) {
    const PlannedView& view = plan.views[v];
    const bool own = view.element == element_index && view.candidate >= 0 &&
                     view.candidate < static_cast<int>(element.candidates.size());
    const bool serves = std::any_of(view.serves.begin(), view.serves.end(),
                                    [&](const ServedElement& e) { return e.element == element_index; });
    if (!own && !serves) continue;
    Eigen::Vector3d d;
    if (own) {
      d = -OpticalAxis(element.candidates[static_cast<std::size_t>(view.candidate)].candidate.cam_from_world);
    } else {
      if (!have_centre || (view.eye_in_world - centre).norm() < 1e-9) continue;
      d = (view.eye_in_world - centre).normalized();
    }
    const bool front = in_front(d);
    const Eigen::Vector2d p = project(d);
    const int ring = dot + static_cast<int>(std::lround(4 * s));
    cv::circle(image, ToPoint(p), ring, PlanViewColour(), front ? 2 : 1, cv::LINE_8);
    // The id outside the ring, away from the sphere's centre.
    Eigen::Vector2d out = p - centre_px;
    out = out.norm() > 1e-6 ? Eigen::Vector2d(out.normalized()) : Eigen::Vector2d(1, 0);
    const cv::Size text = cv::getTextSize(view.id, cv::FONT_HERSHEY_SIMPLEX, font, 1, nullptr);
    const Eigen::Vector2d label = p + out * (ring + 3 + 0.5 * text.width) - Eigen::Vector2d(0.5 * text.width, -0.5 * text.height);
    Text(image, view.id, ToPoint(label), font, PlanViewColour(), true);
  }

  // Title and legend.
  Text(image, element.name, cv::Point(static_cast<int>(8 * s), static_cast<int>(16 * s)), 1.2 * font, kText);
  if (!element.inspectable)
    Text(image, "not inspectable", cv::Point(static_cast<int>(8 * s), static_cast<int>(32 * s)), font,
         cv::Scalar(40, 40, 200));
  const int bar_x0 = static_cast<int>(14 * s), bar_x1 = static_cast<int>(164 * s);
  const int bar_y0 = static_cast<int>(304 * s), bar_y1 = static_cast<int>(314 * s);
  Text(image, "f_score", cv::Point(bar_x0, static_cast<int>(299 * s)), font, kText);
  for (int x = bar_x0; x <= bar_x1; ++x)
    cv::line(image, cv::Point(x, bar_y0), cv::Point(x, bar_y1),
             ScoreColour(static_cast<double>(x - bar_x0) / std::max(1, bar_x1 - bar_x0)), 1, cv::LINE_8);
  cv::rectangle(image, cv::Point(bar_x0, bar_y0), cv::Point(bar_x1, bar_y1), cv::Scalar(120, 120, 120), 1, cv::LINE_8);
  Text(image, "0", cv::Point(bar_x0, static_cast<int>(329 * s)), font, kText);
  const std::string best = "best " + Format("%.3f", top);
  const cv::Size best_size = cv::getTextSize(best, cv::FONT_HERSHEY_SIMPLEX, font, 1, nullptr);
  Text(image, best, cv::Point(bar_x1 - best_size.width, static_cast<int>(329 * s)), font, kText);
  const int lx = static_cast<int>(200 * s), tx = static_cast<int>(214 * s);
  Cross(image, cv::Point(lx, static_cast<int>(300 * s)), std::max(2, dot), cv::Scalar(40, 40, 140), 1);
  Text(image, "inaccessible", cv::Point(tx, static_cast<int>(304 * s)), font, kText);
  cv::circle(image, cv::Point(lx, static_cast<int>(318 * s)), std::max(1, dot - 1), cv::Scalar(140, 140, 140), cv::FILLED,
             cv::LINE_AA);
  Text(image, "too few edgelets", cv::Point(tx, static_cast<int>(322 * s)), font, kText);
  cv::circle(image, cv::Point(lx, static_cast<int>(337 * s)), dot + static_cast<int>(std::lround(4 * s)), PlanViewColour(),
             2, cv::LINE_8);
  Text(image, "chosen view", cv::Point(tx, static_cast<int>(341 * s)), font, kText);
  return image;
}

// ---------------------------------------------------------------------------------
// The path over the assembly.

std::vector<Eigen::Vector3d> PlanPathPoints(const Raycaster& raycaster, const PlanResult& plan,
                                            const PathOptions& options) {
  options.Check();
  std::vector<Eigen::Vector3d> points;
  const std::size_t n = plan.views.size();
  if (n == 0) return points;
  const Eigen::Vector3d up = options.up_in_world.normalized();
  double top = -std::numeric_limits<double>::infinity();
  const Eigen::AlignedBox3d& box = raycaster.world_bounds();
  if (!box.isEmpty())
    for (int c = 0; c < 8; ++c) top = std::max(top, up.dot(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c))));
  const double height = top + options.safe_height_mm;
  // The legs as path.h's LegLength goes them: straight when free, else up, across, down.
  auto leg = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const double straight = (b - a).norm();
    if (straight >= 1e-9 && std::isfinite(top)) {
      RayQuery query;
      query.t_max = static_cast<float>(straight);
      const Ray3 ray{a, b - a};
      if (raycaster.Occluded(std::span<const Ray3>(&ray, 1), query)[0]) {
        const double rise_a = std::max(0.0, height - up.dot(a)), rise_b = std::max(0.0, height - up.dot(b));
        if (rise_a > 0) points.push_back(a + rise_a * up);
        if (rise_b > 0) points.push_back(b + rise_b * up);
      }
    }
    points.push_back(b);
  };
  points.push_back(plan.views[0].eye_in_world);
  for (std::size_t k = 1; k < n; ++k) leg(plan.views[k - 1].eye_in_world, plan.views[k].eye_in_world);
  if (options.closed && n > 1) leg(plan.views[n - 1].eye_in_world, plan.views[0].eye_in_world);
  return points;
}

PlanOverview PlanOverviewCamera(const Raycaster& raycaster, const PlanResult& plan, const PlanPathOptions& options) {
  options.Check();
  const int w = options.width_px, h = options.height_px;
  const double f = 0.5 * w / std::tan(0.5 * options.fov_deg * kDeg);
  PlanOverview out;
  out.camera = Camera::Pinhole(w, h, f, f, 0.5 * (w - 1), 0.5 * (h - 1));
  const Eigen::AlignedBox3d& box = raycaster.world_bounds();
  std::vector<Eigen::Vector3d> points = PlanPathPoints(raycaster, plan, options.path);
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  if (!box.isEmpty()) {
    target = box.center();
    for (int c = 0; c < 8; ++c) points.push_back(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)));
  } else if (!points.empty()) {
    for (const Eigen::Vector3d& p : points) target += p;
    target /= static_cast<double>(points.size());
  }
  const ViewFrame frame = MakeViewFrame(options.path.up_in_world, options.view_longitude_deg, options.view_elevation_deg);
  const Eigen::Matrix3d rotation = Rigid3::LookAt(target + frame.toward, target, options.path.up_in_world).rotation();
  // Camera-frame coordinates at distance D: rotation * (p - target) + (0, 0, D).
  const double ah = (0.5 - options.margin) * w / f, av = (0.5 - options.margin) * h / f;
  double distance = 1.0;
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d q = rotation * (p - target);
    distance = std::max({distance, std::abs(q.x()) / ah - q.z(), std::abs(q.y()) / av - q.z(), 1.0 - q.z()});
  }
  out.cam_from_world = Rigid3::LookAt(target + distance * frame.toward, target, options.path.up_in_world);
  return out;
}

cv::Mat RenderPlanOverview(const Raycaster& raycaster, const PlanResult& plan, const PlanPathOptions& options) {
  const PlanOverview overview = PlanOverviewCamera(raycaster, plan, options);
  RenderOptions render;
  render.depth = render.part_id = render.triangle_id = render.normal = false;
  render.shaded = true;
  render.shading.background = 1.0;
  render.shading.ring_light = 0.55;
  render.shading.ambient = 0.15;
  DirectionalLight light;
  light.direction_in_world = Eigen::Vector3d(0.3, 0.5, -1.0);
  light.intensity = 0.45;
  render.shading.directional.push_back(light);
  const RenderBuffers buffers = Render(raycaster, overview.camera, overview.cam_from_world, render);
  cv::Mat grey, colour;
  buffers.shaded.convertTo(grey, CV_8U, 255.0);
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  return colour;
}

cv::Mat DrawPlanPath(const Raycaster& raycaster, const PlanResult& plan, const PlanPathOptions& options) {
  options.Check();
  const PlanOverview overview = PlanOverviewCamera(raycaster, plan, options);
  cv::Mat image = RenderPlanOverview(raycaster, plan, options);
  auto pixel = [&](const Eigen::Vector3d& p_world, cv::Point* out) {
    Eigen::Vector2d px;
    if (!overview.camera.Project(overview.cam_from_world * p_world, &px)) return false;
    *out = ToPoint(px);
    return true;
  };
  const double s = std::min(options.width_px, options.height_px) / 720.0;
  const int thick = std::max(2, static_cast<int>(std::lround(2 * s)));
  // Sight lines: from each camera a quarter of the way toward its element's centre.
  for (const PlannedView& view : plan.views) {
    if (view.element < 0 || view.element >= static_cast<int>(plan.elements.size())) continue;
    const double rho = plan.elements[static_cast<std::size_t>(view.element)].radius_mm;
    const Eigen::Vector3d target = view.eye_in_world + rho * OpticalAxis(view.cam_from_world);
    cv::Point a, b;
    if (pixel(view.eye_in_world, &a) && pixel(view.eye_in_world + 0.25 * (target - view.eye_in_world), &b))
      cv::arrowedLine(image, a, b, PlanViewColour(), std::max(1, thick - 1), cv::LINE_8, 0, 0.25);
  }
  // The path.
  const std::vector<Eigen::Vector3d> points = PlanPathPoints(raycaster, plan, options.path);
  for (std::size_t k = 1; k < points.size(); ++k) {
    cv::Point a, b;
    if (pixel(points[k - 1], &a) && pixel(points[k], &b)) cv::line(image, a, b, PlanPathColour(), thick, cv::LINE_8);
  }
  // Markers and ids; the first view (the path's start) gets a second ring.
  const int marker = std::max(4, static_cast<int>(std::lround(6 * s)));
  const double font = 0.5 * s;
  for (std::size_t k = 0; k < plan.views.size(); ++k) {
    const PlannedView& view = plan.views[k];
    cv::Point p;
    if (!pixel(view.eye_in_world, &p)) continue;
    cv::circle(image, p, marker, PlanViewColour(), cv::FILLED, cv::LINE_8);
    cv::circle(image, p, marker + 1, kWhite, 1, cv::LINE_8);
    if (k == 0) cv::circle(image, p, marker + 4, PlanViewColour(), 2, cv::LINE_8);
    Text(image, view.id, p + cv::Point(marker + 5, -(marker + 2)), font, kText, true);
  }
  return image;
}

// ---------------------------------------------------------------------------------
// The page.

std::string PlanReportHtml(const PlanResult& plan, const Assembly& assembly, const PlanReportOptions& options) {
  options.Check();
  std::string title = "cadinspect plan: " + (plan.assembly.empty() ? assembly.name : plan.assembly);
  if (!options.timestamp.empty()) title += ", " + options.timestamp;

  int accessible = 0, inspectable = 0, incomplete = 0;
  for (const ElementPlan& e : plan.elements) {
    for (const ScoredCandidate& s : e.candidates) accessible += s.candidate.accessible;
    inspectable += e.inspectable;
    incomplete += e.inspectable && static_cast<int>(e.views.size()) < e.demand;
  }
  const bool closed = options.path_image.path.closed;

  std::string html;
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + EscapeHtml(title) +
          "</title>\n<style>" + kPlanStyle + "</style>\n</head>\n<body>\n";
  html += "<h1>" + EscapeHtml(title) + "</h1>\n";
  html += "<p class=\"summary\">" + std::to_string(plan.elements.size()) + " inspected elements, " +
          std::to_string(inspectable) + " inspectable from some view; " + std::to_string(plan.candidate_count()) +
          " candidate viewpoints (" + std::to_string(accessible) + " accessible); " +
          std::to_string(plan.offered_views) + " views offered; <b>" + std::to_string(plan.greedy_views) +
          " views chosen</b> (greedy set multicover); ILP optimum: " +
          (plan.ilp_views ? std::to_string(*plan.ilp_views) + " views (" + EscapeHtml(plan.ilp_status) + ")"
                          : EscapeHtml(plan.ilp_status)) +
          ".<br>Path " + Format("%.0f", plan.path.length_mm) + " mm (" + (closed ? "closed" : "open") +
          ", nearest neighbour " + Format("%.0f", plan.path.nearest_neighbour_length_mm) + " mm before 2-opt), cycle time <b>" +
          Format("%.1f", plan.path.cycle_time_s) + " s</b>; " +
          (plan.complete ? std::string("every inspectable element has its views")
                         : std::to_string(incomplete) + " inspectable elements short of their views") +
          "; planned in " + Format("%.2f", plan.seconds) + " s (assembly " + EscapeHtml(plan.assembly) + ").</p>\n";

  if (options.images) {
    const Raycaster raycaster(assembly);
    const cv::Mat path = DrawPlanPath(raycaster, plan, options.path_image);
    html += "<h2>Path</h2>\n<figure>" + Img(path, "inspection path over " + plan.assembly) +
            "</figure>\n<p class=\"figures\">" + Swatch(PlanViewColour()) +
            "chosen camera positions (the first, ringed, is the start), with a short line toward the element each "
            "targets" +
            Swatch(PlanPathColour()) + "path in visiting order" + (closed ? ", back to the start" : "") +
            " (blocked legs go up over the assembly)</p>\n";
  }

  // Elements.
  html += "<h2>Elements</h2>\n<table class=\"elements\">\n<thead><tr><th>element</th><th>inspectable</th>"
          "<th>best f_score</th><th>good candidates</th><th>accessible / candidates</th><th>demand</th>"
          "<th>views</th></tr></thead>\n<tbody>\n";
  for (const ElementPlan& e : plan.elements) {
    int element_accessible = 0;
    for (const ScoredCandidate& s : e.candidates) element_accessible += s.candidate.accessible;
    const double best =
        e.best_candidate >= 0 ? e.candidates[static_cast<std::size_t>(e.best_candidate)].score.f_score : NAN;
    std::string ids;
    for (int v : e.views) {
      if (v < 0 || v >= static_cast<int>(plan.views.size())) continue;
      if (!ids.empty()) ids += ", ";
      ids += EscapeHtml(plan.views[static_cast<std::size_t>(v)].id);
    }
    const bool short_of_views = e.inspectable && static_cast<int>(e.views.size()) < e.demand;
    html += std::string("<tr class=\"element") + (e.inspectable ? "" : " not-inspectable") +
            "\"><td class=\"name\">" + EscapeHtml(e.name) + "</td>";
    if (e.inspectable)
      html += "<td class=\"reason\"><span class=\"badge inspectable\">inspectable</span></td>";
    else
      html += "<td class=\"reason\"><span class=\"badge not-inspectable\">not inspectable</span> from any view: " +
              EscapeHtml(e.reason) + "</td>";
    html += "<td>" + Format("%.3f", best) + "</td><td>" + std::to_string(e.good_candidates) + "</td><td>" +
            std::to_string(element_accessible) + " / " + std::to_string(e.candidates.size()) + "</td><td>" +
            std::to_string(e.demand) + "</td><td class=\"views" + (short_of_views ? " short" : "") + "\">" +
            (ids.empty() ? "–" : ids) + (short_of_views ? " (short of " + std::to_string(e.demand) + ")" : "") +
            "</td></tr>\n";
  }
  html += "</tbody>\n</table>\n";

  // Views.
  html += "<h2>Views</h2>\n<table class=\"views\">\n<thead><tr><th>view</th><th>target element</th>"
          "<th>camera position (mm)</th><th>elements served (f_score)</th></tr></thead>\n<tbody>\n";
  for (const PlannedView& v : plan.views) {
    const std::string target = v.element >= 0 && v.element < static_cast<int>(plan.elements.size())
                                   ? plan.elements[static_cast<std::size_t>(v.element)].name
                                   : "?";
    std::string served;
    for (const ServedElement& s : v.serves) {
      if (s.element < 0 || s.element >= static_cast<int>(plan.elements.size())) continue;
      if (!served.empty()) served += ", ";
      const std::string name = EscapeHtml(plan.elements[static_cast<std::size_t>(s.element)].name);
      served += (s.element == v.element ? "<b>" + name + "</b>" : name) + " " + Format("%.3f", s.score.f_score);
    }
    html += "<tr class=\"view\"><td class=\"name\">" + EscapeHtml(v.id) + "</td><td class=\"name\">" +
            EscapeHtml(target) + "</td><td>" + Format("%.1f", v.eye_in_world.x()) + ", " +
            Format("%.1f", v.eye_in_world.y()) + ", " + Format("%.1f", v.eye_in_world.z()) +
            "</td><td class=\"serves\">" + (served.empty() ? "–" : served) + "</td></tr>\n";
  }
  html += "</tbody>\n</table>\n";

  // Candidate spheres.
  if (options.images) {
    html += "<h2>Candidate spheres</h2>\n<p class=\"figures\">Per element, the directions from its centre to its "
            "candidate viewpoints, seen from above and aside; f_score" +
            Swatch(ScoreColour(0)) + "0" + Swatch(ScoreColour(0.5)) + "half the element's best" +
            Swatch(ScoreColour(1)) + "its best (outlined: good); grey dots: accessible, too few edgelets; crosses: "
            "inaccessible;" +
            Swatch(PlanViewColour()) + "rings: chosen views serving the element. The far side is drawn faint.</p>\n";
    for (std::size_t e = 0; e < plan.elements.size(); ++e) {
      const ElementPlan& element = plan.elements[e];
      const cv::Mat sphere = DrawCandidateSphere(plan, static_cast<int>(e), options.sphere);
      html += "<section class=\"sphere\">\n<h3>" + EscapeHtml(element.name) + "</h3>\n<figure>" +
              Img(sphere, "candidate sphere of " + element.name) + "</figure>\n</section>\n";
    }
  }
  html += "</body>\n</html>\n";
  return html;
}

void WritePlanReport(const std::filesystem::path& html, const PlanResult& plan, const Assembly& assembly,
                     const PlanReportOptions& options) {
  WriteFileAtomically(html, PlanReportHtml(plan, assembly, options));
}

}  // namespace cadinspect
