// 2D refinement of a part's position and angle on a table from a top view (paper 001
// §3.2, "2D Object Alignment"). An eye-in-hand camera is moved straight down above the
// rough estimate of a part lying upright on the table; SIFT features of the capture are
// matched to those of a reference top view rendered from the CAD (the part alone at
// the table origin, at 0°), a homography is fitted to the matches (cv::findHomography,
// RANSAC) and the paper's eq. 5-6 give the position and the angle.
//
// Frames. The table frame has z up and the table top at z = 0. A part upright on the
// table has table_from_part = rotation about z by angle_rad, translation (x_mm, y_mm, 0);
// its mesh has its bottom at z = 0 in its own frame, and "the part's position" is where
// its origin is on the table.
//
// Our reading of eq. 5-6. The paper takes two pixels of the reference, the object
// centre and a point to its right, maps them through the homography H (reference ->
// capture) to p0 and p1 and reads the angle as atan2(v_y, v_x) of v = p1 - p0, the
// position from p0. That is exact only when the capture's image axes are the table's
// axes and the scale is known. We do the same on the table instead of in the image:
//   - origin_px is the reference pixel of the point (0, 0, top_height_mm) of the part
//     (on its top plane, above its origin), and q = origin_px + (angle_step_px, 0);
//   - p0 = H(origin_px), p1 = H(q) in the capture;
//   - the rays of p0 and p1 (capture camera, cam_from_table from the arm's kinematics)
//     meet the plane z = top_height_mm of the table frame in P0 and P1; the rays of
//     origin_px and q (reference camera) meet it in R0 and R1;
//   - angle = atan2(P1 - P0) - atan2(R1 - R0) (eq. 6 on table-frame vectors, minus the
//     same angle of the reference, which is 0 by construction but is computed), and
//     the position is P0 - Rz(angle) R0 (R0 is the origin, so this is P0).
// For a part whose features lie on the plane z = top_height_mm this is exact for any
// camera pose, whatever the yaw of its image axes: H is then the homography of that
// plane. Features at other heights bias H in proportion to the camera's offset from the
// part (parallax), which is why the paper iterates: move the camera above the estimate
// and estimate again. For a downward camera a wrong plane height only scales the
// table-frame points about the camera's nadir, so it does not bias the angle, and it
// biases the position by (height error) x (camera offset) / (camera height).
//
// Beyond the paper (on by default; measured in top_view_refinement_test.cc):
//   - OpenCV's SIFT reports keypoints 0.25 px right of and below where they are (it
//     doubles the image with a pixel-centre resize and halves the coordinates); the
//     offset is removed, else it biases the position by up to 0.7 px when the part is
//     turned by 180 degrees in the image.
//   - After RANSAC the homography is refitted on the matches within final_inlier_px.
//   - The homography is then refined densely (RefineHomographyDensely in the .cc):
//     Gauss-Newton on the grey values of the reference's part pixels against the
//     capture, with a gain and a bias. SIFT positions on 8-bit renders and noisy captures
//     are 0.3-0.5 px off in a way that depends on the image content: on an exact rotation
//     of the reference the SIFT homography's angle is 0.02-0.04 degrees off (0.17 before
//     the final refit; the paper reports a 0.08-1.7 degree spread). The dense refinement
//     brings that case under 0.01 degrees and the iterated estimate (camera above the
//     part) to ~0.001 degrees; a first estimate from a camera a few mm off is limited by
//     parallax (0.01-0.03 degrees, 0.02-0.04 mm) either way. The paper's own estimate
//     (eq. 5-6 on the SIFT homography) is kept in the result (sift_x_mm, ...);
//     dense_iterations = 0 turns the refinement off. It is skipped for cameras with
//     distortion.
//   - A homography that mirrors the part, or scales its top plane by more than
//     max_scale_change, is rejected (kDegenerate): a mirror image of the top gives
//     enough SIFT matches for RANSAC.
//
// Cameras: pinhole (with OpenCV distortion: keypoints are undistorted before the
// homography, which relates undistorted pixel coordinates) or telecentric.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <string>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/shading.h"

namespace cadinspect {

// The pose of a camera looking straight down (optical axis along the table's -z) from
// (x_mm, y_mm, height_mm) of the table frame, with its image x axis along the table
// direction (cos yaw, sin yaw, 0). The image y axis (down in the image) is then along
// (sin yaw, -cos yaw, 0): at yaw 0 the image is a top view with table +x to the right
// and table +y up, not mirrored. Returns cam_from_table.
Rigid3 DownwardCameraFromTable(double x_mm, double y_mm, double height_mm, double yaw_rad = 0);

struct TopViewReferenceOptions {
  double camera_height_mm = 250;  // height of the camera centre above the table top, > part top
  // Height (table frame, mm) of the plane the homography is taken to map: the part's top.
  // < 0: the top of the part's bounding box.
  double top_height_mm = -1;
  int margin_px = 24;      // the reference is cropped to the part's silhouette plus this margin
  ShadingOptions shading;  // lights and background grey of the render
  void Check() const;      // InputError("<options>", field, ...) naming the bad field
};

// The reference image of §3.2: the part alone at the table origin at 0°, seen straight
// down from camera_height_mm above the table (DownwardCameraFromTable(0, 0, h)),
// cropped to the part.
struct TopViewReference {
  cv::Mat image;          // CV_8U grey, the crop
  Camera camera;          // the camera of the crop (the given camera, principal point shifted)
  Rigid3 cam_from_table;  // the reference camera's pose (part frame = table frame here)
  double camera_height_mm = 0;
  double top_height_mm = 0;                             // the plane of eq. 5-6 (table frame z)
  Eigen::Vector2d origin_px = Eigen::Vector2d::Zero();  // pixel of (0, 0, top_height_mm) in `image`
  cv::Mat mask;  // CV_8U, 255 where the part is (the dense refinement's pixels)
};

// Renders the reference. `part` is the part's CAD in its own frame: the assembly's world
// frame is the part frame (bottom at z = 0, origin the point whose position is
// estimated); several components with their own materials are allowed. The camera gives
// the intrinsics (normally the eye-in-hand camera's). InputError("<options>", field, ...)
// for bad options, for a camera height not above the part's top, or when no part of
// the part is in view.
TopViewReference RenderTopViewReference(const Assembly& part, const Camera& camera,
                                        const TopViewReferenceOptions& options = {});

struct TopViewOptions {
  int sift_features = 0;  // cv::SIFT nfeatures: the strongest kept per image (0: all)
  double sift_contrast_threshold = 0.02;  // cv::SIFT contrastThreshold (lower: more features)
  double ratio = 0.75;                  // Lowe's ratio test on reference -> capture, 0 < ratio < 1
  bool mutual = true;                   // keep only mutual nearest neighbours (cross-check)
  double ransac_reprojection_px = 2.0;  // cv::findHomography ransacReprojThreshold
  int ransac_iterations = 2000;         // its maxIters
  double ransac_confidence = 0.995;     // its confidence
  // After RANSAC the inliers are chosen again among all matches with this tighter
  // transfer error and the homography refitted on them (least squares + LM), when at
  // least min_inliers remain; 0: keep RANSAC's inliers.
  double final_inlier_px = 1.0;
  // Dense refinement of the homography on the grey values (not in the paper; see the
  // header comment): Gauss-Newton iterations at most (0: the paper's SIFT homography).
  int dense_iterations = 30;
  double dense_smoothing_px = 1.0;  // Gaussian sigma applied to both images first
  // The part's silhouette is eroded by this for the dense refinement (the table around
  // the part is not in the reference).
  int dense_mask_erode_px = 3;
  // A dense refinement that moves the reference's corners farther than this from the
  // SIFT homography is not used.
  double dense_max_shift_px = 3.0;
  int min_inliers = 12;       // fewer keypoints, matches or homography inliers: failure, >= 4
  double angle_step_px = 50;  // reference step along its x axis for eq. 5-6, > 0
  // The step's length on the top plane, capture over reference, must be within 1 +- this
  // (the part moves rigidly; a wrong match or a wrong camera height scales it), 0..1.
  double max_scale_change = 0.1;
  void Check() const;  // InputError("<options>", field, ...) naming the bad field
};

enum class TopViewStop {
  kEstimated,       // success
  kBadImage,        // the capture is empty, not one channel, or not the camera's size
  kTooFewFeatures,  // fewer than min_inliers SIFT keypoints in the reference or the capture
  kTooFewMatches,   // fewer than min_inliers matches after the ratio test
  kNoHomography,    // cv::findHomography found none
  kTooFewInliers,   // fewer than min_inliers homography inliers
  kDegenerate,      // the homography sends the reference points to infinity or behind the
                    // camera, mirrors the part, or scales it by more than max_scale_change
};
std::string ToString(TopViewStop stop);

struct TopViewResult {
  bool success = false;
  TopViewStop stop = TopViewStop::kTooFewMatches;
  std::string message;  // one line on the outcome, with the counts
  double x_mm = 0;      // the part's position on the table (table frame)
  double y_mm = 0;
  double angle_rad = 0;    // its angle about the table's z, in (-pi, pi]
  Rigid3 table_from_part;  // the same as a pose (identity when !success)
  int reference_keypoints = 0;
  int captured_keypoints = 0;
  int matches = 0;           // after the ratio (and mutual) test
  int inliers = 0;           // of the final homography (see final_inlier_px)
  double rms_inlier_px = 0;  // transfer error of the inliers through the final homography
  double scale = 0;          // |P1 - P0| / |R1 - R0| on the top plane (1 for a perfect fit)
  // 3x3 CV_64F, undistorted reference pixels -> undistorted capture pixels (empty when
  // none was found): the one eq. 5-6 used, densely refined when dense_refined.
  cv::Mat homography;
  cv::Mat sift_homography;  // the homography of the SIFT inliers alone
  // Eq. 5-6 on sift_homography: the paper's own estimate (equal to x_mm, y_mm, angle_rad
  // when !dense_refined).
  double sift_x_mm = 0;
  double sift_y_mm = 0;
  double sift_angle_rad = 0;
  bool dense_refined = false;
  std::string dense_message;  // how the dense refinement went (or why it was skipped or not used)
  int dense_pixels = 0;
  int dense_iterations = 0;
  double dense_rms_grey = 0;  // robust residual scale at the end, grey levels 0..255
  // The capture pixel of P0, the part's origin on its top plane (Figure 7's red circle).
  Eigen::Vector2d origin_in_capture_px = Eigen::Vector2d::Zero();
};

// Estimates the part's position and angle from `captured` (CV_8U, or CV_32F/CV_64F grey
// in 0..1; one channel of the camera's size), taken by `camera` at cam_from_table (known
// from the robot's kinematics). Expected failures are values (success = false, stop,
// message). Deterministic for given inputs, whatever OpenCV's thread count.
TopViewResult EstimateTopView(const cv::Mat& captured, const Camera& camera,
                              const Rigid3& cam_from_table, const TopViewReference& reference,
                              const TopViewOptions& options = {});

}  // namespace cadinspect
