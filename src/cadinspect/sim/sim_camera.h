// SimCamera: the simulated station's camera. Renders the TRUE scene (which may differ
// from the CAD) with shading, then what a real sensor adds: optical blur, vignetting,
// Gaussian read noise and 8-bit quantisation. Deterministic for a seed and shot index,
// whatever the thread count.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>

#include "cadinspect/camera/camera.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/shading.h"
#include "cadinspect/sim/true_scene.h"

namespace cadinspect {

struct SimCameraOptions {
  ShadingOptions shading;      // lights of the station
  double noise_sigma = 0.01;   // sensor noise, standard deviation in grey levels 0..1
  double blur_sigma_px = 0.0;  // Gaussian optical blur (0: none)
  double vignetting = 0.0;     // relative darkening at the image corners (0: none, 0.3: 30 %)
  double exposure = 1.0;       // scales the light reaching the sensor before noise (0.3: a dim scene)
  std::uint64_t seed = 1;      // noise seed

  void Check() const;  // InputError("<options>", field, ...) for a bad field
};

class SimCamera {
 public:
  SimCamera(const TrueScene& scene, const Camera& camera, const SimCameraOptions& options = {});

  // The 8-bit grey image seen from the exact pose. shot distinguishes the noise of
  // successive captures.
  cv::Mat Capture(const Rigid3& exact_cam_from_world, std::uint64_t shot = 0) const;
  // The noise-free shaded render (0..1 float) of the true scene.
  cv::Mat RenderClean(const Rigid3& exact_cam_from_world) const;

  const Camera& camera() const { return camera_; }

 private:
  std::shared_ptr<Raycaster> raycaster_;
  Camera camera_;
  SimCameraOptions options_;
};

// Applies blur, vignetting, noise and quantisation to a 0..1 float image.
cv::Mat ApplySensor(const cv::Mat& clean, const SimCameraOptions& options, std::uint64_t shot);

}  // namespace cadinspect
