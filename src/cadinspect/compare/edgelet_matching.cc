#include "cadinspect/compare/edgelet_matching.h"

#include <cmath>
#include <numbers>
#include <optional>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/rounding.h"

namespace cadinspect {
namespace {

bool IsContextEdge(const ContextSample& a, const ContextSample& b, double cos_crease, double depth_jump_rel) {
  if (a.part != b.part) return true;
  if (a.part < 0) return false;  // background on both sides
  const double z = std::max(a.depth, b.depth);
  if (std::abs(a.depth - b.depth) > depth_jump_rel * z) return true;
  return a.normal.dot(b.normal) < cos_crease;
}

bool CrossesContextEdge(const std::vector<ContextSample>& samples, const FilterOptions& options) {
  const double cos_crease = std::cos(options.crease_deg * std::numbers::pi / 180.0);
  for (std::size_t i = 1; i < samples.size(); ++i)
    if (IsContextEdge(samples[i - 1], samples[i], cos_crease, options.depth_jump_rel)) return true;
  return false;
}

// Visibility of each in-image edgelet: no surface between the camera and the point.
std::vector<EdgeletStatus> Visibility(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                                      const std::vector<ProjectedEdgelet>& edgelets, const FilterOptions& options) {
  std::vector<EdgeletStatus> status(edgelets.size(), EdgeletStatus::kOutside);
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  std::vector<Ray3> rays;
  std::vector<std::size_t> index;
  std::vector<float> limits;
  for (std::size_t i = 0; i < edgelets.size(); ++i) {
    if (!edgelets[i].in_image) continue;
    double distance = 0;
    rays.push_back(RayToPoint(camera, world_from_cam, raycaster, edgelets[i].point_in_world, &distance));
    limits.push_back(static_cast<float>(VisibilityLimit(distance, options)));
    index.push_back(i);
  }
  // One query per distinct limit is wasteful: cast first hits and compare.
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  for (std::size_t k = 0; k < rays.size(); ++k)
    status[index[k]] = hits[k].hit() && hits[k].distance < limits[k] ? EdgeletStatus::kHidden : EdgeletStatus::kConsidered;
  return status;
}

void CheckSampler(const ContextSampler* context, int element, const Rigid3& cam_from_world) {
  CADINSPECT_CHECK(!context || (context->element() == element &&
                                (context->cam_from_world().matrix() - cam_from_world.matrix()).cwiseAbs().maxCoeff() < 1e-9))
      << "a context sampler of the element filtered, in this view";
}

// Marks the considered edgelets whose search line crosses an edge of the context.
// context: the element's kept samples in this view, or null to cast the rays once.
std::vector<EdgeletStatus> MarkParasitic(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                                         int element, const ContextSampler* context,
                                         const std::vector<ProjectedEdgelet>& edgelets, double search_half_length_px,
                                         const FilterOptions& options, std::vector<EdgeletStatus> status);

}  // namespace

Ray3 RayToPoint(const Camera& camera, const Rigid3& world_from_cam, const Raycaster& raycaster,
                const Eigen::Vector3d& p, double* distance) {
  Eigen::Vector3d origin, direction;
  if (camera.model() == CameraModel::kTelecentric) {
    direction = world_from_cam.Rotate(Eigen::Vector3d::UnitZ());
    const double back = (raycaster.world_bounds().diagonal().norm() + 1.0) + (p - world_from_cam.translation()).norm();
    origin = p - back * direction;
  } else {
    origin = world_from_cam.translation();
    direction = (p - origin).normalized();
  }
  *distance = (p - origin).norm();
  return {origin, direction};
}

Ray3 PixelRay(const Camera& camera, const Rigid3& world_from_cam, const Raycaster& raycaster,
              const Eigen::Vector2i& pixel) {
  const Ray3 in_cam = camera.Unproject(pixel.cast<double>());
  Ray3 ray{world_from_cam * in_cam.origin, world_from_cam.Rotate(in_cam.direction)};
  if (camera.model() == CameraModel::kTelecentric) {
    const double back = raycaster.world_bounds().diagonal().norm() + 1.0 +
                        (raycaster.world_bounds().center() - world_from_cam.translation()).norm();
    ray.origin -= back * ray.direction;
  }
  return ray;
}

double VisibilityLimit(double distance, const FilterOptions& options) {
  return distance - std::max(options.visibility_tolerance_mm, options.visibility_tolerance_rel * distance);
}

Eigen::Vector2d SampleGradient(const ImageEdges& edges, double x, double y) {
  const int width = edges.gx.cols, height = edges.gx.rows;
  x = std::clamp(x, 0.0, width - 1.0);
  y = std::clamp(y, 0.0, height - 1.0);
  const int x0 = std::min(static_cast<int>(x), width - 2 < 0 ? 0 : width - 2);
  const int y0 = std::min(static_cast<int>(y), height - 2 < 0 ? 0 : height - 2);
  const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  const double fx = x - x0, fy = y - y0;
  auto bilinear = [&](const cv::Mat& m) {
    return (1 - fy) * ((1 - fx) * m.at<float>(y0, x0) + fx * m.at<float>(y0, x1)) +
           fy * ((1 - fx) * m.at<float>(y1, x0) + fx * m.at<float>(y1, x1));
  };
  return {bilinear(edges.gx), bilinear(edges.gy)};
}

void MatchOptions::Check() const {
  if (!(search_half_length_px >= 1 && search_half_length_px <= 200))
    throw InputError("<options>", "search_half_length_px", "expected 1..200 px");
  if (!(max_orientation_deg > 0 && max_orientation_deg <= 90))
    throw InputError("<options>", "max_orientation_deg", "expected 0 < angle <= 90");
  if (!(weight_sigma_px > 0)) throw InputError("<options>", "weight_sigma_px", "expected > 0");
}

void FilterOptions::Check() const {
  if (!(visibility_tolerance_mm >= 0 && visibility_tolerance_rel >= 0))
    throw InputError("<options>", "visibility_tolerance", "expected >= 0");
  if (!(depth_jump_rel > 0)) throw InputError("<options>", "depth_jump_rel", "expected > 0");
  if (!(crease_deg > 0 && crease_deg < 180)) throw InputError("<options>", "crease_deg", "expected 0..180");
  if (!(image_margin_px >= 0)) throw InputError("<options>", "image_margin_px", "expected >= 0");
}

std::vector<ProjectedEdgelet> ProjectEdgelets(const std::vector<Edgelet>& edgelets, const Rigid3& world_from_part,
                                              const Camera& camera, const Rigid3& cam_from_world,
                                              const FilterOptions& options) {
  std::vector<ProjectedEdgelet> out(edgelets.size());
  const Rigid3 cam_from_part = cam_from_world * world_from_part;
  for (std::size_t i = 0; i < edgelets.size(); ++i) {
    const Eigen::Vector3d p = edgelets[i].point.cast<double>();
    const Eigen::Vector3d d = edgelets[i].direction.cast<double>();
    ProjectedEdgelet& e = out[i];
    e.point_in_world = world_from_part * p;
    const Eigen::Vector3d p_cam = cam_from_part * p;
    // A short step along the edge gives its image direction (through the distortion).
    const double step = 0.05;
    Eigen::Vector2d a, b;
    if (!camera.Project(p_cam, &e.pixel) || !camera.Project(cam_from_part * (p - step * d), &a) ||
        !camera.Project(cam_from_part * (p + step * d), &b))
      continue;
    const Eigen::Vector2d u = b - a;
    if (u.norm() < 1e-9) continue;  // the edge points at the camera
    const Eigen::Vector2d un = u.normalized();
    e.normal = Eigen::Vector2d(-un.y(), un.x());
    e.in_image = camera.IsInside(e.pixel, options.image_margin_px);
  }
  return out;
}

void SearchLinePixels(const ProjectedEdgelet& edgelet, double half_length_px, int width, int height,
                      std::vector<Eigen::Vector2i>* pixels) {
  pixels->clear();
  const int n = static_cast<int>(std::floor(half_length_px));
  for (int k = -n; k <= n; ++k) {
    const Eigen::Vector2d q = edgelet.pixel + k * edgelet.normal;
    const int x = static_cast<int>(RoundHalfAway(q.x())), y = static_cast<int>(RoundHalfAway(q.y()));
    if (x < 0 || y < 0 || x >= width || y >= height) continue;
    if (!pixels->empty() && pixels->back() == Eigen::Vector2i(x, y)) continue;
    pixels->emplace_back(x, y);
  }
}

std::vector<EdgeletStatus> FilterEdgelets(const Raycaster& raycaster, const Camera& camera,
                                          const Rigid3& cam_from_world, int element,
                                          const std::vector<ProjectedEdgelet>& edgelets,
                                          double search_half_length_px, const FilterOptions& options,
                                          const ContextSampler* context) {
  options.Check();
  CheckSampler(context, element, cam_from_world);
  std::vector<EdgeletStatus> status = Visibility(raycaster, camera, cam_from_world, edgelets, options);
  return MarkParasitic(raycaster, camera, cam_from_world, element, context, edgelets, search_half_length_px, options,
                       std::move(status));
}

std::vector<EdgeletStatus> FilterEdgeletsAtPose(const Raycaster& raycaster, const Camera& camera,
                                                const Rigid3& cam_from_world, int element,
                                                const Rigid3& moved_from_nominal,
                                                const std::vector<ProjectedEdgelet>& edgelets,
                                                double search_half_length_px, const FilterOptions& options,
                                                const ContextSampler* context) {
  options.Check();
  CheckSampler(context, element, cam_from_world);
  // Visibility: the context through rays that pass through the element, the element's
  // own surface through the same rays mapped back to its nominal placement.
  std::vector<EdgeletStatus> status(edgelets.size(), EdgeletStatus::kOutside);
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  const Rigid3 nominal_from_moved = moved_from_nominal.Inverse();
  std::vector<Ray3> context_rays, own_rays;
  std::vector<std::size_t> index;
  std::vector<float> limits;
  for (std::size_t i = 0; i < edgelets.size(); ++i) {
    if (!edgelets[i].in_image) continue;
    double distance = 0;
    const Ray3 ray = RayToPoint(camera, world_from_cam, raycaster, edgelets[i].point_in_world, &distance);
    context_rays.push_back(ray);
    own_rays.push_back({nominal_from_moved * ray.origin, nominal_from_moved.Rotate(ray.direction)});
    limits.push_back(static_cast<float>(VisibilityLimit(distance, options)));
    index.push_back(i);
  }
  RayQuery context_query, own_query;
  context_query.hidden_parts = {element};
  own_query.only_parts = {element};
  const std::vector<RayHit> context_hits = raycaster.Cast(context_rays, context_query);
  const std::vector<RayHit> own_hits = raycaster.Cast(own_rays, own_query);
  for (std::size_t k = 0; k < index.size(); ++k) {
    const bool hidden = (context_hits[k].hit() && context_hits[k].distance < limits[k]) ||
                        (own_hits[k].hit() && own_hits[k].distance < limits[k]);
    status[index[k]] = hidden ? EdgeletStatus::kHidden : EdgeletStatus::kConsidered;
  }
  return MarkParasitic(raycaster, camera, cam_from_world, element, context, edgelets, search_half_length_px, options,
                       std::move(status));
}

namespace {

std::vector<EdgeletStatus> MarkParasitic(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                                         int element, const ContextSampler* context,
                                         const std::vector<ProjectedEdgelet>& edgelets, double search_half_length_px,
                                         const FilterOptions& options, std::vector<EdgeletStatus> status) {
  if (search_half_length_px < 1) return status;  // a line of one pixel crosses no edge
  std::optional<ContextSampler> once;
  if (!context) context = &once.emplace(raycaster, camera, cam_from_world, element, /*keep=*/false);
  // The context (the element hidden) at every search-line pixel of the considered edgelets.
  std::vector<Eigen::Vector2i> pixels, line_pixels;
  std::vector<std::size_t> line_start, line_edgelet;
  for (std::size_t i = 0; i < edgelets.size(); ++i) {
    if (status[i] != EdgeletStatus::kConsidered) continue;
    SearchLinePixels(edgelets[i], search_half_length_px, camera.width(), camera.height(), &line_pixels);
    line_start.push_back(pixels.size());
    line_edgelet.push_back(i);
    pixels.insert(pixels.end(), line_pixels.begin(), line_pixels.end());
  }
  line_start.push_back(pixels.size());
  std::vector<ContextSample> all;
  context->Sample(pixels, &all);
  std::vector<ContextSample> samples;
  for (std::size_t l = 0; l + 1 < line_start.size(); ++l) {
    samples.assign(all.begin() + static_cast<std::ptrdiff_t>(line_start[l]),
                   all.begin() + static_cast<std::ptrdiff_t>(line_start[l + 1]));
    if (CrossesContextEdge(samples, options)) status[line_edgelet[l]] = EdgeletStatus::kParasitic;
  }
  return status;
}

}  // namespace

std::vector<EdgeletStatus> FilterEdgeletsDense(const Raycaster& raycaster, const Camera& camera,
                                               const Rigid3& cam_from_world, int element,
                                               const std::vector<ProjectedEdgelet>& edgelets,
                                               const RenderBuffers& context, double search_half_length_px,
                                               const FilterOptions& options) {
  options.Check();
  CADINSPECT_CHECK(!context.depth.empty() && !context.part_id.empty() && !context.normal.empty())
      << "the dense filter needs the context's depth, part id and normal";
  std::vector<EdgeletStatus> status = Visibility(raycaster, camera, cam_from_world, edgelets, options);
  const Eigen::Matrix3f world_from_cam_rotation = cam_from_world.Inverse().rotation().cast<float>();
  std::vector<Eigen::Vector2i> pixels;
  std::vector<ContextSample> samples;
  for (std::size_t i = 0; i < edgelets.size(); ++i) {
    if (status[i] != EdgeletStatus::kConsidered) continue;
    SearchLinePixels(edgelets[i], search_half_length_px, camera.width(), camera.height(), &pixels);
    samples.clear();
    for (const auto& px : pixels) {
      ContextSample s;
      s.part = context.part_id.at<int>(px.y(), px.x());
      if (s.part >= 0) {
        s.depth = context.depth.at<float>(px.y(), px.x());
        const cv::Vec3f n = context.normal.at<cv::Vec3f>(px.y(), px.x());
        s.normal = world_from_cam_rotation * Eigen::Vector3f(n[0], n[1], n[2]);
      }
      samples.push_back(s);
    }
    if (CrossesContextEdge(samples, options)) status[i] = EdgeletStatus::kParasitic;
  }
  (void)element;
  return status;
}

EdgeMatch MatchAlongNormal(const ImageEdges& edges, const ProjectedEdgelet& edgelet, const MatchOptions& options) {
  EdgeMatch best;
  const double cos_max = std::cos(options.max_orientation_deg * std::numbers::pi / 180.0);
  const int n = static_cast<int>(std::floor(options.search_half_length_px));
  const int width = edges.edges.cols, height = edges.edges.rows;
  // Nearest first: 0, +1, -1, +2, -2, ...
  for (int step = 0; step <= 2 * n; ++step) {
    const int k = (step % 2 == 1) ? (step + 1) / 2 : -(step / 2);
    const Eigen::Vector2d q = edgelet.pixel + k * edgelet.normal;
    const int x = static_cast<int>(RoundHalfAway(q.x())), y = static_cast<int>(RoundHalfAway(q.y()));
    if (x < 0 || y < 0 || x >= width || y >= height || !edges.IsEdge(x, y)) continue;
    const double gx = edges.gx.at<float>(y, x), gy = edges.gy.at<float>(y, x);
    const double g = std::hypot(gx, gy);
    if (g <= 0) continue;
    if (std::abs(gx * edgelet.normal.x() + gy * edgelet.normal.y()) / g < cos_max) continue;
    best.found = true;
    // Sub-pixel: the peak of the gradient along the normal, by a parabola through the
    // bilinearly sampled gradient at k - 1, k, k + 1.
    auto along = [&](double t) {
      const Eigen::Vector2d s = edgelet.pixel + t * edgelet.normal;
      return std::abs(SampleGradient(edges, s.x(), s.y()).dot(edgelet.normal));
    };
    const double g0 = along(k - 1.0), g1 = along(k), g2 = along(k + 1.0);
    const double curvature = g0 - 2 * g1 + g2;
    double offset = k;
    if (curvature < 0 && g1 >= g0 && g1 >= g2) offset += std::clamp(0.5 * (g0 - g2) / curvature, -0.5, 0.5);
    best.offset_px = offset;
    best.weight = std::exp(-0.5 * offset * offset / (options.weight_sigma_px * options.weight_sigma_px));
    return best;
  }
  return best;
}

}  // namespace cadinspect
