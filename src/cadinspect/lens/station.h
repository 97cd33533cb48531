// The simulated lens inspection station (paper 004, §3.2, issue 8): a pinhole camera
// looks at the lens from the outside; behind the lens a TFT monitor shows either a
// uniform white field or the stripes of inspect/lens/aspect_image.h, and the camera sees
// it through the (thin, clear) lens. Defects:
//  - opaque (dirt, inclusions): absorb; dark in the uniform back-light;
//  - transparent (bubbles, scratches in the polycarbonate): scatter; in the uniform
//    field they change nothing, but with stripes a defect pixel over a dark stripe
//    gathers light from the white stripe within scatter_radius_mm of its line of sight,
//    so it shines next to the transitions. The stripe exposure saturates the white
//    (stripe_gain > 255), so the light a defect takes from a white stripe is not seen
//    while the light it adds over a dark one is: the aspect image (eq. 9) shows it as
//    a bright spot on the homogeneous grey background.
// Per pose, the monitor is a plane normal to the optical axis at monitor_distance_mm
// behind the aimed surface point, its stripes along the image y axis (varying with
// image x), monitor_pixel_mm per monitor pixel. Refraction by the thin lens is not
// modelled (a thin shell of even thickness shifts rays, it does not turn them).
// A defect covers a pixel by the fraction of the pixel's footprint inside it (a soft
// edge one pixel wide), so measured sizes are not biased by the sampling.
// Deterministic for a seed: the noise of pose p, frame n is its own stream.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "cadinspect/inspect/lens/aspect_image.h"
#include "cadinspect/inspect/lens/defect_segmentation.h"
#include "cadinspect/inspect/lens/guideline.h"
#include "cadinspect/inspect/lens/sensor_planning.h"
#include "cadinspect/lens/lens_model.h"

namespace cadinspect {

enum class LensDefectOptics { kOpaque, kTransparent };
std::string ToString(LensDefectOptics optics);

// A defect on the lens, in its CAD frame.
struct SimulatedLensDefect {
  LensDefectOptics optics = LensDefectOptics::kTransparent;
  LensDefectKind kind = LensDefectKind::kPunctual;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // where on the patch
  Eigen::Vector3d centre_in_lens = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_in_lens = Eigen::Vector3d::UnitX();  // linear: along it (tangent)
  double size_mm = 1.0;    // punctual: diameter; linear: length
  double width_mm = 0.3;   // linear: width
  LensZone zone = LensZone::kGreen;
  // The size it is judged by against the guideline: the diameter or the length.
  bool AboveLimit(const LensGuideline& guideline) const;
};

// What a simulated lens carries: "clean" none; "below" up to max_count defects per zone
// each below_min..below_max of its limit; "above" one defect at or above its zone's
// limit (above_min..above_max of it) plus at most one below-limit one. Defects are at
// least 15 mm apart (plus half their sizes) and margin_uv inside the rim.
enum class LensSampleKind { kClean, kBelow, kAbove };
struct LensSampleOptions {
  double below_min = 0.3, below_max = 0.6;  // fractions of the limit
  double above_min = 1.3, above_max = 2.0;
  double margin_uv = 0.06;                  // keep defects off the rim
  void Check() const;
};
std::vector<SimulatedLensDefect> SampleLensDefects(const LensModel& lens,
                                                   const LensGuideline& guideline,
                                                   LensSampleKind kind, std::uint64_t seed,
                                                   const LensSampleOptions& options = {});

struct LensStationOptions {
  StripeOptions stripes;
  double monitor_distance_mm = 80;
  double monitor_pixel_mm = 0.25;
  double uniform_level = 200;   // grey of the uniform field through the lens
  double stripe_gain = 400;     // grey a white stripe would give (clipped at 255)
  double opaque_transmission = 0.25;   // what an opaque defect lets through
  double transparent_scatter = 0.6;    // the fraction of a transparent defect's light that
                                       // is scattered
  double scatter_radius_mm = 1.5;      // on the monitor
  // The monitor is out of focus (the camera focuses on the lens, monitor_distance_mm in
  // front of it): each pixel sees a box this wide on the monitor (at least its own
  // footprint). About f/5.6 at 500 mm; it also keeps the saturated stripe edges from
  // beating with the pixel grid, so the aspect background stays homogeneous.
  double monitor_blur_mm = 0.75;
  double noise_sigma = 2.0;            // grey levels, per image
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<lens station>", field, ...)
};

// The defect-independent geometry of one pose: what each pixel sees.
struct LensPoseGeometry {
  ViewPose view;
  cv::Mat element;      // CV_32SC1: the lens element hit, -1 where the ray misses the lens
  cv::Mat depth_mm;     // CV_32FC1: depth of the hit along the optical axis (0 if none)
  cv::Mat monitor_x;    // CV_32FC1: monitor coordinate (monitor pixels) across the stripes
  cv::Mat hit_in_lens;  // CV_32FC3: the hit point in the lens frame
  double monitor_px_per_image_px = 0;  // at the image centre (for the scatter footprint)
};

struct LensPoseImages {
  cv::Mat uniform;              // CV_8UC1
  std::vector<cv::Mat> stripes; // N frames, CV_8UC1
};

class LensStation {
 public:
  LensStation(const LensModel& lens, const LensSensor& sensor, const LensStationOptions& options);
  const Camera& camera() const { return camera_; }
  const LensStationOptions& options() const { return options_; }
  // Ray casts every pixel (parallel, deterministic).
  LensPoseGeometry Prepare(const ViewPose& view) const;
  // The uniform and stripe images of a lens with these defects; pose_index picks the
  // noise streams.
  LensPoseImages Acquire(const LensPoseGeometry& geometry,
                         const std::vector<SimulatedLensDefect>& defects, int pose_index) const;

 private:
  const LensModel& lens_;
  LensSensor sensor_;
  LensStationOptions options_;
  Camera camera_;
  std::unique_ptr<Raycaster> raycaster_;
};

}  // namespace cadinspect
