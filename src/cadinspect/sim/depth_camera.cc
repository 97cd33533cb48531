#include "cadinspect/sim/depth_camera.h"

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
  tbb::parallel_for(0, exact.rows, [&](int y) {
    Random random = Random::Stream(o.seed * 1000003ull + shot, static_cast<std::uint64_t>(y));
    const float* z = exact.ptr<float>(y);
    const int* part = buffers.part_id.ptr<int>(y);
    const cv::Vec3f* normal = buffers.normal.ptr<cv::Vec3f>(y);
    float* out = depth.ptr<float>(y);
    for (int x = 0; x < exact.cols; ++x) {
      const double noise = random.Normal();  // drawn for every pixel: the stream does not depend on the scene
      const double zx = z[x];
      if (zx <= 0 || zx < o.min_range_mm || zx > o.max_range_mm) continue;
      // Mixed pixels at depth edges.
      bool edge = false;
      const int nx[4] = {x - 1, x + 1, x, x};
      const int ny[4] = {y, y, y - 1, y + 1};
      for (int k = 0; k < 4 && !edge; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= exact.cols || ny[k] >= exact.rows) continue;
        const float zn = exact.at<float>(ny[k], nx[k]);
        edge = zn <= 0 || std::abs(zn - zx) > o.edge_jump_mm;
      }
      if (edge) continue;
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
      const double zm = zx / 1000.0;
      double value = zx + (o.noise_floor_mm + o.noise_at_1m_mm * zm * zm) * noise;
      if (o.depth_step_mm > 0) value = o.depth_step_mm * std::round(value / o.depth_step_mm);
      out[x] = static_cast<float>(value);
    }
  });
  return depth;
}

}  // namespace cadinspect
