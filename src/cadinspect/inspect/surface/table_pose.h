// Pose of a part resting on a turntable, from one image of a calibrated camera (the
// paper's "Camera Calibration and Part Pose Estimation", eq. 2-3; paper 002).
//
// Model (eq. 3): a part point X (part frame) lies in the table frame at
//   table_from_part(x, y, theta) * X = [Rz(theta) | (x, y, 0)] * table_from_rest * X,
// with table_from_rest how the part lies on the table (identity for a part whose frame's
// z = 0 is its bottom), and images at q = Project(cam_from_table * that). For a
// telecentric camera this is eq. 3, q = M [Rz(theta) | (x, y, 0)] X; any undistorted or
// distorted Camera works the same way.
//
// Algorithm (the paper's): the image is binarised (Otsu by default), denoised by a
// closing then an opening (dilation and erosion), and the silhouette is the largest
// blob with its holes filled. Corners p_i are found on the silhouette with Harris
// (cv::goodFeaturesToTrack, useHarrisDetector) on a slightly blurred silhouette and
// refined with cv::cornerSubPix. The model corners X_i at a pose are the mesh's sharp
// vertices whose projection lies on the outline of the model's projected silhouette
// (the projected triangles filled into a mask) at a convex or concave turn.
// E(x, y, theta) = 1/N sum |p_i - q_i|^2 (eq. 2) is minimised by Levenberg-Marquardt
// over (x, y, theta), re-associating p_i with q_i (mutual nearest neighbours within a
// gate) every iteration. The coarse start: for theta offsets of +-scan_range_deg in
// scan_step_deg steps around the guess, (x, y) is set so that the projected model
// silhouette's centroid falls on the image silhouette's, the iterations run, and the
// start with the lowest truncated corner cost is kept.
//
// Beyond the paper: a final refinement (refine_outline) aligns the outline of the
// model's projected silhouette to the image silhouette's: points sampled along the
// mesh edges that lie on the projected outline are moved onto the zero level of the
// image silhouette's signed distance function (Gauss-Newton over x, y, theta). It uses
// hundreds of points where the corners are a handful, each limited by the pixel
// quantisation of a binary silhouette, and silhouette corners that are no mesh vertex
// (one edge crossing another in the image) do not enter it. On the simulated turntable
// (table_pose_test.cc) both reach 0.1 mm and 0.1 degree from starts 20 mm and 20 degrees
// off; the refinement lowers the worst position error from about 0.04 to 0.02 mm and
// the worst angle error from about 0.055 to 0.047 degree.
//
// Not modelled: parts that are not resting in the given way (table_from_rest is
// fixed), shadows or reflections on the table darker or brighter than assumed by the
// binarisation, a silhouette cut by the image border (its corners and outline points
// near the border are ignored, which weakens but does not bias the fit).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct TablePoseOptions {
  // Binarisation and silhouette.
  int threshold = -1;                    // grey level 0..254 above which a pixel is part;
                                         // -1 = Otsu's threshold
  double min_contrast = 20.0;            // the part's and the table's mean grey must differ
                                         // by at least this (else no part: found = false)
  int morphology_radius_px = 2;          // radius of the closing then opening; 0 = none
  double min_silhouette_area_px = 500;   // a smaller largest blob is no part
  double max_silhouette_fraction = 0.9;  // a blob covering more of the image is no part
  int border_margin_px = 3;              // corners and outline points this close to the
                                         // image border are ignored (a cut silhouette)

  // Image corners (Harris on the silhouette).
  int max_corners = 40;               // at most this many corners
  double corner_quality = 0.02;       // Harris response relative to the strongest, (0, 1)
  double corner_min_distance_px = 8;  // between two corners
  int harris_block_size = 7;          // Harris window, pixels (odd, >= 3)
  double harris_k = 0.04;             // Harris' k, (0, 0.25)
  double corner_blur_sigma_px = 1.5;  // Gaussian blur of the silhouette before Harris
                                      // and the sub-pixel refinement; 0 = none
  int subpix_half_window_px = 4;      // cv::cornerSubPix half window; 0 = no refinement

  // Model corners.
  double sharp_angle_deg = 30;  // a vertex is sharp when two faces at it differ by
                                // more than this (degrees, (0, 180))
  double turn_radius_px = 5;    // the outline turn at a projected vertex is judged
                                // on a circle of this radius around it
  double min_turn_deg = 20;     // a model corner turns the outline by at least this
                                // (convex or concave; degrees, (0, 180))

  // Optimisation of eq. 2.
  double match_gate_px = 30;    // a detected and a model corner match when mutual
                                // nearest neighbours closer than this
  int max_iterations = 30;      // Levenberg-Marquardt iterations per start (>= 1)
  double scan_range_deg = 25;   // coarse start: theta offsets in [-range, range]
  double scan_step_deg = 5;     // in these steps (> 0); range 0 = the guess only
  int min_matched_corners = 2;  // fewer matched corners: found = false (>= 2)

  // Outline refinement (beyond the paper, see above).
  bool refine_outline = true;       // align the projected model outline to the image's
  double outline_step_px = 3;       // spacing of outline points along mesh edges (> 0)
  double outline_gate_px = 4;       // outline points farther off are left out (> 0)
  int outline_iterations = 20;      // Gauss-Newton iterations (>= 1)
  double max_outline_rms_px = 2.0;  // a worse final outline fit: found = false
  double max_corner_median_px = 2.0;  // a larger median distance of the matched corners at the
                                      // final pose: found = false (one mismatch is tolerated)

  void Check() const;  // InputError("<options>", field, ...)
};

struct TablePoseResult {
  bool found = false;
  std::string why;  // why not found
  double x_mm = 0;  // the part's position on the table (eq. 3)
  double y_mm = 0;
  double theta_deg = 0;        // rotation about the table axis; theta0_deg plus the change
                               // found (not wrapped)
  Rigid3 table_from_part;      // [Rz(theta) | (x, y, 0)] * table_from_rest
  double rms_px = 0;           // sqrt(E) of eq. 2 over the matched corners at the final pose
  double median_corner_px = 0;  // median distance of the matched corners at the final pose
  double outline_rms_px = 0;   // rms distance of the outline points (0 without refinement)
  int image_corners = 0;       // corners detected on the silhouette
  int matched_corners = 0;     // matched to model corners at the final pose
  int iterations = 0;          // Levenberg-Marquardt iterations of the kept start
  int outline_iterations = 0;  // Gauss-Newton iterations of the outline refinement
  int outline_points = 0;      // outline points used in its last iteration
  double silhouette_area_px = 0;
  std::vector<Eigen::Vector2d> corners_px;  // the detected corners p_i (sub-pixel)
};

// Estimates (x, y, theta) from a guess (x0_mm, y0_mm, theta0_deg); converges from
// guesses up to about 20 mm and 20 degrees off (the paper's range) on a part that is
// fully in view. image: 8-bit grey or colour (BGR or BGRA, converted to grey), the camera's
// size. Throws InputError("<image>", ...) for an empty image, another type or size,
// InputError("<part>", ...) for an empty mesh, InputError("<camera>", ...) for an invalid
// camera, InputError("<guess>", ...) for a non-finite guess, and options.Check()'s errors. No
// silhouette, too few corners or a poor fit give found = false with `why`. Deterministic.
TablePoseResult EstimateTablePose(const cv::Mat& image, const Mesh& part, const Camera& camera,
                                  const Rigid3& cam_from_table, const Rigid3& table_from_rest,
                                  double x0_mm, double y0_mm, double theta0_deg,
                                  const TablePoseOptions& options = {});

// table_from_part(x, y, theta) = [Rz(theta) | (x, y, 0)] * table_from_rest.
Rigid3 TableFromPart(double x_mm, double y_mm, double theta_deg, const Rigid3& table_from_rest);

}  // namespace cadinspect
