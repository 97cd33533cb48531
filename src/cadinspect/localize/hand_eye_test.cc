// Hand-eye calibration recovers the camera's pose in the gripper from simulated
// checkerboard views (paper 003 §3.2).
#include <gtest/gtest.h>

#include "cadinspect/testing/testing.h"

#include <numbers>

#include "cadinspect/localize/hand_eye.h"
#include "cadinspect/sim/station.h"

namespace cadinspect {
namespace {

using testing::kDeg;

const HandEyeSimulation& Simulation() {
  static const HandEyeSimulation simulation = SimulateHandEyeViews(DefaultInspectionCamera());
  return simulation;
}

TEST(CheckerboardTest, DetectsTheBoardAtItsTruePose) {
  const Camera camera = DefaultInspectionCamera();
  const HandEyeSimulationOptions options;
  const HandEyeSimulation& simulation = Simulation();
  ASSERT_EQ(simulation.views.size(), 15u);
  for (std::size_t v = 0; v < simulation.views.size(); ++v) {
    const CheckerboardDetection detection = DetectCheckerboard(simulation.views[v].image, camera, options.board);
    ASSERT_TRUE(detection.found) << "view " << v;
    const Rigid3 truth = simulation.true_cam_from_world[v] * options.world_from_board;
    const Eigen::Vector3d centre = detection.cam_from_board.Inverse().translation();
    const Eigen::Vector3d true_centre = truth.Inverse().translation();
    EXPECT_LT((centre - true_centre).norm(), 1.0) << "view " << v;
    EXPECT_LT(detection.cam_from_board.RotationAngleTo(truth), 0.1 * kDeg) << "view " << v;
    EXPECT_LT(detection.rms_px, 0.3);
  }
}

TEST(CheckerboardTest, RotatedBoardKeepsItsCornerOrder) {
  // Seen upside down, the detector's order is fixed by the colour of the corner square.
  const Camera camera = DefaultInspectionCamera();
  const CheckerboardOptions board;
  const Eigen::Vector3d centre(80, 50, 0);
  for (double roll_deg : {0.0, 90.0, 180.0, 270.0}) {
    const Rigid3 cam_from_board = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), roll_deg * kDeg) *
                                  Rigid3::LookAt(centre + Eigen::Vector3d(30, -40, 500), centre, {0, 1, 0});
    cv::Mat image;
    RenderCheckerboard(camera, cam_from_board, board).convertTo(image, CV_8U, 255);
    const CheckerboardDetection detection = DetectCheckerboard(image, camera, board);
    ASSERT_TRUE(detection.found) << roll_deg;
    EXPECT_LT(detection.cam_from_board.RotationAngleTo(cam_from_board), 0.1 * kDeg) << roll_deg;
    EXPECT_LT(detection.cam_from_board.TranslationDistanceTo(cam_from_board), 1.0) << roll_deg;
  }
}

TEST(HandEyeTest, RecoversTheCameraInTheGripper) {
  const Camera camera = DefaultInspectionCamera();
  const HandEyeSimulationOptions truth;
  for (HandEyeMethod method : {HandEyeMethod::kTsai, HandEyeMethod::kPark}) {
    HandEyeOptions options;
    options.method = method;
    const HandEyeResult result = CalibrateHandEye(Simulation().views, camera, options);
    ASSERT_TRUE(result.success) << result.stop_reason;
    EXPECT_EQ(result.views_used, 15);
    const double mm = result.gripper_from_cam.TranslationDistanceTo(truth.gripper_from_cam);
    const double deg = result.gripper_from_cam.RotationAngleTo(truth.gripper_from_cam) / kDeg;
    std::printf("%s: X off by %.4f mm, %.5f deg; board spread %.4f mm, %.5f deg\n", ToString(method).c_str(), mm,
                deg, result.board_spread_mm, result.board_spread_deg);
    EXPECT_LT(mm, 1.0) << ToString(method);
    EXPECT_LT(deg, 0.2) << ToString(method);
    EXPECT_LT(result.board_spread_mm, 1.0);
    EXPECT_LT(result.world_from_board.TranslationDistanceTo(truth.world_from_board), 2.0);
  }
}

TEST(HandEyeTest, TooFewBoardsIsAValue) {
  const Camera camera = DefaultInspectionCamera();
  std::vector<HandEyeView> views(2, Simulation().views[0]);
  views.push_back({cv::Mat(camera.height(), camera.width(), CV_8U, cv::Scalar(90)), Rigid3()});
  const HandEyeResult result = CalibrateHandEye(views, camera);
  EXPECT_FALSE(result.success);
  EXPECT_EQ(result.rejected_views, std::vector<int>{2});
  EXPECT_FALSE(result.stop_reason.empty());
}

}  // namespace
}  // namespace cadinspect
