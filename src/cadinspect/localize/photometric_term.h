// The tracker's dense photometric term (issue 18): a design beside the moving edges that
// uses what the edges do not, the grey levels inside the outline (a printed or scuffed
// surface, the cube's print). The CAD's surface carries the appearance of a keyframe: at
// a tracked keyframe, pixels of strong gradient on the parts' surfaces (ray cast at its
// pose, not at a depth discontinuity, where the background would show through) become
// world points with the keyframe's grey level at each pyramid level. At a later frame and
// pose T each point gives the residual a I(pi(T X)) + b - I_key, with a brightness gain a
// and offset b fitted robustly on the points (exposure changes), and its derivative
// a grad I . d pi / d twist. Its Tukey-weighted normal equations join the edges' in the
// refinement's Gauss-Newton steps (edge_pose_refinement.h, PoseCostTerm).
//
// Direct alignment with a depth known from the CAD is the photometric half of dense
// model-based tracking (as DTAM or LSD-SLAM align against their own depth, here the
// CAD's). It is relative to the keyframe's pose: the edges keep it on the model, it keeps
// the edges from jumping between compromises.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/localize/edge_pose_refinement.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct PhotometricOptions {
  double weight = 0.5;    // against the edges' (PoseCostTerm); 0: off, the edges alone
  int max_points = 3000;  // template points of a keyframe, at most
  double min_gradient =
      6;  // grey levels a pixel (central differences, full resolution) for a template point
  int cell_px =
      4;  // one point (the strongest gradient) per cell of this many full-resolution pixels
  double border_px =
      3;  // a point's neighbours this far must lie on its part's surface, at a near depth
  double max_depth_step = 0.02;  // ... within this share of its depth
  int min_points = 60;           // fewer visible points at a pose: the term says nothing
  bool fit_brightness =
      true;                // fit a gain and an offset between keyframe and frame (exposure changes)
  double min_scale = 2.0;  // floor of the robust scale, grey levels
  double keyframe_deg = 30;  // a new keyframe once the view turned this far from the keyframe's ...
  double keyframe_mm = 200;  // ... or its camera moved this far ...
  double keyframe_visible_share = 0.6;  // ... or fewer of its points than this are visible
  int levels = 2;  // pyramid levels a keyframe holds grey levels for (AlignPhotometric runs on them
                   // all; the tracker's refinement joins the term on the finest alone)

  void Check() const;  // InputError("<options>", field, ...)
};

// A keyframe's appearance on the CAD's surface.
struct PhotometricTemplate {
  Rigid3 cam_from_world;  // the keyframe's pose
  std::vector<Eigen::Vector3d> points_in_world;
  std::vector<int> parts;                // index into Assembly::parts
  std::vector<std::vector<float>> grey;  // [level][point]: the keyframe's grey level there
  bool empty() const { return points_in_world.empty(); }
};

// pyramid[l]: the keyframe's 8-bit grey image at scale 0.5^l (HalvingPyramid); points
// are looked for where `box_in_world` (the assembly's, Assembly::WorldBoundingBox) is seen.
PhotometricTemplate BuildPhotometricTemplate(const std::vector<cv::Mat>& pyramid,
                                             const Eigen::AlignedBox3d& box_in_world,
                                             const Camera& camera, const Rigid3& cam_from_world,
                                             const Raycaster& raycaster,
                                             const PhotometricOptions& options);

// The term against one frame. Its points are those of the template visible from
// `start` (ray cast once: the refinement's correction is small). It keeps references to
// `keyframe`, `assembly` and the pyramid's images, which must outlive it.
class PhotometricTerm : public PoseCostTerm {
 public:
  PhotometricTerm(const PhotometricTemplate& keyframe, const std::vector<cv::Mat>& pyramid,
                  const Assembly& assembly, const Camera& camera, const Rigid3& start,
                  const Raycaster& raycaster, const PhotometricOptions& options);
  TukeySystem Build(const Rigid3& cam_from_world, int level, bool all_parts) const override;
  double weight() const override { return options_.weight; }
  int visible() const {
    return static_cast<int>(visible_.size());
  }                              // template points visible from the start
  double visible_share() const;  // of the template's
  // The mean absolute residual (grey levels, after the brightness fit) of the inliers at
  // the last Build on level 0; for tests and figures.
  double last_median_abs() const { return last_median_abs_; }

 private:
  const PhotometricTemplate& keyframe_;
  const Assembly& assembly_;
  Camera camera_;
  PhotometricOptions options_;
  std::vector<int> visible_;     // template points visible from the start
  std::vector<cv::Mat> images_;  // [level]: the frame's pyramid (shallow: the caller's)
  mutable double last_median_abs_ = 0;
};

// The pose that the term alone prefers near `start`: robust Gauss-Newton from the
// coarsest of `levels` to the finest (15 steps a level at most); `start` when the term
// has nothing to say or a step fails.
Rigid3 AlignPhotometric(const PhotometricTerm& term, const Rigid3& start, int levels,
                        bool all_parts);

}  // namespace cadinspect
