// Calibration of a camera with a telecentric lens from views of a planar board, and the
// centre of a turntable from board corners tracked over a turn (the paper's "Camera
// Calibration and Part Pose Estimation", eq. 1; Li & Tian 2013).
//
// Model (eq. 1): a board point P projects orthographically,
//   u = fx * (r1 . P + tx) + cx,   v = fy * (r2 . P + ty) + cy,
// with r1, r2 the first two rows of the rotation of cam_from_board, fx = m / du and
// fy = m / dv in pixels per millimetre. A telecentric camera cannot tell its principal
// point from a translation of the scene, so (cx, cy) is fixed at the image centre and
// the difference is folded into each view's (tx, ty). The z translation is unobservable
// too: it is set to TelecentricCalibrationOptions::standoff_mm.
//
// The tilt of a plane seen orthographically has a two-fold ambiguity: the rotations R
// and D R D (D = diag(1, 1, -1); r13, r23, r31, r32 negated) project every point of the
// board plane to the same pixel, in one view and in all views together. No reprojection
// error can choose between them; TelecentricCalibrationOptions::facing_hint does
// (MirrorTelecentricPose gives the other one). The sign of r33 is not ambiguous: it
// follows from the board's handedness in the image.
//
// Not modelled: lens distortion, the residual perspective of a lens that is not exactly
// telecentric, and board flatness errors.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct TelecentricCalibrationOptions {
  double pixel_size_mm = 0.0055;     // sensor pixel pitch along u; magnification = fx * it
  bool square_pixels = false;        // true: one f = fx = fy; false: fx and fy separately
  int max_iterations = 100;          // Levenberg-Marquardt iterations; 0 = closed form only
  double tolerance = 1e-10;          // stop when no step moves f (relative), a rotation
                                     // (rad) or a translation (relative to |t| + 1 mm) more
  double function_tolerance = 1e-8;  // or when a step lowers the squared error by less
                                     // than this fraction (a flat valley: nearly frontal
                                     // views leave their tilt weakly determined)
  double standoff_mm = 100.0;        // the unobservable z of each board origin in the camera
                                     // frame: positive, so the board lies ahead of the rays
  // The side a board's camera-facing normal leans to, in the image (u right, v down):
  // the default, image-up, is a camera above a table looking down across its front edge.
  // Decides the mirror ambiguity of each view (see above); its length does not matter.
  Eigen::Vector2d facing_hint = Eigen::Vector2d(0.0, -1.0);

  void Check() const;  // InputError("<options>", field, ...)
};

struct TelecentricCalibrationResult {
  // Telecentric, cx = width / 2 - 0.5, cy = height / 2 - 0.5.
  Camera camera;
  double fx = 0;             // pixels per millimetre
  double fy = 0;             // pixels per millimetre (== fx with square pixels)
  double magnification = 0;  // fx * pixel_size_mm
  // One standard error of fx and fy (px/mm) from the final Jacobian, assuming
  // independent pixel noise at the measured level; 0 for the closed form.
  double fx_std = 0;
  double fy_std = 0;
  // Per view: the board's pose, z translation = standoff_mm, tilt by facing_hint.
  std::vector<Rigid3> cam_from_board;
  // Root mean square of the reprojection error distance sqrt(du^2 + dv^2) over all
  // points (OpenCV's calibrateCamera convention), pixels; and per view.
  double rms_px = 0;
  std::vector<double> view_rms_px;
  double initial_rms_px = 0;  // of the closed-form start
  int iterations = 0;         // Levenberg-Marquardt iterations run
  bool converged = false;     // the refinement met a tolerance (false for the closed form)
  std::string message;        // why it stopped
};

// Closed form: per view the least-squares affine map of the board plane, decomposed
// with the orthonormality of r1 and r2: f is the mean over the views of the affine
// maps' largest singular values (square pixels), or fx, fy follow by Gauss-Newton on
// all views' orthonormality constraints from there. Exact for exact points.
// Throws InputError("<calibration>", "board_points[i]" / "image_points[i]" / ..., ...)
// for bad input, and InputError(..., "square_pixels", ...) when fx and fy are to be
// separated but the views cannot: the boards' normals all lean the same way in the
// image (a board turning on a table) or not at all (frontal views).
TelecentricCalibrationResult TelecentricClosedForm(
    const std::vector<std::vector<Eigen::Vector3d>>& board_points,
    const std::vector<std::vector<Eigen::Vector2d>>& image_points, int width, int height,
    const TelecentricCalibrationOptions& options = {});

// The closed form refined by Levenberg-Marquardt over fx, fy (or f) and each view's
// rotation and (tx, ty), minimising the reprojection error in pixels.
// board_points: per view, in the board frame, all on Z = 0; image_points: per view, the
// pixels of the same points in the same order.
TelecentricCalibrationResult CalibrateTelecentric(
    const std::vector<std::vector<Eigen::Vector3d>>& board_points,
    const std::vector<std::vector<Eigen::Vector2d>>& image_points, int width, int height,
    const TelecentricCalibrationOptions& options = {});

// Least-squares affine map pixel = A * (X, Y) + b of one view's board plane, as
// [A | b]. The caller checks the input (at least 3 points, not collinear).
Eigen::Matrix<double, 2, 3> FitPlanarAffine(const std::vector<Eigen::Vector3d>& board_points,
                                            const std::vector<Eigen::Vector2d>& image_points);

// The other pose that projects the board plane Z = 0 to the same pixels: rotation
// D R D with D = diag(1, 1, -1), same translation.
Rigid3 MirrorTelecentricPose(const Rigid3& cam_from_board);

// ---------------------------------------------------------------------------------
// Turntable centre. A board lies on the table; as the table turns, each corner draws a
// circle about the axis, seen as an ellipse whose centre is the axis' image.

struct EllipseFit {
  bool found = false;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  // Major, minor.
  Eigen::Vector2d semi_axes_px = Eigen::Vector2d::Zero();
  double angle_rad = 0;  // of the major axis, from +u towards +v
  double rms_px = 0;     // rms Sampson distance (first-order geometric distance)
  // Covariance of the centre (px^2) from the residuals and the Jacobian; it grows as the
  // arc shortens. Set by RefineEllipse.
  Eigen::Matrix2d centre_covariance_px2 = Eigen::Matrix2d::Zero();
  std::string message;  // why not found
};

// Direct least-squares ellipse fit (Fitzgibbon, Pilu & Fisher 1999, in Halir & Flusser's
// stable form) on Hartley-normalised points. found = false for fewer than 5 points,
// points on a line, or a best conic that is not an ellipse.
EllipseFit FitEllipseDirect(const std::vector<Eigen::Vector2d>& points_px);

// Levenberg-Marquardt on the Sampson distances over centre, semi-axes and angle,
// starting from `initial` (found); then rms and the centre covariance. max_iterations
// = 0 only evaluates them.
EllipseFit RefineEllipse(const std::vector<Eigen::Vector2d>& points_px, const EllipseFit& initial,
                         int max_iterations = 20);

struct TableCentreOptions {
  int min_points_per_corner = 5;  // shorter tracks are skipped (5 points fix a conic)
  int refine_iterations = 20;     // per ellipse, RefineEllipse; 0 = direct fit + statistics
  // Refine the centre with all inlier tracks together as concentric ellipses of one shape
  // (the orthographic image of concentric circles on one plane: a board lying flat on
  // the table); much tighter than the per-corner fits on a partial turn. false: the
  // weighted mean of the per-corner centres.
  bool concentric_refinement = true;
  int concentric_iterations = 50;  // Levenberg-Marquardt iterations of that refinement
  double outlier_mads = 4.0;       // reject a corner beyond median + this * 1.4826 MAD, in
                                   // its centre's distance or its fit's rms
  double min_spread_px = 0.05;     // floor on that robust spread, so that near-exact tracks
                                   // are not rejected for round-off differences

  void Check() const;  // InputError("<options>", field, ...)
};

struct TableCentreResult {
  bool found = false;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // the turntable axis' image
  double centre_std_px = 0;  // one standard error (largest axis) of centre_px
  // The inverse-covariance weighted mean of the inlier corners' centres (== centre_px
  // without the concentric refinement).
  Eigen::Vector2d mean_centre_px = Eigen::Vector2d::Zero();
  double spread_px = 0;  // median distance of the inlier corners' centres from that mean
  // The shared ellipse shape of the concentric refinement: minor / major axis (the
  // cosine of the table's tilt from the optical axis) and the major axis' angle from +u
  // towards +v. 0 without the refinement.
  double minor_to_major = 0;
  double major_angle_rad = 0;
  int concentric_iterations = 0;
  std::vector<EllipseFit> fits;       // per track; found = false for the skipped ones
  std::vector<int> inlier_corners;    // tracks combined into centre_px
  std::vector<int> rejected_corners;  // fitted but rejected as outliers
  int skipped_corners = 0;            // not fitted (too short, degenerate, not an ellipse)
  std::string message;
};

// One ellipse per corner track, combined: corners whose fit rms or centre lies beyond
// the median + outlier_mads robust spreads are rejected, the rest averaged weighted by
// their inverse centre covariances, then (concentric_refinement) refined together as
// concentric ellipses of one shape. Bad tracks are skipped, not fatal; found = false
// when none is left. Throws InputError("<table centre>", "tracks[i]", ...) for a
// non-finite pixel.
TableCentreResult FitTableCentre(const std::vector<std::vector<Eigen::Vector2d>>& tracks,
                                 const TableCentreOptions& options = {});

// The point of the plane Z = 0 of `cam_from_table` (e.g. a calibrated board pose: the
// board plane is the table plane) that images at `centre_px`: the camera ray through it
// intersected with the plane. The turntable axis passes through it, along the plane
// normal. Throws InputError("<table centre>", "cam_from_table", ...) when the plane is
// seen edge-on.
Eigen::Vector3d TableCentreOnPlane(const Camera& camera, const Rigid3& cam_from_table,
                                   const Eigen::Vector2d& centre_px);

}  // namespace cadinspect
