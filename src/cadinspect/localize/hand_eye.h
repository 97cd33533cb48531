// Hand-eye calibration of a camera on a robot arm (RoboCam, paper 003 §3.2): the arm
// holds the camera at K poses in front of a checkerboard of known size; each image gives
// the board's pose in the camera (corner detection + PnP), the arm gives the gripper's
// pose in its base, and AX = XB is solved for X = gripper_from_cam (OpenCV's
// cv::calibrateHandEye). The arm's target for a camera pose is then
// world_from_gripper = world_from_cam * X⁻¹.
//
// Frames: `world` is the robot's base frame; `gripper` the end effector (tool flange);
// `cam` the camera (OpenCV: x right, y down, z forward); `board` the checkerboard: inner
// corner (i, j) at (i * square_mm, j * square_mm, 0), i along the pattern's width.
//
// The simulator half (SimulateHandEyeViews, RenderCheckerboard) stands in for the arm
// and the camera: it draws the board as a camera sees it (exact ray-plane intersection,
// supersampled) and adds seeded noise.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct CheckerboardOptions {
  int inner_corners_x = 9;  // inner corners along the pattern's width (paper: 6 x 9)
  int inner_corners_y = 6;  // inner corners along its height
  double square_mm = 20;    // side of one square
  int margin_squares = 1;   // white border around the squares, in squares (the detector needs it)

  void Check() const;  // InputError("<options>", "board.<field>", ...)
};

// One view: the image and the arm's reading of its gripper pose.
struct HandEyeView {
  cv::Mat image;             // CV_8U grey
  Rigid3 world_from_gripper; // from the robot controller
};

struct CheckerboardDetection {
  bool found = false;
  std::vector<cv::Point2f> corners;  // row-major: corner (i, j) at index j * inner_corners_x + i
  Rigid3 cam_from_board;             // PnP on the corners (when found)
  double rms_px = 0;                 // reprojection RMS of that pose
};

struct CornerDetectionOptions {
  int subpix_window = 5;      // cv::cornerSubPix half window (pixels)
  int subpix_iterations = 40; // its termination: iterations ...
  double subpix_epsilon = 1e-3;  // ... or movement below this (pixels)

  void Check() const;  // InputError("<options>", "corners.<field>", ...)
};

// cv::findChessboardCorners + cv::cornerSubPix, ordered so that the square outside
// corner (0, 0) (diagonally before it) is black, as RenderCheckerboard draws it (this
// removes the detector's 180-degree ambiguity), then cv::solvePnP (iterative) for
// cam_from_board. Pinhole cameras (distortion passed to OpenCV).
CheckerboardDetection DetectCheckerboard(const cv::Mat& image, const Camera& camera,
                                         const CheckerboardOptions& board,
                                         const CornerDetectionOptions& options = {});

enum class HandEyeMethod { kTsai, kPark, kHoraud, kAndreff, kDaniilidis };  // cv::CALIB_HAND_EYE_*
std::string ToString(HandEyeMethod method);

struct HandEyeOptions {
  HandEyeMethod method = HandEyeMethod::kTsai;
  CheckerboardOptions board;
  CornerDetectionOptions corners;
  int min_views = 3;           // fewer views with a detected board: no calibration
  double max_view_rms_px = 1.0;  // views whose board PnP leaves more than this are dropped

  void Check() const;  // InputError("<options>", field, ...)
};

struct HandEyeResult {
  bool success = false;
  std::string stop_reason;          // why it failed, or "ok"
  Rigid3 gripper_from_cam;          // X
  int views_used = 0;
  std::vector<int> rejected_views;  // indices without a board or with a poor PnP
  std::vector<Rigid3> cam_from_board;  // per used view
  // Consistency: the board's pose in the world from each used view
  // (world_from_gripper * X * cam_from_board); their spread about the mean.
  Rigid3 world_from_board;          // from the first used view
  double board_spread_mm = 0;       // RMS distance of the boards' origins from their mean
  double board_spread_deg = 0;      // RMS rotation angle to the first view's board
};

HandEyeResult CalibrateHandEye(const std::vector<HandEyeView>& views, const Camera& camera,
                               const HandEyeOptions& options = {});

// --- Simulation -------------------------------------------------------------------

// The board as seen through `camera` from cam_from_board: CV_32F grey 0..1, black
// squares, white squares and border, `background` elsewhere; each pixel the mean of
// supersampling x supersampling exact ray-plane samples. Deterministic, parallel.
cv::Mat RenderCheckerboard(const Camera& camera, const Rigid3& cam_from_board, const CheckerboardOptions& board,
                           int supersampling = 3, double background = 0.35);

struct HandEyeSimulationOptions {
  CheckerboardOptions board;
  Rigid3 world_from_board = Rigid3::Translation(Eigen::Vector3d(500, 0, 0));  // board lying on the table
  // The truth to recover: camera in the gripper frame.
  Rigid3 gripper_from_cam = Rigid3(
      Eigen::AngleAxisd(0.2, Eigen::Vector3d(0.3, -0.2, 1.0).normalized()).toRotationMatrix(),
      Eigen::Vector3d(45, -30, 110));
  int views = 15;               // K (paper: 15)
  double distance_mm = 550;     // camera to board centre
  double tilt_deg = 30;         // viewing direction: up to this far off the board normal
  double roll_deg = 45;         // rotation about the optical axis, +-
  double position_jitter_mm = 60;  // camera position offsets, +- per axis
  double aim_jitter_mm = 25;    // the point looked at, +- per axis around the board centre
  double noise_sigma = 0.01;    // image noise, grey 0..1
  int supersampling = 3;        // RenderCheckerboard samples per pixel side
  int max_tries = 1000;         // pose draws to find `views` poses seeing the whole board
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<options>", field, ...)
};

struct HandEyeSimulation {
  std::vector<HandEyeView> views;          // images + exact gripper poses
  std::vector<Rigid3> true_cam_from_world; // where each camera really was
};

// K views of the board from poses that see all of it (and its margin), drawn from the
// seed; gripper poses world_from_gripper = world_from_cam * gripper_from_cam⁻¹.
HandEyeSimulation SimulateHandEyeViews(const Camera& camera, const HandEyeSimulationOptions& options = {});

}  // namespace cadinspect
