#include "cadinspect/localize/photometric_term.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>
#include <cmath>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// Bilinear sample of an 8-bit image at (x, y), pixel centres at integers; false outside.
bool Sample8(const cv::Mat& image, double x, double y, float* value) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows) return false;
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const std::uint8_t* r0 = image.ptr<std::uint8_t>(y0);
  const std::uint8_t* r1 = image.ptr<std::uint8_t>(y0 + 1);
  *value =
      (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
  return true;
}

// The grey level and its central differences at (x, y), sampled where needed (a frame's
// few thousand points cost less than its whole gradient images).
bool SampleWithGradient(const cv::Mat& image, double x, double y, float* value, float* gx,
                        float* gy) {
  float left = 0, right = 0, up = 0, down = 0;
  if (!Sample8(image, x, y, value) || !Sample8(image, x - 1, y, &left) ||
      !Sample8(image, x + 1, y, &right) || !Sample8(image, x, y - 1, &up) ||
      !Sample8(image, x, y + 1, &down))
    return false;
  *gx = 0.5f * (right - left);
  *gy = 0.5f * (down - up);
  return true;
}

Camera LevelCamera(const Camera& camera, int level) {
  return level == 0 ? camera : camera.Scaled(std::pow(0.5, level));
}

}  // namespace

void PhotometricOptions::Check() const {
  if (!(weight >= 0)) throw InputError("<options>", "photometric_weight", "expected >= 0 (0: off)");
  if (max_points < 1) throw InputError("<options>", "photometric_max_points", "expected >= 1");
  if (!(min_gradient > 0))
    throw InputError("<options>", "photometric_min_gradient", "expected > 0 grey levels a pixel");
  if (cell_px < 1) throw InputError("<options>", "photometric_cell_px", "expected >= 1 px");
  if (!(border_px >= 1)) throw InputError("<options>", "photometric_border_px", "expected >= 1 px");
  if (!(max_depth_step > 0))
    throw InputError("<options>", "photometric_max_depth_step", "expected > 0");
  if (min_points < 6) throw InputError("<options>", "photometric_min_points", "expected >= 6");
  if (!(min_scale > 0))
    throw InputError("<options>", "photometric_min_scale", "expected > 0 grey levels");
  if (!(keyframe_deg > 0) || !(keyframe_mm > 0))
    throw InputError("<options>", "photometric_keyframe_deg", "expected > 0 deg and > 0 mm");
  if (!(keyframe_visible_share >= 0 && keyframe_visible_share <= 1))
    throw InputError("<options>", "photometric_keyframe_visible_share", "expected 0..1");
  if (levels < 1 || levels > 6)
    throw InputError("<options>", "photometric_levels", "expected 1..6");
}

PhotometricTemplate BuildPhotometricTemplate(const std::vector<cv::Mat>& pyramid,
                                             const Eigen::AlignedBox3d& box_in_world,
                                             const Camera& camera, const Rigid3& cam_from_world,
                                             const Raycaster& raycaster,
                                             const PhotometricOptions& options) {
  options.Check();
  CADINSPECT_CHECK(!pyramid.empty() && pyramid[0].type() == CV_8UC1 &&
                   pyramid[0].cols == camera.width() && pyramid[0].rows == camera.height())
      << "an 8-bit grey pyramid of the camera's size";
  PhotometricTemplate keyframe;
  keyframe.cam_from_world = cam_from_world;
  // Only where the assembly can be: its box projected at the pose (the scan's cost is
  // the area it looks at).
  cv::Rect area(0, 0, camera.width(), camera.height());
  Eigen::AlignedBox2d seen;
  if (camera.ProjectBox(box_in_world, cam_from_world, &seen))
    area &= cv::Rect(static_cast<int>(std::floor(seen.min().x())),
                     static_cast<int>(std::floor(seen.min().y())),
                     static_cast<int>(std::ceil(seen.sizes().x())) + 2,
                     static_cast<int>(std::ceil(seen.sizes().y())) + 2);
  // The strongest gradient of each cell (central differences), above the threshold.
  const cv::Mat& grey8 = pyramid[0];
  struct Candidate {
    Eigen::Vector2d pixel;
    float gradient;
  };
  std::vector<Candidate> candidates;
  const int cell = options.cell_px;
  const int margin = static_cast<int>(std::ceil(options.border_px)) + 2;
  const int min_squared =
      static_cast<int>(std::ceil(4 * options.min_gradient * options.min_gradient));  // (2 g)^2
  for (int y0 = std::max(margin, area.y);
       y0 + cell <= std::min(grey8.rows - margin, area.y + area.height); y0 += cell)
    for (int x0 = std::max(margin, area.x);
         x0 + cell <= std::min(grey8.cols - margin, area.x + area.width); x0 += cell) {
      int best_squared = 0, best_x = 0, best_y = 0;
      for (int y = y0; y < y0 + cell; ++y) {
        const std::uint8_t* row = grey8.ptr<std::uint8_t>(y);
        const std::uint8_t* above = grey8.ptr<std::uint8_t>(y - 1);
        const std::uint8_t* below = grey8.ptr<std::uint8_t>(y + 1);
        for (int x = x0; x < x0 + cell; ++x) {
          const int dx = row[x + 1] - row[x - 1], dy = below[x] - above[x];
          const int squared = dx * dx + dy * dy;
          if (squared > best_squared) best_squared = squared, best_x = x, best_y = y;
        }
      }
      if (best_squared >= min_squared)
        candidates.push_back(
            {{best_x, best_y}, 0.5f * std::sqrt(static_cast<float>(best_squared))});
    }
  // Each candidate's ray and its four neighbours' (border_px away): all on the same
  // part, at a near depth, and the surface not seen at grazing.
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  auto ray = [&](const Eigen::Vector2d& pixel) {
    const Ray3 r = camera.Unproject(pixel);
    return Ray3{world_from_cam * r.origin, world_from_cam.Rotate(r.direction).normalized()};
  };
  const double b = options.border_px;
  const std::array<Eigen::Vector2d, 5> offsets = {Eigen::Vector2d(0, 0), Eigen::Vector2d(b, 0),
                                                  Eigen::Vector2d(-b, 0), Eigen::Vector2d(0, b),
                                                  Eigen::Vector2d(0, -b)};
  // The centres first (most miss the parts), then the neighbours of those that hit.
  std::vector<Ray3> centres;
  centres.reserve(candidates.size());
  for (const Candidate& c : candidates) centres.push_back(ray(c.pixel));
  const std::vector<RayHit> centre_hits = raycaster.Cast(centres);
  std::vector<std::size_t> on_parts;
  std::vector<Ray3> around;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const RayHit& hit = centre_hits[i];
    if (!hit.hit() || std::abs(hit.normal_in_world.cast<double>().dot(centres[i].direction)) < 0.2)
      continue;
    on_parts.push_back(i);
    for (std::size_t k = 1; k < offsets.size(); ++k)
      around.push_back(ray(candidates[i].pixel + offsets[k]));
  }
  const std::vector<RayHit> around_hits = raycaster.Cast(around);
  std::vector<std::pair<float, std::size_t>> kept;  // (gradient, candidate)
  for (std::size_t j = 0; j < on_parts.size(); ++j) {
    const std::size_t i = on_parts[j];
    const RayHit& centre = centre_hits[i];
    bool inside = true;
    for (std::size_t k = 0; k + 1 < offsets.size() && inside; ++k) {
      const RayHit& n = around_hits[j * (offsets.size() - 1) + k];
      inside = n.part == centre.part &&
               std::abs(n.distance - centre.distance) <= options.max_depth_step * centre.distance;
    }
    if (inside) kept.emplace_back(candidates[i].gradient, i);
  }
  // The strongest, when there are too many (a stable order: gradient, then position).
  if (static_cast<int>(kept.size()) > options.max_points) {
    std::stable_sort(kept.begin(), kept.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    kept.resize(static_cast<std::size_t>(options.max_points));
    std::sort(kept.begin(), kept.end(),
              [](const auto& a, const auto& b) { return a.second < b.second; });
  }
  const int levels = std::min<int>(options.levels, static_cast<int>(pyramid.size()));
  keyframe.grey.resize(static_cast<std::size_t>(levels));

  for (const auto& [gradient, i] : kept) {
    const Ray3& r = centres[i];
    const Eigen::Vector3d point =
        r.origin + static_cast<double>(centre_hits[i].distance) * r.direction;
    // Its grey level at every level (bilinear at its projection there).
    std::vector<float> values;
    for (int l = 0; l < levels; ++l) {
      Eigen::Vector2d pixel;
      float v = 0;
      if (!LevelCamera(camera, l).Project(cam_from_world * point, &pixel) ||
          !Sample8(pyramid[static_cast<std::size_t>(l)], pixel.x(), pixel.y(), &v))
        break;
      values.push_back(v);
    }
    if (static_cast<int>(values.size()) < levels) continue;
    keyframe.points_in_world.push_back(point);
    keyframe.parts.push_back(centre_hits[i].part);
    for (int l = 0; l < levels; ++l)
      keyframe.grey[static_cast<std::size_t>(l)].push_back(values[static_cast<std::size_t>(l)]);
  }
  return keyframe;
}

PhotometricTerm::PhotometricTerm(const PhotometricTemplate& keyframe,
                                 const std::vector<cv::Mat>& pyramid, const Assembly& assembly,
                                 const Camera& camera, const Rigid3& start,
                                 const Raycaster& raycaster, const PhotometricOptions& options)
    : keyframe_(keyframe), assembly_(assembly), camera_(camera), options_(options) {
  options_.Check();
  const int levels = std::min<int>(
      {options_.levels, static_cast<int>(pyramid.size()), static_cast<int>(keyframe_.grey.size())});
  for (int l = 0; l < levels; ++l) {
    CADINSPECT_CHECK(pyramid[static_cast<std::size_t>(l)].type() == CV_8UC1)
        << "an 8-bit grey pyramid";
    images_.push_back(pyramid[static_cast<std::size_t>(l)]);
  }
  if (keyframe_.empty() || images_.empty()) return;
  // Visible from the start: the ray from the camera's centre meets the point's own part
  // first, not nearer than the point.
  const Eigen::Vector3d centre = start.Inverse().translation();
  std::vector<Ray3> rays;
  std::vector<int> candidates;
  for (std::size_t i = 0; i < keyframe_.points_in_world.size(); ++i) {
    Eigen::Vector2d pixel;
    if (!camera_.Project(start * keyframe_.points_in_world[i], &pixel) ||
        !camera_.IsInside(pixel, 2.0))
      continue;
    const Eigen::Vector3d d = keyframe_.points_in_world[i] - centre;
    rays.push_back({centre, d.normalized()});
    candidates.push_back(static_cast<int>(i));
  }
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    const int i = candidates[k];
    const double distance =
        (keyframe_.points_in_world[static_cast<std::size_t>(i)] - centre).norm();
    if (hits[k].part == keyframe_.parts[static_cast<std::size_t>(i)] &&
        hits[k].distance >= distance - (0.5 + 0.005 * distance))
      visible_.push_back(i);
  }
}

double PhotometricTerm::visible_share() const {
  return keyframe_.empty()
             ? 0.0
             : static_cast<double>(visible_.size()) / keyframe_.points_in_world.size();
}

TukeySystem PhotometricTerm::Build(const Rigid3& cam_from_world, int level, bool all_parts) const {
  TukeySystem none;
  if (level < 0 || level >= static_cast<int>(images_.size())) return none;
  const std::size_t l = static_cast<std::size_t>(level);
  const Camera camera = LevelCamera(camera_, level);
  std::vector<double> current, reference;
  std::vector<Eigen::Matrix<double, 1, 6>> rows;
  for (const int i : visible_) {
    const std::size_t k = static_cast<std::size_t>(i);
    if (!all_parts && assembly_.parts[static_cast<std::size_t>(keyframe_.parts[k])].inspect)
      continue;
    const Eigen::Vector3d p_cam = cam_from_world * keyframe_.points_in_world[k];
    Eigen::Vector2d pixel;
    float value = 0, gx = 0, gy = 0;
    if (!camera.Project(p_cam, &pixel) ||
        !SampleWithGradient(images_[l], pixel.x(), pixel.y(), &value, &gx, &gy))
      continue;
    current.push_back(value);
    reference.push_back(keyframe_.grey[l][k]);
    rows.push_back(Eigen::RowVector2d(gx, gy) * camera.ProjectPoseJacobian(p_cam));
  }
  if (static_cast<int>(current.size()) < options_.min_points) return none;
  // The brightness: reference ~ a current + b, by least squares, then once more with
  // Tukey's weights of the first fit's residuals (a glint or an occluder is not fitted).
  const std::size_t n = current.size();
  double a = 1, b = 0;
  std::vector<double> residuals(n), weights(n, 1.0);
  for (std::size_t k = 0; k < n; ++k) residuals[k] = current[k] - reference[k];
  for (int pass = 0; pass < (options_.fit_brightness ? 2 : 0); ++pass) {
    double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const double w = weights[k];
      sw += w, sx += w * current[k], sy += w * reference[k];
      sxx += w * current[k] * current[k], sxy += w * current[k] * reference[k];
    }
    const double var = sxx * sw - sx * sx;
    if (sw > 0 && var > 1e-6 * sw * sw) {
      a = std::clamp((sxy * sw - sx * sy) / var, 0.5, 2.0);
      b = (sy - a * sx) / sw;
    }
    for (std::size_t k = 0; k < n; ++k) residuals[k] = a * current[k] + b - reference[k];
    if (pass == 0) weights = TukeyWeights(residuals, options_.min_scale);  // the second fit's
  }
  for (auto& row : rows) row *= a;
  TukeySystem system = BuildTukeySystem(residuals, rows, options_.min_scale);
  if (level == 0) last_median_abs_ = system.median_abs;
  return system;
}

Rigid3 AlignPhotometric(const PhotometricTerm& term, const Rigid3& start, int levels,
                        bool all_parts) {
  Rigid3 pose = start;
  for (int level = levels - 1; level >= 0; --level)
    for (int i = 0; i < 15; ++i) {
      TukeySystem system = term.Build(pose, level, all_parts);
      if (system.inliers == 0) break;
      // (No damping: the system is well posed wherever the term has its min_points.)
      const Eigen::Matrix<double, 6, 1> delta = -system.h.ldlt().solve(system.g);
      if (!delta.allFinite()) return start;
      pose = Rigid3::Exp(delta) * pose;
      if (delta.head<3>().norm() < 1e-3 && delta.tail<3>().norm() < 1e-6) break;
    }
  return pose;
}

}  // namespace cadinspect
