// The turntable station's calibration (paper 002, "Camera Calibration and Part Pose
// Estimation"): a checkerboard lying on the table is imaged while the table turns; its
// inner corners (cv::findChessboardCorners, then cv::cornerSubPix) calibrate the telecentric camera
// (eq. 1, camera/telecentric_calibration.h; square pixels, since a board turning on a
// table keeps its normal) and trace ellipses whose common centre is the turntable's axis
// in the image. The result is the camera and cam_from_table: the table frame has its
// origin where the axis meets the board plane, z along the axis (up, away from the
// table), x and y the board's axes in the first image turned back by that image's
// table angle: lay the board square to the table's axes, and a pose guess given in
// those axes (a robot's placement) holds in the table frame.
//
// A check beyond the paper: the calibrated camera, axis and table angles predict every
// detected corner of every image; their RMS distance (`turn_rms_px`) exposes a wrong
// turning direction, a wobbling table or wrong angles.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/camera/telecentric_calibration.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

// A checkerboard whose square outside its first inner corner is black, with inner
// corner counts of which one is odd and one even, so that the first corner can be told
// from the last: the board's frame (and the table frame made from it) is then fixed.
struct CheckerboardSpec {
  int inner_x = 9;         // inner corners along the board's x
  int inner_y = 6;         // and along its y
  double square_mm = 3.0;  // square side

  // The inner corners in the board frame, row-major from the first (z = 0).
  std::vector<Eigen::Vector3d> Corners() const;
  void Check() const;  // InputError("<options>", field, ...)
};

// Inner corners of the board in an 8-bit grey image, row-major as Corners() orders
// them (the first where the outside square is black), or empty when the board is not
// found. `previous`, if not empty, then picks of the two orders (the found one, turned
// by 180 degrees) the one closer to it, so a corner keeps its index over a turn even
// where the squares' grey cannot be read.
std::vector<Eigen::Vector2d> DetectCheckerboard(const cv::Mat& image, const CheckerboardSpec& board,
                                                const std::vector<Eigen::Vector2d>& previous = {});

struct TurntableCalibrationOptions {
  TelecentricCalibrationOptions camera = SquarePixels();  // eq. 1
  TableCentreOptions centre;                               // the ellipses' centre
  int calibration_views = 0;   // images (spread over the turn) that calibrate the camera; 0: all
  // The calibration fails (ok = false) when the corners' RMS distance from where the
  // calibrated camera and axis put them at their table angles exceeds this (px).
  double max_turn_rms_px = 1.0;

  static TelecentricCalibrationOptions SquarePixels() {
    TelecentricCalibrationOptions options;
    options.square_pixels = true;
    return options;
  }
  void Check() const;  // InputError("<options>", field, ...)
};

struct TurntableCalibrationResult {
  bool ok = false;
  std::string message;  // why not ok
  Camera camera;
  Rigid3 cam_from_table;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // the axis' image on the board plane
  TelecentricCalibrationResult calibration;             // of the calibration views
  TableCentreResult centre;
  int images = 0;                // board images given
  int detected = 0;              // with the board found
  double turn_rms_px = 0;        // every detected corner against its prediction (see above)
  double turn_max_px = 0;        // and the largest such distance
};

// The board's corners in each image (empty where not found), in one order over the
// turn (DetectCheckerboard with the previous image's corners). Parallel over images.
std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboardTurn(const std::vector<cv::Mat>& images,
                                                                  const CheckerboardSpec& board);

// images[k] was taken at table angle angles_deg[k] (counter-clockwise seen from above):
// DetectCheckerboardTurn, then CalibrateTurntableFromCorners. InputError("<calibration>",
// ...) for mismatched sizes or images that are not 8-bit grey; ok = false with a
// message when too few boards are found or a fit fails.
TurntableCalibrationResult CalibrateTurntable(const std::vector<cv::Mat>& images,
                                              const std::vector<double>& angles_deg,
                                              const CheckerboardSpec& board,
                                              const TurntableCalibrationOptions& options = {});
// The same from corners already found in images of width x height pixels.
TurntableCalibrationResult CalibrateTurntableFromCorners(const std::vector<std::vector<Eigen::Vector2d>>& corners,
                                                         const std::vector<double>& angles_deg,
                                                         const CheckerboardSpec& board, int width, int height,
                                                         const TurntableCalibrationOptions& options = {});

}  // namespace cadinspect
