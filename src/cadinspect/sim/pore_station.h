// The simulated RoboCam station (paper 003 §3): a camera on a robot arm over a backlit
// mold. The arm misses its commanded pose with the profiled error (SimPositioner, 9-22 mm,
// smooth over the workspace); the image is the true mold (clogged pores filled) seen
// from where the arm really went, backlit, blurred and noisy.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>

#include "cadinspect/camera/camera.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/sim_positioner.h"

namespace cadinspect {

struct PoreStationOptions {
  PositionerErrorOptions positioner;  // the arm's error field
  BacklightOptions light;             // backlight and material greys
  double blur_sigma_px = 0.8;         // optics
  double noise_sigma = 0.01;          // sensor noise, grey 0..1
  std::uint64_t seed = 1;             // noise

  void Check() const;
};

// RoboCam's camera: 2104 x 1560 px (the paper's reference renders), f = 3000 px, so a
// 0.6 mm pore is about 9 px across at the paper's d_co = 200 mm.
Camera RoboCamCamera();

struct PoreCapture {
  cv::Mat image;                 // CV_8UC1
  Rigid3 exact_cam_from_world;   // where the camera really was (the simulator's truth)
};

class PoreStation {
 public:
  // `true_model`: the mold as printed (clogged pores solid).
  PoreStation(const MeshScreenModel& true_model, const Camera& camera, const PoreStationOptions& options = {});

  // Commands the arm to the camera pose and takes a picture there.
  PoreCapture Capture(const Rigid3& commanded_cam_from_world) const;
  const Camera& camera() const { return camera_; }
  const SimPositioner& positioner() const { return positioner_; }

 private:
  Raycaster raycaster_;
  Camera camera_;
  PoreStationOptions options_;
  SimPositioner positioner_;
  mutable std::uint64_t shots_ = 0;
};

}  // namespace cadinspect
