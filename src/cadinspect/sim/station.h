// The simulated station end to end: a camera (and optionally a robot) looks at the true
// scene from given views and records a dataset as a real station would: images, the
// poses the system believes, and, apart, the truth.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "cadinspect/io/truth_json.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/sim_positioner.h"
#include "cadinspect/sim/true_scene.h"

namespace cadinspect {

enum class PoseSource {
  kTracking,  // the camera is where the views say; the believed pose has a tracking error
  kRobot,     // the views are commanded to a SimPositioner; believed = commanded
  // The paper's robotic platform: the arm misses its commanded pose (SimPositioner), a
  // tracking camera localises where it really went (believed = real + tracking error).
  kRobotTracked,
};

struct StationOptions {
  SimCameraOptions camera;             // sensor and lights
  PoseSource pose_source = PoseSource::kTracking;
  double tracking_error_px = 1.5;      // tracking: RMS reprojection error of believed poses
  PositionerErrorOptions positioner;   // robot: the arm's error model
  std::uint64_t seed = 1;              // tracking-error directions

  void Check() const;
};

struct SimulatedViews {
  ViewSet views;                 // believed poses, as views.json holds them
  std::vector<cv::Mat> images;   // one 8-bit grey image per view
  Truth truth;                   // parts, exact poses, reprojection errors
};

// Captures every view of `planned` (poses are the true camera poses in tracking mode,
// the commanded ones in robot mode).
SimulatedViews SimulateViews(const Assembly& nominal, const TrueScene& scene, const ViewSet& planned,
                             const StationOptions& options);

// RMS pixel distance between the assembly's vertices projected with two poses (FORMATS.md
// truth.json), over vertices in front of the camera (at most max_points, evenly strided).
double ReprojectionErrorPx(const Assembly& assembly, const Camera& camera, const Rigid3& a_cam_from_world,
                           const Rigid3& b_cam_from_world, std::size_t max_points = 20000);

// A pose whose RMS reprojection error from `exact` is `error_px` (within 1 %), in a
// random direction of se(3) drawn from `random_seed`.
Rigid3 PerturbToReprojectionError(const Assembly& assembly, const Camera& camera, const Rigid3& exact,
                                  double error_px, std::uint64_t random_seed);

// The default inspection camera of the samples: 1280 x 960, f = 1800 px, no distortion.
Camera DefaultInspectionCamera();

struct OrbitOptions {
  int count = 4;                 // views, evenly spaced in azimuth
  double elevation_deg = 55.0;   // above the plate plane
  double azimuth_offset_deg = 20.0;
  double fill = 0.95;            // fraction of the smaller image side the assembly's bounding sphere fills
};

// The distance from the assembly's centre at which its bounding sphere fills `fill` of
// the image's smaller side (a telecentric camera: well outside the sphere).
double ViewingDistance(const Assembly& assembly, const Camera& camera, double fill);

// Views on a circle around the assembly, looking at its centre, named v00, v01, ...,
// images images/vNN.png, all with camera "inspection".
ViewSet MakeOrbitViews(const Assembly& assembly, const Camera& camera, const OrbitOptions& options = {});

}  // namespace cadinspect
