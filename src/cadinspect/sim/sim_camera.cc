#include "cadinspect/sim/sim_camera.h"

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include <cmath>

#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void SimCameraOptions::Check() const {
  if (!(noise_sigma >= 0 && noise_sigma < 1)) throw InputError("<options>", "noise_sigma", "expected 0 <= sigma < 1");
  if (!(blur_sigma_px >= 0 && blur_sigma_px < 50)) throw InputError("<options>", "blur_sigma_px", "expected 0..50 px");
  if (!(vignetting >= 0 && vignetting < 1)) throw InputError("<options>", "vignetting", "expected 0 <= v < 1");
  if (!(exposure > 0 && exposure <= 10)) throw InputError("<options>", "exposure", "expected 0 < exposure <= 10");
}

SimCamera::SimCamera(const TrueScene& scene, const Camera& camera, const SimCameraOptions& options)
    : raycaster_(std::make_shared<Raycaster>(scene.assembly)), camera_(camera), options_(options) {
  options_.Check();
}

cv::Mat SimCamera::RenderClean(const Rigid3& exact_cam_from_world) const {
  RenderOptions render;
  render.depth = false;
  render.part_id = false;
  render.triangle_id = false;
  render.normal = false;
  render.shaded = true;
  render.shading = options_.shading;
  return Render(*raycaster_, camera_, exact_cam_from_world, render).shaded;
}

cv::Mat SimCamera::Capture(const Rigid3& exact_cam_from_world, std::uint64_t shot) const {
  return ApplySensor(RenderClean(exact_cam_from_world), options_, shot);
}

cv::Mat ApplySensor(const cv::Mat& clean, const SimCameraOptions& options, std::uint64_t shot) {
  cv::Mat image = clean.clone();
  if (options.blur_sigma_px > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), options.blur_sigma_px);
  const double half_diagonal = std::max(1e-9, 0.5 * std::hypot(image.cols - 1, image.rows - 1));  // centre to corner pixel
  cv::Mat out(image.size(), CV_8U);
  tbb::parallel_for(0, image.rows, [&](int r) {
    Random random = Random::Stream(options.seed ^ (shot * 0x9E3779B97F4A7C15ull), static_cast<std::uint64_t>(r));
    const float* in = image.ptr<float>(r);
    auto* o = out.ptr<std::uint8_t>(r);
    const double dy = r - 0.5 * (image.rows - 1);
    for (int c = 0; c < image.cols; ++c) {
      double value = options.exposure * in[c];
      if (options.vignetting > 0) {
        const double dx = c - 0.5 * (image.cols - 1);
        const double rho2 = (dx * dx + dy * dy) / (half_diagonal * half_diagonal);
        value *= 1.0 - options.vignetting * rho2;
      }
      if (options.noise_sigma > 0) value += options.noise_sigma * random.Normal();
      o[c] = static_cast<std::uint8_t>(std::clamp(std::lround(value * 255.0), 0L, 255L));
    }
  });
  return out;
}

}  // namespace cadinspect
