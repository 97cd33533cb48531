// Simulated chessboard images for camera calibration (issue 22): a planar board (the
// inner corners of camera/camera_calibration.h's ChessboardSpec, a white margin one square
// wide) seen by a pinhole camera with distortion at given poses, each pixel the average of
// n x n ray samples (anti-aliased edges), on a grey background, with Gaussian sensor noise.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/camera/camera_calibration.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct BoardImageOptions {
  int samples = 4;            // n x n rays per pixel
  double noise_sigma = 2.0;   // grey levels
  double black = 30, white = 220, background = 110;
  std::uint64_t seed = 1;
};

// The board's image at cam_from_board (board frame: the first inner corner at the origin,
// x along a row of corners, y down the columns, the board in z = 0; either side shows it).
cv::Mat RenderBoardImage(const Camera& camera, const Rigid3& cam_from_board, const ChessboardSpec& board,
                         const BoardImageOptions& options, int image_index);

// `count` poses that look at the board from 0.9 to 1.6 times `distance_mm`, tilted up to
// `max_tilt_deg` about random axes and turned about the view axis, keeping the board in
// the image (a calibration session's variety).
std::vector<Rigid3> BoardCalibrationPoses(const Camera& camera, const ChessboardSpec& board, int count,
                                          double max_tilt_deg, std::uint64_t seed);

}  // namespace cadinspect
