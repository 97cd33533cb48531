#include "cadinspect/sim/pore_station.h"

#include <opencv2/imgproc.hpp>

#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void PoreStationOptions::Check() const {
  positioner.Check();
  if (!(blur_sigma_px >= 0 && blur_sigma_px < 20)) throw InputError("<options>", "blur_sigma_px", "expected 0..20 px");
  if (!(noise_sigma >= 0 && noise_sigma < 1)) throw InputError("<options>", "noise_sigma", "expected 0..1");
}

Camera RoboCamCamera() { return Camera::Pinhole(2104, 1560, 3000, 3000, 1051.5, 779.5); }

PoreStation::PoreStation(const MeshScreenModel& true_model, const Camera& camera, const PoreStationOptions& options)
    : raycaster_(true_model.assembly), camera_(camera), options_(options), positioner_(options.positioner) {
  options_.Check();
}

PoreCapture PoreStation::Capture(const Rigid3& commanded_cam_from_world) const {
  PoreCapture out;
  out.exact_cam_from_world = positioner_.Reach(commanded_cam_from_world.Inverse()).Inverse();
  cv::Mat image = RenderBacklit(raycaster_, camera_, out.exact_cam_from_world, options_.light);
  if (options_.blur_sigma_px > 0) cv::GaussianBlur(image, image, cv::Size(0, 0), options_.blur_sigma_px);
  Random random(Random::Mix(options_.seed * 1000003 + shots_++));
  if (options_.noise_sigma > 0)
    for (int y = 0; y < image.rows; ++y) {
      float* row = image.ptr<float>(y);
      for (int x = 0; x < image.cols; ++x) row[x] += static_cast<float>(options_.noise_sigma * random.Normal());
    }
  image.convertTo(out.image, CV_8U, 255.0);
  return out;
}

}  // namespace cadinspect
