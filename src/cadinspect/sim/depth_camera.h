// A simulated time-of-flight depth camera like the Kinect One of paper 001 (§4.1): 512 x 424
// pixels, mounted behind the table and tilted down at it. The depth image is the true
// scene's z-buffer with what such a sensor adds:
//   - axial noise growing with distance, sigma(z) = noise_at_1m_mm * (z / 1 m)^2 plus a
//     floor (time-of-flight sensors lose signal with the square of the range);
//   - quantisation to depth_step_mm;
//   - missing pixels at depth edges (mixed pixels: the return of two surfaces), on dark
//     surfaces (too little light comes back) and where a specular surface mirrors the
//     emitter straight back (saturation), and outside the working range.
// Deterministic for a seed and shot index, whatever the thread count.
#pragma once

#include <map>
#include <string>

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct DepthCameraOptions {
  double noise_floor_mm = 0.5;     // sigma at zero range
  double noise_at_1m_mm = 1.5;     // sigma added at 1 m (grows with z^2)
  double depth_step_mm = 1.0;      // quantisation
  double edge_jump_mm = 20.0;      // a pixel whose 4-neighbour is this much nearer or farther is lost
  double dark_albedo = 0.08;       // surfaces darker than this return nothing
  double specular_min = 0.6;       // surfaces at least this specular (Material::specular) ...
  double specular_cone_deg = 8.0;  // ... lose the pixels seen within this angle of their normal
  double min_range_mm = 500;       // Kinect One: 0.5-4.5 m
  double max_range_mm = 4500;
  // The sensor as it is (issue 19; off by default). Real time-of-flight depth reads
  // farther than the surface, most on printed plastic (3-13 mm on ViSP's RGB-D frames):
  double bias_mm = 0;                           // every surface reads this much farther along its ray,
  std::map<std::string, double> part_bias_mm;   // a part of this name this much instead (its material's)
  // Holes at edges wider than one pixel: pixels this close (px) to a lost edge pixel are lost too.
  int edge_dropout_px = 0;
  // Flying pixels: this share of the edge pixels is not lost but mixes the two sides, a
  // depth drawn evenly between the pixel's own and its neighbour's across the step.
  double flying_pixel_share = 0;
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<options>", field, ...)
};

// The Kinect One's depth camera: 512 x 424 px, 70.6 x 60 degrees.
Camera KinectOneDepthCamera();

class SimDepthCamera {
 public:
  SimDepthCamera(const Assembly& true_scene, const Camera& camera, const DepthCameraOptions& options = {});

  // CV_32F depth along the optical axis in mm, 0 where the sensor returns nothing.
  cv::Mat Capture(const Rigid3& cam_from_world, std::uint64_t shot = 0) const;
  // The noise-free depth (the renderer's z-buffer), for tests.
  cv::Mat RenderExact(const Rigid3& cam_from_world) const;
  const Camera& camera() const { return camera_; }

 private:
  std::shared_ptr<Raycaster> raycaster_;
  Assembly scene_;
  Camera camera_;
  DepthCameraOptions options_;
};

}  // namespace cadinspect
