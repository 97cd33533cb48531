// CAD-based tracking of a hand-held camera through a sequence (issue 18, paper 000
// §3.1.2): from the first frame's believed pose, each frame's pose is predicted from the
// previous two (constant velocity) and refined on the frame's contrast-invariant edges
// with the moving-edge refinement the inspection uses (localize/edge_pose_refinement:
// the context's edgelets, all parts robustly when the context is too small, coarse to
// fine over an edge pyramid). A frame whose refinement fails, or ends with too few
// inliers or too large a residual, is "lost": its pose is the prediction, the velocity
// is dropped, and the next frames are refined from the last good pose with a deeper
// pyramid until one is tracked again. After `recovery_after_lost` lost frames in a row,
// the refinement also starts from the recovery poses (SetRecoveryPoses: the planned
// viewpoints, where guidance sends the operator), a few per frame in turn, and the
// best of those that pass the lost tests takes the frame.
//
// Beside the edges, a dense photometric term (localize/photometric_term.h) joins the
// refinement's last steps: a keyframe's grey levels on the CAD's surface, aligned to the
// frame. The keyframe is a tracked frame, renewed when the view has moved on from it
// (TrackerOptions::photometric; weight 0 gives the edges alone).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/gradient_evidence.h"
#include "cadinspect/compare/view_edgelets.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/localize/edge_pose_refinement.h"
#include "cadinspect/localize/photometric_term.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct TrackerOptions {
  PoseRefinementOptions refine = DefaultRefinement();  // per frame
  int recovery_pyramid_levels = 4;      // levels while recovering from a lost frame
  bool constant_velocity = true;        // predict from the previous two poses
  // Points between frames: corners of the last tracked frame on the CAD's surface (ray
  // cast at its pose), followed into this frame by pyramidal Lucas-Kanade, give a pose by
  // RANSAC PnP from the constant-velocity prediction; the edges then refine it.
  bool point_prediction = true;
  int max_points = 300;                 // corners detected in the last frame
  int min_points = 15;                  // fewer PnP inliers: the constant-velocity prediction stands
  double point_ransac_px = 2.0;         // PnP RANSAC reprojection threshold
  int point_max_width_px = 960;         // points are found on the first pyramid level at most this wide
  double point_quality_margin = 0.03;   // the points' start wins when its outline's support share beats the motion's by this ...
  double point_apart_px = 10.0;         // ... and is tried when the two starts are this far apart (the assembly's box corners) or the motion's start was lost
  int point_redetect_frames = 1;        // corners are detected afresh this often (and when half the tracks detected are gone)
  double min_inlier_share = 0.3;        // inliers / visible edgelets below this: lost
  // The share of the visible outline supported beyond chance at the refined pose (the
  // inspection's a contrario support, compare/gradient_evidence) below this: lost. The
  // inlier share alone follows the robust scale, and a pose locked on wrong edges keeps it.
  double min_support_share = 0.25;
  double max_median_px = 3.0;           // final median edge distance above this: lost
  int recovery_after_lost = 2;          // lost frames in a row before the recovery poses are tried
  int recovery_poses_per_frame = 4;     // recovery poses tried per lost frame, in turn
  int quality_max_edgelets = 1500;      // the quality is counted on at most this many visible edgelets, evenly thinned (0: all)
  // The dense photometric term beside the edges (localize/photometric_term.h): a
  // keyframe's grey levels on the CAD's surface, aligned jointly with the edges (weight
  // 0.5 of the edges' say; 0: the edges alone). docs/HANDHELD.md has its figures.
  PhotometricOptions photometric;
  EvidenceOptions evidence;
  ViewEdgeletOptions view_edgelets;
  FilterOptions filter;

  static PoseRefinementOptions DefaultRefinement();
  void Check() const;  // InputError("<options>", field, ...)
};

enum class TrackState { kTracked, kLost };
std::string ToString(TrackState state);  // "tracked", "lost"

struct TrackedFrame {
  int index = 0;
  std::string prediction;      // "constant velocity", "last pose", "points (N inliers)" or "recovery pose K"
  Rigid3 cam_from_world;       // refined when tracked; the prediction when lost
  TrackState state = TrackState::kLost;
  double quality = 0;          // share of the visible outline supported beyond chance (0..1)
  double inlier_share = 0;     // of the refinement's edgelets
  double median_px = 0;        // final median edge distance of the refinement
  int edgelets = 0;            // visible edgelets used
  int photometric_points = 0;  // the keyframe's points in the photometric term's last step (0: off or nothing to say)
  std::string note;            // the refinement's stop reason, and why lost
};

// A visible edgelet of the outline at a tracked pose, for drawing.
struct OutlinePoint {
  int part = -1;
  Eigen::Vector2f pixel;
  Eigen::Vector2f normal;  // unit image normal
};

class EdgeTracker {
 public:
  EdgeTracker(const Assembly& assembly, const Camera& camera, const Rigid3& first_cam_from_world,
              const TrackerOptions& options = {});
  ~EdgeTracker();
  // The pose of the next frame (8-bit grey, the camera's size).
  TrackedFrame Track(const cv::Mat& grey, int index);
  // Camera poses to restart from when lost (see above); none by default.
  void SetRecoveryPoses(std::vector<Rigid3> cam_from_world) { recovery_poses_ = std::move(cam_from_world); }
  // The visible edgelets of every part at the last frame's refined pose (the ones its
  // quality was counted on); empty when that frame's refinement failed.
  const std::vector<OutlinePoint>& outline() const { return outline_; }
  int outline_stride() const { return outline_stride_; }  // one edgelet in this many of each part's is in outline()

 private:
  const Assembly& assembly_;
  Camera camera_;
  TrackerOptions options_;
  std::unique_ptr<Raycaster> raycaster_;
  std::vector<std::shared_ptr<const EdgeletModel>> models_;
  Rigid3 last_, before_last_;  // the last two good poses
  int good_ = 0;               // good poses so far (0, 1 or 2+)
  // Points between frames: the tracks (their pixels in `previous_`, the last tracked
  // frame at the points' pyramid level, and their world points on the CAD's surface)
  // followed into `current`; the pose they give by RANSAC PnP from `guess`. False when
  // there are too few. `followed` receives the tracks that survived, for the next frame.
  struct PointTracks {
    std::vector<cv::Point2f> pixels;
    std::vector<cv::Point3d> points;
    int age = 0;       // frames since they were detected
    int detected = 0;  // how many were detected
    std::vector<cv::Mat> pyramid;  // of the frame they were followed into
  };
  bool PredictFromPoints(const cv::Mat& current, const Rigid3& guess, Rigid3* predicted, int* inliers, int index,
                         PointTracks* followed) const;
  PointTracks DetectPoints() const;  // corners of `previous_` on the CAD's surface at `last_`

  bool lost_ = false;
  int lost_run_ = 0;                   // lost frames in a row
  std::vector<Rigid3> recovery_poses_;
  std::size_t next_recovery_ = 0;      // the recovery pose to try next
  cv::Mat previous_;
  std::vector<cv::Mat> previous_pyramid_;  // Lucas-Kanade's pyramid of previous_ (empty: build it)
  int point_level_ = 0;        // the points' pyramid level (from the camera's width)
  Eigen::AlignedBox3d world_box_;                // the assembly's world bounding box ...
  std::array<Eigen::Vector3d, 8> box_corners_;  // ... and its corners
  PointTracks tracks_;
  PhotometricTemplate keyframe_;
  PhotometricTemplate last_template_;  // the photometric term's keyframe (empty: none yet, or the term is off)
  std::vector<OutlinePoint> outline_;
  int outline_stride_ = 1;
};

}  // namespace cadinspect
