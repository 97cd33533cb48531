// Chessboard calibration on simulated board images (sim/board_images.h): 15 views of a
// 9 x 6 board through a camera with radial distortion, anti-aliased, with sensor noise.
// The calibration recovers fx, fy, cx, cy within 0.5 % and distortion, and its RMS
// reprojection error stays within 0.1 px of the simulation's geometric noise (none: the
// corners are exact, only the pixels are noisy).
#include "cadinspect/camera/camera_calibration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "cadinspect/sim/board_images.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

TEST(CameraCalibrationTest, RecoversTheSimulatedCamera) {
  const Camera truth = Camera::Pinhole(800, 600, 900, 905, 410.3, 291.7, {-0.12, 0.05, 0, 0, 0});
  const ChessboardSpec board = ChessboardSpec::Parse("9x6:25mm");
  const std::vector<Rigid3> poses = BoardCalibrationPoses(truth, board, 15, 35, 7);
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  BoardImageOptions options;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    images.push_back(RenderBoardImage(truth, poses[k], board, options, static_cast<int>(k)));
    names.push_back("board_" + std::to_string(k) + ".png");
  }
  images.push_back(cv::Mat(600, 800, CV_8UC1, cv::Scalar(110)));  // no board in it
  names.push_back("empty.png");
  const CameraCalibrationResult result = CalibrateCamera(images, names, board);
  ASSERT_TRUE(result.ok) << result.message;
  EXPECT_EQ(result.used, 15);
  ASSERT_EQ(result.images.size(), 16u);
  EXPECT_FALSE(result.images.back().found);
  const Camera& c = result.camera;
  EXPECT_NEAR(c.fx() / truth.fx(), 1.0, 0.005);
  EXPECT_NEAR(c.fy() / truth.fy(), 1.0, 0.005);
  EXPECT_NEAR(c.cx() / truth.cx(), 1.0, 0.005);
  EXPECT_NEAR(c.cy() / truth.cy(), 1.0, 0.005);
  EXPECT_NEAR(c.distortion()[0], truth.distortion()[0], 0.02);
  EXPECT_NEAR(c.distortion()[1], truth.distortion()[1], 0.05);
  EXPECT_LT(result.rms_px, 0.1);  // the simulation's corners are exact
  // The per-image residuals pool to the overall RMS.
  double sum = 0;
  for (const CalibrationImage& image : result.images)
    if (image.found) sum += image.rms_px * image.rms_px;
  EXPECT_NEAR(std::sqrt(sum / result.used), result.rms_px, 0.01);
  std::cout << "fx " << c.fx() << " fy " << c.fy() << " cx " << c.cx() << " cy " << c.cy() << " k1 " << c.distortion()[0]
            << " k2 " << c.distortion()[1] << "; RMS " << result.rms_px << " px over " << result.used << " images\n";
}

TEST(CameraCalibrationTest, TooFewBoardsAndBadInput) {
  const ChessboardSpec board = ChessboardSpec::Parse("9x6:25");
  const std::vector<cv::Mat> blank(3, cv::Mat(120, 160, CV_8UC1, cv::Scalar(100)));
  const CameraCalibrationResult none = CalibrateCamera(blank, {"a.png", "b.png", "c.png"}, board);
  EXPECT_FALSE(none.ok);
  EXPECT_NE(none.message.find("found in 0 of 3"), std::string::npos) << none.message;
  testing::ExpectInputErrorKey([] { ChessboardSpec::Parse("9x6"); }, "--board");
  testing::ExpectInputErrorKey([] { ChessboardSpec::Parse("1x6:25mm"); }, "--board");
  testing::ExpectInputErrorKey([] { ChessboardSpec::Parse("9x6:0mm"); }, "--board");
  std::vector<cv::Mat> mixed = {cv::Mat(120, 160, CV_8UC1, cv::Scalar(0)), cv::Mat(100, 160, CV_8UC1, cv::Scalar(0))};
  EXPECT_THROW(CalibrateCamera(mixed, {"a.png", "b.png"}, board), InputError);
}

}  // namespace
}  // namespace cadinspect
