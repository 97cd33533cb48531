// The turntable station's calibration on the simulated station's board images: the
// camera, the axis and the table frame against the simulator's truth.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>

#include "cadinspect/inspect/surface/turntable_calibration.h"
#include "cadinspect/sim/turntable.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * kRadToDeg;
}

struct BoardTurn {
  std::vector<cv::Mat> images;
  std::vector<double> angles;
};

BoardTurn RenderTurn(const TurntableStation& station, const TurntableBoard& board, double step_deg) {
  BoardTurn turn;
  for (double angle = 0; angle < 360 - 1e-9; angle += step_deg) {
    turn.images.push_back(station.BoardImage(board, angle));
    turn.angles.push_back(angle);
  }
  return turn;
}

CheckerboardSpec SpecOf(const TurntableBoard& board = {}) {
  return CheckerboardSpec{board.squares_x - 1, board.squares_y - 1, board.square_mm};
}

class TurntableCalibrationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    station_ = new TurntableStation(std::make_shared<const Mesh>(MakeTurntablePart()), Rigid3::Identity(), {},
                                    TurntableStationOptions{});
    turn_ = new BoardTurn(RenderTurn(*station_, TurntableBoard{}, 10.0));
    const auto start = std::chrono::steady_clock::now();
    corners_ = new std::vector<std::vector<Eigen::Vector2d>>(DetectCheckerboardTurn(turn_->images, SpecOf({})));
    detect_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  static void TearDownTestSuite() {
    delete station_;
    delete turn_;
    delete corners_;
  }
  static TurntableCalibrationResult Calibrate(const std::vector<double>& angles) {
    return CalibrateTurntableFromCorners(*corners_, angles, SpecOf({}), 800, 600);
  }
  static TurntableStation* station_;
  static BoardTurn* turn_;
  static std::vector<std::vector<Eigen::Vector2d>>* corners_;
  static double detect_seconds_;
};
TurntableStation* TurntableCalibrationTest::station_ = nullptr;
BoardTurn* TurntableCalibrationTest::turn_ = nullptr;
std::vector<std::vector<Eigen::Vector2d>>* TurntableCalibrationTest::corners_ = nullptr;
double TurntableCalibrationTest::detect_seconds_ = 0;

TEST_F(TurntableCalibrationTest, RecoversCameraAxisAndTable) {
  const TurntableBoard board;
  const TurntableCalibrationResult result = Calibrate(turn_->angles);
  ASSERT_TRUE(result.ok) << result.message;
  EXPECT_EQ(result.detected, result.images);
  const double magnification_error = std::abs(result.calibration.fx / station_->camera().fx() - 1);
  // The table's axis in the camera frame (the table frame's yaw is the board's, by convention).
  const Eigen::Vector3d axis = result.cam_from_table.rotation().col(2);
  const Eigen::Vector3d true_axis = station_->cam_from_table().rotation().col(2);
  const double axis_error_deg = std::acos(std::min(1.0, axis.dot(true_axis))) * kRadToDeg;
  // Each calibration view's board rotation against the truth (the detection may have
  // numbered the board from another corner: a half turn about one of its axes, which
  // maps the corners onto themselves).
  double worst_view_deg = 0;
  const std::size_t views = result.calibration.cam_from_board.size();
  for (std::size_t v = 0; v < views; ++v) {
    const int k = static_cast<int>(v * turn_->images.size() / views);
    const Eigen::Matrix3d truth = (station_->cam_from_table() * TurntableStation::TableRotation(turn_->angles[k]) *
                                   board.TableFromBoard())
                                      .rotation();
    const Eigen::Matrix3d estimate = result.calibration.cam_from_board[v].rotation();
    double best = AngleDeg(estimate, truth);
    for (const Eigen::Vector3d axis : {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()}) {
      best = std::min(best, AngleDeg(estimate, truth * Eigen::AngleAxisd(std::numbers::pi, axis).matrix()));
    }
    worst_view_deg = std::max(worst_view_deg, best);
  }
  Eigen::Vector2d true_centre;
  ASSERT_TRUE(station_->camera().Project(station_->cam_from_table() * Eigen::Vector3d::Zero(), &true_centre));
  const double centre_error = (result.centre_px - true_centre).norm();
  const double table_rotation_deg = AngleDeg(result.cam_from_table.rotation(), station_->cam_from_table().rotation());
  std::cout << "36 board images at 10 degrees (corners found in " << detect_seconds_ << " s): magnification error "
            << magnification_error * 100 << " %, worst view rotation " << worst_view_deg << " deg, axis "
            << axis_error_deg << " deg, table frame " << table_rotation_deg << " deg, centre " << centre_error << " px, reprojection RMS "
            << result.calibration.rms_px << " px, turn RMS " << result.turn_rms_px << " px (max "
            << result.turn_max_px << ")\n";
  EXPECT_LT(magnification_error, 1e-3);  // the 0.1 %
  EXPECT_LT(worst_view_deg, 0.05);
  EXPECT_LT(axis_error_deg, 0.05);
  EXPECT_LT(centre_error, 0.1);
  EXPECT_LT(result.turn_rms_px, 0.2);
  // The table frame: z up, out of the table (the camera looks down on it), and with the
  // board laid square to the table's axes, the table's axes themselves.
  EXPECT_LT(axis.z(), 0);
  EXPECT_LT(table_rotation_deg, 0.05);
  // A point on the axis above the table images where the truth puts it (up to the
  // unobservable depth, which does not move a telecentric image).
  Eigen::Vector2d estimate_px, truth_px;
  result.camera.Project(result.cam_from_table * Eigen::Vector3d(0, 0, 10), &estimate_px);
  station_->camera().Project(station_->cam_from_table() * Eigen::Vector3d(0, 0, 10), &truth_px);
  EXPECT_LT((estimate_px - truth_px).norm(), 0.15);
}

TEST_F(TurntableCalibrationTest, WrongTurningDirectionIsCaught) {
  std::vector<double> reversed = turn_->angles;
  for (double& a : reversed) a = -a;
  const TurntableCalibrationResult result = Calibrate(reversed);
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.message.find("turn"), std::string::npos) << result.message;
  EXPECT_GT(result.turn_rms_px, 10.0);
}

TEST_F(TurntableCalibrationTest, TooFewBoardsSaySo) {
  std::vector<cv::Mat> blank(turn_->images.size(), cv::Mat(600, 800, CV_8U, cv::Scalar(30)));
  const TurntableCalibrationResult result = CalibrateTurntable(blank, turn_->angles, SpecOf(TurntableBoard{}));
  EXPECT_FALSE(result.ok);
  EXPECT_EQ(result.detected, 0);
  EXPECT_NE(result.message.find("found in 0 of 36"), std::string::npos) << result.message;
}

// The table frame's axes are the board's: a board laid turned by a half turn (or by
// 90 degrees) gives a table frame turned the same, found from the squares' colours and
// the board's handedness, not from how OpenCV happened to number the corners.
TEST_F(TurntableCalibrationTest, TableFrameFollowsTheBoard) {
  for (const double yaw : {180.0, 90.0}) {
    TurntableBoard board;
    board.yaw_deg = yaw;
    const BoardTurn turn = RenderTurn(*station_, board, 20.0);
    const TurntableCalibrationResult result = CalibrateTurntable(turn.images, turn.angles, SpecOf(board));
    ASSERT_TRUE(result.ok) << result.message;
    const Eigen::Matrix3d expected =
        (station_->cam_from_table() * TurntableStation::TableRotation(yaw)).rotation();
    EXPECT_LT(AngleDeg(result.cam_from_table.rotation(), expected), 0.1) << "yaw " << yaw;
  }
}

// Images without the board found (hidden, blurred) are skipped; a third of them missing
// changes the figures little.
TEST_F(TurntableCalibrationTest, MissingBoardsAreSkipped) {
  std::vector<std::vector<Eigen::Vector2d>> some = *corners_;
  for (std::size_t k = 0; k < some.size(); k += 3) some[k].clear();
  const TurntableCalibrationResult result = CalibrateTurntableFromCorners(some, turn_->angles, SpecOf(), 800, 600);
  ASSERT_TRUE(result.ok) << result.message;
  EXPECT_EQ(result.detected, 24);
  Eigen::Vector2d true_centre;
  station_->camera().Project(station_->cam_from_table() * Eigen::Vector3d::Zero(), &true_centre);
  EXPECT_LT((result.centre_px - true_centre).norm(), 0.1);
  EXPECT_LT(std::abs(result.calibration.fx / station_->camera().fx() - 1), 1e-3);
}

TEST(TurntableCalibrationInputTest, BadInputNamesTheKey) {
  const std::vector<cv::Mat> images(3, cv::Mat(60, 80, CV_8U, cv::Scalar(0)));
  try {
    CalibrateTurntable(images, {0.0, 1.0}, CheckerboardSpec{});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "angles_deg");
  }
  try {
    CalibrateTurntable(images, {0.0, 1.0, 2.0}, CheckerboardSpec{7, 5, 3.0});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "inner_y");
  }
  TurntableCalibrationOptions options;
  options.camera.square_pixels = false;
  EXPECT_THROW(CalibrateTurntable(images, {0.0, 1.0, 2.0}, CheckerboardSpec{}, options), InputError);
}

}  // namespace
}  // namespace cadinspect
