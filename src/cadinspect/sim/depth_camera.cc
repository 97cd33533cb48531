#include "cadinspect/sim/depth_camera.h"

#include <opencv2/imgproc.hpp>

#include <tbb/parallel_for.h>

#include <cmath>
#include <numbers>

#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void DepthCameraOptions::Check() const {
  if (!(noise_floor_mm >= 0 && noise_floor_mm < 100)) throw InputError("<options>", "noise_floor_mm", "expected 0..100 mm");
  if (!(noise_at_1m_mm >= 0 && noise_at_1m_mm < 100)) throw InputError("<options>", "noise_at_1m_mm", "expected 0..100 mm");
  if (!(depth_step_mm >= 0 && depth_step_mm < 100)) throw InputError("<options>", "depth_step_mm", "expected 0..100 mm");
  if (!(edge_jump_mm > 0)) throw InputError("<options>", "edge_jump_mm", "expected > 0 mm");
  if (!(dark_albedo >= 0 && dark_albedo <= 1)) throw InputError("<options>", "dark_albedo", "expected 0..1");
  if (!(std::abs(bias_mm) < 1000)) throw InputError("<options>", "bias_mm", "expected -1000..1000 mm");
  for (const auto& [name, bias] : part_bias_mm)
    if (!(std::abs(bias) < 1000)) throw InputError("<options>", "part_bias_mm." + name, "expected -1000..1000 mm");
  if (edge_dropout_px < 0 || edge_dropout_px > 20) throw InputError("<options>", "edge_dropout_px", "expected 0..20 px");
  if (!(flying_pixel_share >= 0 && flying_pixel_share <= 1))
    throw InputError("<options>", "flying_pixel_share", "expected 0..1");
  if (!(specular_min >= 0 && specular_min <= 1)) throw InputError("<options>", "specular_min", "expected 0..1");
  if (!(specular_cone_deg >= 0 && specular_cone_deg < 90))
    throw InputError("<options>", "specular_cone_deg", "expected 0..90 degrees");
  if (!(min_range_mm >= 0 && max_range_mm > min_range_mm))
    throw InputError("<options>", "min_range_mm", "expected 0 <= min_range_mm < max_range_mm");
}

Camera KinectOneDepthCamera() {
  // 512 x 424 px over 70.6 x 60 degrees: f = 256 / tan(35.3 deg) = 362 px.
  return Camera::Pinhole(512, 424, 365.0, 365.0, 255.5, 211.5);
}

SimDepthCamera::SimDepthCamera(const Assembly& true_scene, const Camera& camera, const DepthCameraOptions& options)
    : raycaster_(std::make_shared<Raycaster>(true_scene)), scene_(true_scene), camera_(camera), options_(options) {
  options_.Check();
}

cv::Mat SimDepthCamera::RenderExact(const Rigid3& cam_from_world) const {
  return Render(*raycaster_, camera_, cam_from_world, RenderOptions::DepthOnly()).depth;
}

cv::Mat SimDepthCamera::Capture(const Rigid3& cam_from_world, std::uint64_t shot) const {
  RenderOptions render;
  render.shaded = false;
  render.triangle_id = false;
  const RenderBuffers buffers = Render(*raycaster_, camera_, cam_from_world, render);
  const cv::Mat& exact = buffers.depth;
  cv::Mat depth(exact.size(), CV_32F, cv::Scalar(0));
  const double cos_cone = std::cos(options_.specular_cone_deg * std::numbers::pi / 180.0);
  const DepthCameraOptions o = options_;
  // The pixels at depth edges (a 4-neighbour this much nearer or farther, or without a
  // return) and, for a flying pixel, the neighbour across the largest step.
  cv::Mat edge(exact.size(), CV_8U, cv::Scalar(0)), across(exact.size(), CV_32F, cv::Scalar(0));
  tbb::parallel_for(0, exact.rows, [&](int y) {
    for (int x = 0; x < exact.cols; ++x) {
      const float zx = exact.at<float>(y, x);
      if (zx <= 0) continue;
      const int nx[4] = {x - 1, x + 1, x, x};
      const int ny[4] = {y, y, y - 1, y + 1};
      float step = 0;
      for (int k = 0; k < 4; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= exact.cols || ny[k] >= exact.rows) continue;
        const float zn = exact.at<float>(ny[k], nx[k]);
        if (zn <= 0) {
          edge.at<std::uint8_t>(y, x) = 1;
        } else if (std::abs(zn - zx) > o.edge_jump_mm) {
          edge.at<std::uint8_t>(y, x) = 1;
          if (std::abs(zn - zx) > step) {
            step = std::abs(zn - zx);
            across.at<float>(y, x) = zn;
          }
        }
      }
    }
  });
  // Holes wider than the edge: its pixels' neighbourhood within edge_dropout_px.
  cv::Mat lost = edge.clone();
  if (o.edge_dropout_px > 0)
    cv::dilate(edge, lost,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * o.edge_dropout_px + 1, 2 * o.edge_dropout_px + 1)));
  std::vector<double> bias(scene_.parts.size(), o.bias_mm);
  for (std::size_t p = 0; p < scene_.parts.size(); ++p)
    if (const auto it = o.part_bias_mm.find(scene_.parts[p].name); it != o.part_bias_mm.end()) bias[p] = it->second;
  tbb::parallel_for(0, exact.rows, [&](int y) {
    Random random = Random::Stream(o.seed * 1000003ull + shot, static_cast<std::uint64_t>(y));
    // The sensor effects draw from a stream of their own: without them, the noise is
    // what it was.
    Random effects = Random::Stream(o.seed * 7919ull + shot + 0x5EED, static_cast<std::uint64_t>(y));
    const float* z = exact.ptr<float>(y);
    const int* part = buffers.part_id.ptr<int>(y);
    const cv::Vec3f* normal = buffers.normal.ptr<cv::Vec3f>(y);
    float* out = depth.ptr<float>(y);
    for (int x = 0; x < exact.cols; ++x) {
      const double noise = random.Normal();  // drawn for every pixel: the stream does not depend on the scene
      const double flying = effects.Uniform(), mix = effects.Uniform();
      double zx = z[x];
      if (zx <= 0 || zx < o.min_range_mm || zx > o.max_range_mm) continue;
      // Mixed pixels at depth edges: lost, or with flying_pixel_share flying between the sides.
      if (lost.at<std::uint8_t>(y, x)) {
        const float other = across.at<float>(y, x);
        if (!(edge.at<std::uint8_t>(y, x) && other > 0 && flying < o.flying_pixel_share)) continue;
        zx += mix * (other - zx);
      }
      const Material& m = scene_.parts[static_cast<std::size_t>(part[x])].material;
      if (m.albedo < o.dark_albedo) continue;
      if (m.specular >= o.specular_min) {
        // The emitter sits at the camera: a mirror sends it back when the surface faces the
        // pixel's ray. Normals face the camera; the ray of pixel x is (x - cx, y - cy, f).
        Eigen::Vector3d ray((x - camera_.cx()) / camera_.fx(), (y - camera_.cy()) / camera_.fy(), 1.0);
        ray.normalize();
        const Eigen::Vector3d n(normal[x][0], normal[x][1], normal[x][2]);
        if (-n.dot(ray) > cos_cone) continue;
      }
      // Read farther along the pixel's ray by the part's bias (z grows by bias x z / range).
      const double b = bias[static_cast<std::size_t>(part[x])];
      if (b != 0) {
        const double u = (x - camera_.cx()) / camera_.fx(), v = (y - camera_.cy()) / camera_.fy();
        zx += b / std::sqrt(1 + u * u + v * v);
      }
      const double zm = zx / 1000.0;
      double value = zx + (o.noise_floor_mm + o.noise_at_1m_mm * zm * zm) * noise;
      if (o.depth_step_mm > 0) value = o.depth_step_mm * std::round(value / o.depth_step_mm);
      out[x] = static_cast<float>(value);
    }
  });
  return depth;
}

}  // namespace cadinspect
