// Calibrating a pinhole camera from views of a chessboard (issue 22, `cadinspect
// calibrate`): OpenCV's chessboard detector (with sub-pixel refinement) and
// calibrateCamera (Zhang's method with OpenCV's distortion k1 k2 p1 p2 [k3]), the RMS
// reprojection error over all corners and each image's own.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"

namespace cadinspect {

// A chessboard: its inner corners (columns x rows) and its square's side.
struct ChessboardSpec {
  int inner_x = 9, inner_y = 6;
  double square_mm = 25;
  // "9x6:25mm" (or "9x6:25"). InputError("<option>", option, ...) otherwise.
  static ChessboardSpec Parse(const std::string& text, const std::string& option = "--board");
  std::vector<cv::Point3f> Corners() const;  // board frame, z = 0, row-major from the first corner
};

struct CameraCalibrationOptions {
  int subpixel_window = 5;      // cornerSubPix's half window, px
  bool fix_k3 = true;           // k3 stays 0 (most lenses need only k1, k2; k3 overfits few views)
  bool zero_tangential = false; // p1 = p2 = 0
  int min_images = 3;           // boards found, at least
  void Check() const;           // InputError("<options>", field, ...)
};

struct CalibrationImage {
  std::string name;
  bool found = false;  // the board's corners were all found
  double rms_px = 0;   // its corners' RMS reprojection error at the calibrated camera
};

struct CameraCalibrationResult {
  bool ok = false;
  std::string message;  // why not ok
  Camera camera;
  double rms_px = 0;    // over every corner of every image used
  std::vector<CalibrationImage> images;
  int used = 0;         // images whose board was found
};

// images: 8-bit grey, all of one size; names for the report (one per image).
CameraCalibrationResult CalibrateCamera(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                                        const ChessboardSpec& board, const CameraCalibrationOptions& options = {});

}  // namespace cadinspect
