#include "cadinspect/plan/coverage.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include "cadinspect/render/renderer.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

bool NormalPasses(double cos_to_axis, const InspectableOptions& options) {
  if (options.metric == InspectableOptions::NormalMetric::kCosineDistance) return 1.0 - cos_to_axis <= options.t1;
  return std::sqrt(std::max(0.0, 2.0 - 2.0 * cos_to_axis)) <= options.t1;
}

// Summed-area table of a CV_8U mask (non-zero counts 1): sums over half-open rectangles.
class Integral {
 public:
  explicit Integral(const cv::Mat& mask) : width_(mask.cols), sums_((mask.rows + 1) * (mask.cols + 1), 0) {
    for (int y = 0; y < mask.rows; ++y) {
      const std::uint8_t* row = mask.ptr<std::uint8_t>(y);
      int running = 0;
      for (int x = 0; x < mask.cols; ++x) {
        running += row[x] != 0;
        At(x + 1, y + 1) = At(x + 1, y) + running;
      }
    }
  }
  // Pixels in [x0, x1) x [y0, y1).
  int Sum(int x0, int y0, int x1, int y1) const {
    return At(x1, y1) - At(x0, y1) - At(x1, y0) + At(x0, y0);
  }

 private:
  int& At(int x, int y) { return sums_[static_cast<std::size_t>(y) * (width_ + 1) + x]; }
  int At(int x, int y) const { return sums_[static_cast<std::size_t>(y) * (width_ + 1) + x]; }
  int width_;
  std::vector<int> sums_;
};

Eigen::Vector3d PixelPoint(const PlaneC& plane_c, int x, int y) {
  const cv::Vec3f p = plane_c.point_in_world.at<cv::Vec3f>(y, x);
  return Eigen::Vector3d(p[0], p[1], p[2]);
}
Eigen::Vector3d PixelNormal(const PlaneC& plane_c, int x, int y) {
  const cv::Vec3f n = plane_c.normal_in_world_px.at<cv::Vec3f>(y, x);
  return Eigen::Vector3d(n[0], n[1], n[2]);
}

// For each candidate screen pixel (index y * width + x), whether its point is seen from
// the camera: the first hit of the ray from the camera to the point is the point itself
// (within epsilon).
std::vector<std::uint8_t> VisibleFromCamera(const PlaneC& plane_c, const Raycaster& raycaster,
                                            const Camera& camera, const Rigid3& cam_from_world,
                                            const std::vector<int>& pixels, double epsilon_mm) {
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  const Eigen::Vector3d axis = world_from_cam.Rotate(Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d centre = world_from_cam.translation();
  const double far = raycaster.world_bounds().isEmpty() ? 1e4 : raycaster.world_bounds().diagonal().norm() + 1.0;
  std::vector<Ray3> rays(pixels.size());
  std::vector<double> distance(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector3d point = PixelPoint(plane_c, pixels[i] % plane_c.width(), pixels[i] / plane_c.width());
    if (camera.model() == CameraModel::kPinhole) {
      rays[i].origin = centre;
      distance[i] = (point - centre).norm();
      rays[i].direction = (point - centre) / std::max(distance[i], 1e-12);
    } else {
      const double behind = far + std::abs((point - raycaster.world_bounds().center()).dot(axis));
      rays[i].origin = point - behind * axis;
      rays[i].direction = axis;
      distance[i] = behind;
    }
  }
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  std::vector<std::uint8_t> visible(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i)
    visible[i] = !hits[i].hit() || hits[i].distance >= distance[i] - epsilon_mm;
  return visible;
}

// The pose looking at the screen through plane-C pixel (x, y): false when the ray misses
// the screen.
bool CastPixel(const PlaneC& plane_c, const Raycaster& raycaster, int x, int y, Eigen::Vector3d* point,
               Eigen::Vector3d* normal) {
  const Ray3 ray_in_cam = plane_c.camera.Unproject(Eigen::Vector2d(x, y));
  const Rigid3 world_from_cam = plane_c.cam_from_world.Inverse();
  Ray3 ray;
  ray.origin = world_from_cam * ray_in_cam.origin;
  ray.direction = world_from_cam.Rotate(ray_in_cam.direction);
  RayQuery query;
  query.only_parts = {plane_c.part};
  const RayHit hit = raycaster.Cast(std::span<const Ray3>(&ray, 1), query)[0];
  if (!hit.hit() || !plane_c.InScreen(hit.triangle)) return false;
  *point = ray.origin + static_cast<double>(hit.distance) * ray.direction;
  Eigen::Vector3d n = hit.normal_in_world.cast<double>();
  if (n.dot(plane_c.normal_in_world) < 0) n = -n;
  *normal = n.normalized();
  return true;
}

Rigid3 PoseLookingAt(const PlaneC& plane_c, const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                     double distance_mm) {
  Eigen::Vector3d up = -plane_c.down_in_world;
  if (std::abs(up.dot(normal)) > std::cos(8.0 * std::numbers::pi / 180.0)) up = plane_c.right_in_world;
  return Rigid3::LookAt(point + distance_mm * normal, point, up);
}

// The pixel of `allowed` (CV_8U) in rect nearest to (cx, cy); false when none.
bool NearestPixel(const cv::Mat& allowed, const cv::Rect& rect, double cx, double cy, int* x_out, int* y_out) {
  double best = std::numeric_limits<double>::infinity();
  for (int y = rect.y; y < rect.y + rect.height; ++y) {
    const std::uint8_t* row = allowed.ptr<std::uint8_t>(y);
    for (int x = rect.x; x < rect.x + rect.width; ++x) {
      if (!row[x]) continue;
      const double d = (x - cx) * (x - cx) + (y - cy) * (y - cy);
      if (d < best) {
        best = d;
        *x_out = x;
        *y_out = y;
      }
    }
  }
  return std::isfinite(best);
}

// Aims at the screen through the centre of rect, or through the nearest pixel of
// `allowed` when the centre misses; fills target, normal, aim pixel. False when rect
// holds no allowed pixel.
bool AimAtRect(const PlaneC& plane_c, const Raycaster& raycaster, const cv::Rect& rect, const cv::Mat& allowed,
               CoveragePose* pose) {
  const double cx = rect.x + 0.5 * (rect.width - 1);
  const double cy = rect.y + 0.5 * (rect.height - 1);
  const int x = static_cast<int>(std::lround(std::floor(cx)));
  const int y = static_cast<int>(std::lround(std::floor(cy)));
  if (allowed.at<std::uint8_t>(y, x) &&
      CastPixel(plane_c, raycaster, x, y, &pose->target_in_world, &pose->normal_in_world)) {
    pose->aim_px = Eigen::Vector2i(x, y);
    pose->aim_at_centre = true;
    return true;
  }
  int nx = 0, ny = 0;
  if (!NearestPixel(allowed, rect, cx, cy, &nx, &ny)) return false;
  pose->aim_px = Eigen::Vector2i(nx, ny);
  pose->aim_at_centre = false;
  if (!CastPixel(plane_c, raycaster, nx, ny, &pose->target_in_world, &pose->normal_in_world)) {
    // The rasteriser and the ray disagree on an edge pixel: use what the raster holds.
    pose->target_in_world = PixelPoint(plane_c, nx, ny);
    pose->normal_in_world = PixelNormal(plane_c, nx, ny);
  }
  return true;
}

cv::Mat Uninspected(const PlaneC& plane_c, const cv::Mat& inspected) {
  cv::Mat grey;
  cv::bitwise_and(plane_c.screen, inspected == 0, grey);
  return grey;
}

// Adds a hook's report to the union and fills the pose's figures.
void Accumulate(const PlaneC& plane_c, const cv::Mat& report, CoveragePlan* plan, CoveragePose* pose) {
  CADINSPECT_CHECK(report.type() == CV_8UC1 && report.rows == plane_c.height() && report.cols == plane_c.width())
      << "the inspect hook must return a CV_8U mask of plane C's size";
  int added = 0;
  for (int y = 0; y < plane_c.height(); ++y) {
    const std::uint8_t* screen = plane_c.screen.ptr<std::uint8_t>(y);
    const std::uint8_t* seen = report.ptr<std::uint8_t>(y);
    std::uint8_t* done = plan->inspected.ptr<std::uint8_t>(y);
    for (int x = 0; x < plane_c.width(); ++x)
      if (screen[x] && seen[x] && !done[x]) {
        done[x] = 1;
        ++added;
      }
  }
  plan->inspected_pixels += added;
  pose->newly_inspected_px = added;
  // The overlap rate of figure 12(b): the window's screen pixels the image inspected.
  const cv::Rect window = pose->window & cv::Rect(0, 0, plane_c.width(), plane_c.height());
  long long in_window = 0, covered = 0;
  for (int y = window.y; y < window.y + window.height; ++y) {
    const std::uint8_t* screen = plane_c.screen.ptr<std::uint8_t>(y);
    const std::uint8_t* seen = report.ptr<std::uint8_t>(y);
    for (int x = window.x; x < window.x + window.width; ++x)
      if (screen[x]) {
        ++in_window;
        covered += seen[x] != 0;
      }
  }
  pose->window_overlap = in_window > 0 ? static_cast<double>(covered) / static_cast<double>(in_window) : 0.0;
  pose->coverage = plane_c.screen_pixels > 0 ? static_cast<double>(plan->inspected_pixels) / plane_c.screen_pixels : 1.0;
  plan->coverage.push_back(pose->coverage);
  plan->final_coverage = pose->coverage;
  plan->plan_seconds += pose->plan_seconds;
  plan->inspect_seconds += pose->inspect_seconds;
  plan->poses.push_back(*pose);
}

// Runs the inspect hook for a pose and adds its report to the plan; true (and stop =
// kTargetReached) when the target coverage is reached.
bool TakePose(const PlaneC& plane_c, const InspectHook& hook, const CoverageOptions& options, CoveragePose* pose,
              CoveragePlan* plan) {
  const Clock::time_point start = Clock::now();
  cv::Mat report = hook(*pose);
  pose->inspect_seconds = SecondsSince(start);
  if (report.empty()) {  // the image could not be used (InspectHook)
    pose->failed = true;
    report = cv::Mat::zeros(plane_c.height(), plane_c.width(), CV_8UC1);
  }
  Accumulate(plane_c, report, plan, pose);
  if (plan->final_coverage < options.target_coverage) return false;
  plan->stop = CoverageStop::kTargetReached;
  return true;
}

InspectHook DefaultHook(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                        const InspectableOptions& options) {
  return [&plane_c, &raycaster, &camera, options](const CoveragePose& pose) {
    return InspectedPixels(plane_c, raycaster, camera, pose.cam_from_world, options);
  };
}

CoveragePlan StartPlan(const PlaneC& plane_c, const std::string& method) {
  CoveragePlan plan;
  plan.method = method;
  plan.inspected = cv::Mat::zeros(plane_c.height(), plane_c.width(), CV_8UC1);
  plan.screen_pixels = plane_c.screen_pixels;
  return plan;
}

// Runs a fixed list of poses (the offline baselines) until the list ends or the target
// is reached.
CoveragePlan RunFixedPlan(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                          const CoverageOptions& options, const InspectHook& inspect, const std::string& method,
                          std::vector<CoveragePose> poses) {
  const InspectHook hook = inspect ? inspect : DefaultHook(plane_c, raycaster, camera, options.inspectable);
  CoveragePlan plan = StartPlan(plane_c, method);
  plan.stop = CoverageStop::kMaxIterations;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    CoveragePose pose = std::move(poses[i]);
    pose.iteration = static_cast<int>(i) + 1;
    if (TakePose(plane_c, hook, options, &pose, &plan)) break;
  }
  return plan;
}

cv::Rect ScreenExtent(const PlaneC& plane_c) {
  int x0 = plane_c.width(), y0 = plane_c.height(), x1 = -1, y1 = -1;
  for (int y = 0; y < plane_c.height(); ++y) {
    const std::uint8_t* row = plane_c.screen.ptr<std::uint8_t>(y);
    for (int x = 0; x < plane_c.width(); ++x)
      if (row[x]) {
        x0 = std::min(x0, x), x1 = std::max(x1, x);
        y0 = std::min(y0, y), y1 = std::max(y1, y);
      }
  }
  return x1 < 0 ? cv::Rect() : cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

}  // namespace

Assembly ScreenAssembly(std::shared_ptr<const Mesh> mesh_in_world, const std::string& name) {
  CADINSPECT_CHECK(mesh_in_world != nullptr);
  Assembly assembly;
  assembly.name = name;
  Part part;
  part.name = name;
  part.mesh = std::move(mesh_in_world);
  part.mesh_source = name;
  part.inspect = true;
  assembly.AddPart(std::move(part));
  return assembly;
}

void PlaneCOptions::Check() const {
  if (!(pixel_mm >= 0 && std::isfinite(pixel_mm))) throw InputError("<options>", "pixel_mm", "expected >= 0 (0: automatic)");
  if (!(long_side_px >= 8 && long_side_px <= 20000))
    throw InputError("<options>", "long_side_px", "expected 8 <= long_side_px <= 20000");
  if (!(margin_px >= 0 && margin_px <= 1000)) throw InputError("<options>", "margin_px", "expected 0 <= margin_px <= 1000");
}

void InspectableOptions::Check() const {
  if (!(t1 >= 0 && t1 <= 2)) throw InputError("<options>", "t1", "expected 0 <= t1 <= 2");
  if (!(image_margin_px >= 0)) throw InputError("<options>", "image_margin_px", "expected >= 0");
  if (!(occlusion_epsilon_mm >= 0 && std::isfinite(occlusion_epsilon_mm)))
    throw InputError("<options>", "occlusion_epsilon_mm", "expected a finite value >= 0");
}

void CoverageOptions::Check() const {
  plane_c.Check();
  inspectable.Check();
  if (!(window_px >= 1)) throw InputError("<options>", "window_px", "expected >= 1");
  if (!(camera_distance_mm > 0 && std::isfinite(camera_distance_mm)))
    throw InputError("<options>", "camera_distance_mm", "expected > 0");
  if (!(target_coverage > 0 && target_coverage <= 1))
    throw InputError("<options>", "target_coverage", "expected 0 < target_coverage <= 1");
  if (!(min_gain >= 0 && min_gain <= 1)) throw InputError("<options>", "min_gain", "expected 0 <= min_gain <= 1");
  if (!(max_iterations >= 1)) throw InputError("<options>", "max_iterations", "expected >= 1");
  if (!(max_failed_poses >= 0)) throw InputError("<options>", "max_failed_poses", "expected >= 0");
}

void GridPlanOptions::Check() const {
  if (!(spacing_mm > 0 && std::isfinite(spacing_mm))) throw InputError("<options>", "spacing_mm", "expected > 0");
}

void BlockPlanOptions::Check() const {
  if (!(blocks >= 1 && blocks <= 10000)) throw InputError("<options>", "blocks", "expected 1 <= blocks <= 10000");
}

std::string ToString(CoverageStop stop) {
  switch (stop) {
    case CoverageStop::kTargetReached: return "target_reached";
    case CoverageStop::kNoGain: return "no_gain";
    case CoverageStop::kGivenUp: return "given_up";
    case CoverageStop::kMaxIterations: return "max_iterations";
    case CoverageStop::kNothingLeft: return "nothing_left";
  }
  return "unknown";
}

PlaneC ProjectToPlaneC(const Raycaster& raycaster, const CoverageScreen& screen, const PlaneCOptions& options) {
  options.Check();
  if (screen.part < 0 || screen.part >= raycaster.part_count())
    throw InputError("<screen>", "part", "expected a part index below " + std::to_string(raycaster.part_count()));
  const std::span<const Triangle> triangles = raycaster.part_triangles(screen.part);
  const float* vertices = raycaster.part_world_vertices(screen.part);
  PlaneC plane_c;
  plane_c.part = screen.part;
  if (!screen.triangles.empty()) {
    plane_c.in_screen.assign(triangles.size(), 0);
    for (const int t : screen.triangles) {
      if (t < 0 || static_cast<std::size_t>(t) >= triangles.size())
        throw InputError("<screen>", "triangles", "expected triangle indices below " + std::to_string(triangles.size()));
      plane_c.in_screen[t] = 1;
    }
  }
  auto vertex = [&](std::uint32_t i) {
    return Eigen::Vector3d(vertices[3 * i], vertices[3 * i + 1], vertices[3 * i + 2]);
  };
  // World face normals (unit) and areas, from the vertices Embree holds.
  std::vector<Eigen::Vector3d> face_normal(triangles.size(), Eigen::Vector3d::Zero());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  double area = 0;
  Eigen::AlignedBox3d box;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const Eigen::Vector3d a = vertex(triangles[t][0]), b = vertex(triangles[t][1]), c = vertex(triangles[t][2]);
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double twice = cross.norm();
    if (twice > 0) face_normal[t] = cross / twice;
    if (!plane_c.InScreen(static_cast<int>(t))) continue;
    area += 0.5 * twice;
    sum += 0.5 * cross;
    scatter += 0.5 * twice * face_normal[t] * face_normal[t].transpose();
    box.extend(a);
    box.extend(b);
    box.extend(c);
  }
  if (!(area > 0)) throw InputError("<screen>", "triangles", "expected a screen with a non-zero area");

  Eigen::Vector3d d = screen.normal_in_world;
  if (d.norm() > 0) {
    d.normalize();
  } else if (sum.norm() >= 0.3 * area) {
    d = sum.normalized();
  } else {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
    d = solver.eigenvectors().col(2).normalized();
    const double sign = std::abs(d.z()) > 1e-9 ? d.z() : (std::abs(d.y()) > 1e-9 ? d.y() : d.x());
    if (sign < 0) d = -d;
  }
  plane_c.normal_in_world = d;
  const Eigen::Vector3d up = std::abs(d.z()) > 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d centre = box.center();
  const double reach = box.diagonal().norm() + 10.0;
  const Rigid3 view = Rigid3::LookAt(centre + reach * d, centre, up);
  const Rigid3 world_from_view = view.Inverse();
  plane_c.right_in_world = world_from_view.Rotate(Eigen::Vector3d::UnitX());
  plane_c.down_in_world = world_from_view.Rotate(Eigen::Vector3d::UnitY());

  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    if (!plane_c.InScreen(static_cast<int>(t))) continue;
    for (const std::uint32_t i : triangles[t]) {
      const Eigen::Vector3d p = view * vertex(i);
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
  }
  const Eigen::Vector2d extent = hi - lo;
  const double pixel_mm = options.pixel_mm > 0 ? options.pixel_mm : std::max(extent.maxCoeff(), 1e-6) / options.long_side_px;
  const int width = static_cast<int>(std::ceil(extent.x() / pixel_mm)) + 1 + 2 * options.margin_px;
  const int height = static_cast<int>(std::ceil(extent.y() / pixel_mm)) + 1 + 2 * options.margin_px;
  if (static_cast<double>(width) * height > 1e8)
    throw InputError("<options>", "pixel_mm", "expected at most 1e8 plane-C pixels");
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  const double f = 1.0 / pixel_mm;
  plane_c.pixel_mm = pixel_mm;
  plane_c.camera = Camera::Telecentric(width, height, f, f, 0.5 * (width - 1) - f * mid.x(), 0.5 * (height - 1) - f * mid.y());
  plane_c.cam_from_world = view;

  RenderOptions render;
  render.normal = false;
  render.shaded = false;
  render.only_parts = {screen.part};
  const RenderBuffers buffers = Render(raycaster, plane_c.camera, view, render);

  plane_c.screen = cv::Mat::zeros(height, width, CV_8UC1);
  plane_c.point_in_world = cv::Mat(height, width, CV_32FC3, cv::Scalar::all(0));
  plane_c.normal_in_world_px = cv::Mat(height, width, CV_32FC3, cv::Scalar::all(0));
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const int t = buffers.triangle_id.at<int>(y, x);
      if (buffers.part_id.at<int>(y, x) != screen.part || t < 0 || !plane_c.InScreen(t)) continue;
      const Ray3 ray = plane_c.camera.Unproject(Eigen::Vector2d(x, y));
      const Eigen::Vector3d point = world_from_view * (ray.origin + static_cast<double>(buffers.depth.at<float>(y, x)) * ray.direction);
      Eigen::Vector3d n = face_normal[t];
      if (n.dot(d) < 0) n = -n;
      plane_c.screen.at<std::uint8_t>(y, x) = 1;
      plane_c.point_in_world.at<cv::Vec3f>(y, x) = cv::Vec3f(point.x(), point.y(), point.z());
      plane_c.normal_in_world_px.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
      ++plane_c.screen_pixels;
    }
  if (plane_c.screen_pixels == 0) throw InputError("<screen>", "triangles", "expected a screen seen on plane C");
  return plane_c;
}

cv::Mat InspectedPixels(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                        const Rigid3& cam_from_world, const InspectableOptions& options) {
  options.Check();
  const Eigen::Vector3d axis = cam_from_world.rotation().transpose() * Eigen::Vector3d::UnitZ();
  std::vector<int> candidates;
  for (int y = 0; y < plane_c.height(); ++y)
    for (int x = 0; x < plane_c.width(); ++x) {
      if (!plane_c.screen.at<std::uint8_t>(y, x)) continue;
      if (!NormalPasses(-PixelNormal(plane_c, x, y).dot(axis), options)) continue;
      Eigen::Vector2d pixel;
      if (!camera.Project(cam_from_world * PixelPoint(plane_c, x, y), &pixel) ||
          !camera.IsInside(pixel, options.image_margin_px))
        continue;
      candidates.push_back(y * plane_c.width() + x);
    }
  const std::vector<std::uint8_t> visible =
      VisibleFromCamera(plane_c, raycaster, camera, cam_from_world, candidates, options.occlusion_epsilon_mm);
  cv::Mat mask = cv::Mat::zeros(plane_c.height(), plane_c.width(), CV_8UC1);
  for (std::size_t i = 0; i < candidates.size(); ++i)
    if (visible[i]) mask.at<std::uint8_t>(candidates[i] / plane_c.width(), candidates[i] % plane_c.width()) = 1;
  return mask;
}

cv::Mat InspectableImageMask(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                             const Rigid3& cam_from_world, const InspectableOptions& options) {
  options.Check();
  RenderOptions render;
  render.depth = false;
  render.shaded = false;
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, render);
  cv::Mat mask = cv::Mat::zeros(camera.height(), camera.width(), CV_8UC1);
  for (int y = 0; y < camera.height(); ++y)
    for (int x = 0; x < camera.width(); ++x) {
      const int t = buffers.triangle_id.at<int>(y, x);
      if (buffers.part_id.at<int>(y, x) != plane_c.part || t < 0 || !plane_c.InScreen(t)) continue;
      // The normal faces the camera: its cosine to the reversed axis is -n.z.
      if (NormalPasses(-buffers.normal.at<cv::Vec3f>(y, x)[2], options)) mask.at<std::uint8_t>(y, x) = 1;
    }
  return mask;
}

cv::Mat PlaneCPixelsInImageMask(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                                const Rigid3& cam_from_world, const cv::Mat& image_mask,
                                const InspectableOptions& options) {
  options.Check();
  CADINSPECT_CHECK(image_mask.type() == CV_8UC1 && image_mask.cols == camera.width() &&
                   image_mask.rows == camera.height())
      << "image_mask must be CV_8U of the camera's size";
  std::vector<int> candidates;
  for (int y = 0; y < plane_c.height(); ++y)
    for (int x = 0; x < plane_c.width(); ++x) {
      if (!plane_c.screen.at<std::uint8_t>(y, x)) continue;
      Eigen::Vector2d pixel;
      if (!camera.Project(cam_from_world * PixelPoint(plane_c, x, y), &pixel) ||
          !camera.IsInside(pixel, options.image_margin_px))
        continue;
      const int u = std::clamp(static_cast<int>(std::lround(pixel.x())), 0, camera.width() - 1);
      const int v = std::clamp(static_cast<int>(std::lround(pixel.y())), 0, camera.height() - 1);
      if (image_mask.at<std::uint8_t>(v, u)) candidates.push_back(y * plane_c.width() + x);
    }
  const std::vector<std::uint8_t> visible =
      VisibleFromCamera(plane_c, raycaster, camera, cam_from_world, candidates, options.occlusion_epsilon_mm);
  cv::Mat mask = cv::Mat::zeros(plane_c.height(), plane_c.width(), CV_8UC1);
  for (std::size_t i = 0; i < candidates.size(); ++i)
    if (visible[i]) mask.at<std::uint8_t>(candidates[i] / plane_c.width(), candidates[i] % plane_c.width()) = 1;
  return mask;
}

WindowChoice SelectWindow(const cv::Mat& screen, const cv::Mat& inspected, int window_px, WindowGrowth growth) {
  CADINSPECT_CHECK(screen.type() == CV_8UC1 && inspected.type() == CV_8UC1 && screen.size() == inspected.size());
  CADINSPECT_CHECK_GE(window_px, 1);
  cv::Mat grey;
  cv::bitwise_and(screen != 0, inspected == 0, grey);
  const Integral inspected_sum(inspected);
  const Integral grey_sum(grey);
  const int width = screen.cols, height = screen.rows;
  WindowChoice best;
  for (int ty = 0; ty < height; ty += window_px)
    for (int tx = 0; tx < width; tx += window_px) {
      ++best.windows;
      int x0 = tx, y0 = ty, x1 = std::min(tx + window_px, width), y1 = std::min(ty + window_px, height);
      if (inspected_sum.Sum(x0, y0, x1, y1) == 0) {
        if (growth == WindowGrowth::kPerSide) {
          bool moved = true;
          while (moved) {
            moved = false;
            if (x0 > 0 && inspected_sum.Sum(x0 - 1, y0, x0, y1) == 0) --x0, moved = true;
            if (x1 < width && inspected_sum.Sum(x1, y0, x1 + 1, y1) == 0) ++x1, moved = true;
            if (y0 > 0 && inspected_sum.Sum(x0, y0 - 1, x1, y0) == 0) --y0, moved = true;
            if (y1 < height && inspected_sum.Sum(x0, y1, x1, y1 + 1) == 0) ++y1, moved = true;
          }
        } else {
          while (true) {
            const int nx0 = std::max(x0 - 1, 0), ny0 = std::max(y0 - 1, 0);
            const int nx1 = std::min(x1 + 1, width), ny1 = std::min(y1 + 1, height);
            if ((nx0 == x0 && ny0 == y0 && nx1 == x1 && ny1 == y1) || inspected_sum.Sum(nx0, ny0, nx1, ny1) > 0) break;
            x0 = nx0, y0 = ny0, x1 = nx1, y1 = ny1;
          }
        }
      }
      const int count = grey_sum.Sum(x0, y0, x1, y1);
      if (count > best.uninspected_px) {
        best.found = true;
        best.uninspected_px = count;
        best.rect = cv::Rect(x0, y0, x1 - x0, y1 - y0);
      }
    }
  return best;
}

CoveragePlan PlanCoverage(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                          const CoverageOptions& options, const InspectHook& inspect) {
  options.Check();
  const InspectHook hook = inspect ? inspect : DefaultHook(plane_c, raycaster, camera, options.inspectable);
  CoveragePlan plan = StartPlan(plane_c, "robocam");
  plan.stop = CoverageStop::kMaxIterations;
  // Windows whose image could not be used are given up: the next window is chosen as if
  // they were inspected, but they do not count as coverage.
  cv::Mat given_up = cv::Mat::zeros(plane_c.height(), plane_c.width(), CV_8UC1);
  int failures = 0;
  for (int k = 1; k <= options.max_iterations; ++k) {
    const Clock::time_point start = Clock::now();
    const cv::Mat done = failures > 0 ? cv::Mat(plan.inspected | given_up) : plan.inspected;
    const WindowChoice window = SelectWindow(plane_c.screen, done, options.window_px, options.growth);
    if (!window.found) {
      plan.stop = failures > 0 ? CoverageStop::kGivenUp : CoverageStop::kNothingLeft;
      break;
    }
    CoveragePose pose;
    pose.iteration = k;
    pose.window = window.rect;
    pose.window_uninspected_px = window.uninspected_px;
    const bool aimed = AimAtRect(plane_c, raycaster, window.rect, Uninspected(plane_c, done), &pose);
    CADINSPECT_CHECK(aimed) << "a window with grey pixels has a grey pixel";
    pose.cam_from_world = PoseLookingAt(plane_c, pose.target_in_world, pose.normal_in_world, options.camera_distance_mm);
    pose.plan_seconds = SecondsSince(start);
    if (TakePose(plane_c, hook, options, &pose, &plan)) break;
    if (plan.poses.back().failed) {
      // Give up the window near where the camera aimed (at most 4W x 4W of it: the first
      // window is the whole screen, and the rest of it may well be reachable).
      const int half = 2 * options.window_px;
      const cv::Rect near_aim =
          cv::Rect(pose.aim_px.x() - half, pose.aim_px.y() - half, 2 * half + 1, 2 * half + 1) & window.rect;
      given_up(near_aim) |= plane_c.screen(near_aim);
      if (++failures > options.max_failed_poses) {
        plan.stop = CoverageStop::kGivenUp;
        break;
      }
      continue;
    }
    if (static_cast<double>(pose.newly_inspected_px) < options.min_gain * plane_c.screen_pixels) {
      plan.stop = CoverageStop::kNoGain;
      break;
    }
  }
  return plan;
}

CoveragePlan PlanExhaustiveGrid(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                                const CoverageOptions& options, const GridPlanOptions& grid,
                                const InspectHook& inspect) {
  options.Check();
  grid.Check();
  const Clock::time_point start = Clock::now();
  const cv::Rect extent = ScreenExtent(plane_c);
  const double spacing_px = grid.spacing_mm / plane_c.pixel_mm;
  const int cols = std::max(1, static_cast<int>(std::ceil(extent.width / spacing_px - 1e-9)));
  const int rows = std::max(1, static_cast<int>(std::ceil(extent.height / spacing_px - 1e-9)));
  // The grid is centred on the extent.
  const double x_first = extent.x + 0.5 * (extent.width - 1) - 0.5 * (cols - 1) * spacing_px;
  const double y_first = extent.y + 0.5 * (extent.height - 1) - 0.5 * (rows - 1) * spacing_px;
  const cv::Rect raster(0, 0, plane_c.width(), plane_c.height());
  std::vector<CoveragePose> poses;
  for (int r = rows - 1, pass = 0; r >= 0; --r, ++pass) {
    for (int i = 0; i < cols; ++i) {
      const int c = pass % 2 == 0 ? i : cols - 1 - i;
      const double cx = x_first + c * spacing_px, cy = y_first + r * spacing_px;
      const int x0 = static_cast<int>(std::floor(cx - 0.5 * spacing_px + 0.5));
      const int y0 = static_cast<int>(std::floor(cy - 0.5 * spacing_px + 0.5));
      const int side = std::max(1, static_cast<int>(std::lround(spacing_px)));
      const cv::Rect cell = cv::Rect(x0, y0, side, side) & raster;
      if (cell.empty()) continue;
      CoveragePose pose;
      pose.window = cell;
      if (!AimAtRect(plane_c, raycaster, cell, plane_c.screen, &pose)) continue;
      const Eigen::Vector3d look = grid.follow_surface_normal ? pose.normal_in_world : plane_c.normal_in_world;
      pose.cam_from_world = PoseLookingAt(plane_c, pose.target_in_world, look, options.camera_distance_mm);
      poses.push_back(std::move(pose));
    }
  }
  const double seconds = SecondsSince(start) / std::max<std::size_t>(poses.size(), 1);
  for (CoveragePose& pose : poses) pose.plan_seconds = seconds;
  return RunFixedPlan(plane_c, raycaster, camera, options, inspect, "exhaustive_grid", std::move(poses));
}

CoveragePlan PlanOfflineBlocks(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                               const CoverageOptions& options, const BlockPlanOptions& blocks,
                               const InspectHook& inspect) {
  options.Check();
  blocks.Check();
  const Clock::time_point start = Clock::now();
  const cv::Rect extent = ScreenExtent(plane_c);
  // rows x cols = blocks with blocks as square as possible.
  int rows = 1;
  double best = std::numeric_limits<double>::infinity();
  for (int r = 1; r <= blocks.blocks; ++r) {
    if (blocks.blocks % r != 0) continue;
    const int c = blocks.blocks / r;
    const double aspect = std::abs(std::log((static_cast<double>(extent.width) / c) / (static_cast<double>(extent.height) / r)));
    if (aspect < best - 1e-12) {
      best = aspect;
      rows = r;
    }
  }
  const int cols = blocks.blocks / rows;
  std::vector<CoveragePose> poses;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int x0 = extent.x + static_cast<int>(static_cast<long long>(c) * extent.width / cols);
      const int x1 = extent.x + static_cast<int>(static_cast<long long>(c + 1) * extent.width / cols);
      const int y0 = extent.y + static_cast<int>(static_cast<long long>(r) * extent.height / rows);
      const int y1 = extent.y + static_cast<int>(static_cast<long long>(r + 1) * extent.height / rows);
      const cv::Rect block(x0, y0, x1 - x0, y1 - y0);
      if (block.empty()) continue;
      CoveragePose pose;
      pose.window = block;
      if (!AimAtRect(plane_c, raycaster, block, plane_c.screen, &pose)) continue;
      pose.cam_from_world = PoseLookingAt(plane_c, pose.target_in_world, pose.normal_in_world, options.camera_distance_mm);
      poses.push_back(std::move(pose));
    }
  const double seconds = SecondsSince(start) / std::max<std::size_t>(poses.size(), 1);
  for (CoveragePose& pose : poses) pose.plan_seconds = seconds;
  return RunFixedPlan(plane_c, raycaster, camera, options, inspect, "offline_blocks", std::move(poses));
}

}  // namespace cadinspect
