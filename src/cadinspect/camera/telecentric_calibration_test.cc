// Telecentric calibration and turntable centre on synthetic truth: a known telecentric
// camera (m = 0.5, 5.5 um pixels, 1280 x 1024) views a 9 x 7 corner board with 1 mm
// squares (8 x 6 mm, so that it fits the 14 x 11 mm field tilted and turned); every
// figure is compared with the truth it was generated from. OpenCV serves as an
// independent check of the affine fit (cv::solve) and of the ellipse fit
// (cv::fitEllipseDirect).
#include "cadinspect/camera/telecentric_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr int kSensorWidth = 1280;
constexpr int kSensorHeight = 1024;
constexpr double kPixelMm = 0.0055;
constexpr double kMagnification = 0.5;
constexpr double kF = kMagnification / kPixelMm;  // 90.909 px/mm
constexpr double kNoisePx = 0.1;
constexpr double kStandoffMm = 100.0;  // TelecentricCalibrationOptions' default
// The true principal point; the calibration folds it into the translations.
constexpr double kTrueCx = 652.3;
constexpr double kTrueCy = 498.1;
constexpr double kFoldedCx = kSensorWidth / 2.0 - 0.5;
constexpr double kFoldedCy = kSensorHeight / 2.0 - 0.5;

double Degrees(double radians) { return radians * 180.0 / std::numbers::pi; }
double Radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

std::vector<Eigen::Vector3d> BoardCorners() {
  std::vector<Eigen::Vector3d> corners;
  for (int row = 0; row < 7; ++row) {
    for (int column = 0; column < 9; ++column) corners.emplace_back(column, row, 0.0);
  }
  return corners;
}

Camera TrueCamera(double fx = kF, double fy = kF) {
  return Camera::Telecentric(kSensorWidth, kSensorHeight, fx, fy, kTrueCx, kTrueCy);
}

std::vector<Eigen::Vector2d> Project(const Camera& camera, const Rigid3& cam_from_board,
                                     const std::vector<Eigen::Vector3d>& points) {
  std::vector<Eigen::Vector2d> pixels;
  for (const auto& point : points) {
    Eigen::Vector2d pixel;
    EXPECT_TRUE(camera.Project(cam_from_board * point, &pixel));
    pixels.push_back(pixel);
  }
  return pixels;
}

void AddNoise(std::vector<Eigen::Vector2d>* pixels, double sigma, std::mt19937* rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  for (auto& pixel : *pixels) pixel += Eigen::Vector2d(noise(*rng), noise(*rng));
}

// A board pose whose camera-facing normal is tilted by 10..40 degrees and leans towards
// image-up +- 60 degrees (the default facing hint), turned in its plane at random, either
// handedness, and wholly inside the image.
Rigid3 RandomView(const Camera& camera, std::mt19937* rng) {
  std::uniform_real_distribution<double> tilt_deg(10, 40), lean_deg(-150, -30), turn(0, 360),
      shift(-120, 120), coin(0, 1);
  const std::vector<Eigen::Vector3d> corners = BoardCorners();
  while (true) {
    const double tilt = Radians(tilt_deg(*rng)), lean = Radians(lean_deg(*rng));
    const Eigen::Vector3d facing(std::sin(tilt) * std::cos(lean), std::sin(tilt) * std::sin(lean),
                                 -std::cos(tilt));
    const Eigen::Vector3d z = coin(*rng) < 0.5 ? facing : Eigen::Vector3d(-facing);
    const Eigen::Vector3d x0 = z.unitOrthogonal(), y0 = z.cross(x0);
    const double psi = Radians(turn(*rng));
    const Eigen::Vector3d x = std::cos(psi) * x0 + std::sin(psi) * y0;
    Eigen::Matrix3d rotation;
    rotation << x, z.cross(x), z;
    // Board centre (4, 3) near the image centre.
    const Eigen::Vector2d target(kSensorWidth / 2.0 + shift(*rng), kSensorHeight / 2.0 + shift(*rng));
    const Eigen::Vector3d centre_in_cam = rotation * Eigen::Vector3d(4, 3, 0);
    const Eigen::Vector3d translation((target.x() - camera.cx()) / camera.fx() - centre_in_cam.x(),
                                      (target.y() - camera.cy()) / camera.fy() - centre_in_cam.y(),
                                      kStandoffMm);
    const Rigid3 cam_from_board(rotation, translation);
    bool inside = true;
    for (const auto& pixel : Project(camera, cam_from_board, corners)) {
      inside = inside && camera.IsInside(pixel, 5.0);
    }
    if (inside) return cam_from_board;
  }
}

struct Scene {
  Camera camera;
  std::vector<Rigid3> cam_from_board;
  std::vector<std::vector<Eigen::Vector3d>> board_points;
  std::vector<std::vector<Eigen::Vector2d>> image_points;
};

Scene MakeScene(const Camera& camera, int views, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  Scene scene{camera, {}, {}, {}};
  for (int view = 0; view < views; ++view) {
    scene.cam_from_board.push_back(RandomView(camera, &rng));
    scene.board_points.push_back(BoardCorners());
    scene.image_points.push_back(Project(camera, scene.cam_from_board.back(), BoardCorners()));
    if (noise_px > 0) AddNoise(&scene.image_points.back(), noise_px, &rng);
  }
  return scene;
}

// The pose the calibration should report: the true one with the principal point's
// offset from the image centre folded into (tx, ty).
Rigid3 FoldedPose(const Rigid3& cam_from_board, const Camera& camera) {
  const Eigen::Vector3d fold((camera.cx() - kFoldedCx) / camera.fx(),
                             (camera.cy() - kFoldedCy) / camera.fy(), 0.0);
  return Rigid3(cam_from_board.rotation(), cam_from_board.translation() + fold);
}

double MaxRotationError(const TelecentricCalibrationResult& result, const Scene& scene) {
  double largest = 0;
  for (size_t view = 0; view < scene.cam_from_board.size(); ++view) {
    largest =
        std::max(largest, result.cam_from_board[view].RotationAngleTo(scene.cam_from_board[view]));
  }
  return largest;
}

double MaxTranslationError(const TelecentricCalibrationResult& result, const Scene& scene) {
  double largest = 0;
  for (size_t view = 0; view < scene.cam_from_board.size(); ++view) {
    largest = std::max(largest, result.cam_from_board[view].TranslationDistanceTo(
                                    FoldedPose(scene.cam_from_board[view], scene.camera)));
  }
  return largest;
}

// ---------------------------------------------------------------------------------

TEST(TelecentricCalibrationTest, AffineFitMatchesOpenCvSolve) {
  const Scene scene = MakeScene(TrueCamera(), 3, kNoisePx, 11);
  for (size_t view = 0; view < 3; ++view) {
    const auto& board = scene.board_points[view];
    const auto& image = scene.image_points[view];
    cv::Mat design(static_cast<int>(board.size()), 3, CV_64F);
    cv::Mat pixels(static_cast<int>(board.size()), 2, CV_64F);
    for (int i = 0; i < design.rows; ++i) {
      design.at<double>(i, 0) = board[i].x();
      design.at<double>(i, 1) = board[i].y();
      design.at<double>(i, 2) = 1.0;
      pixels.at<double>(i, 0) = image[i].x();
      pixels.at<double>(i, 1) = image[i].y();
    }
    cv::Mat solution;  // 3 x 2: columns for u and v
    ASSERT_TRUE(cv::solve(design, pixels, solution, cv::DECOMP_SVD));
    const Eigen::Matrix<double, 2, 3> affine = FitPlanarAffine(board, image);
    for (int row = 0; row < 2; ++row) {
      for (int column = 0; column < 3; ++column) {
        EXPECT_NEAR(affine(row, column), solution.at<double>(column, row), 1e-9)
            << "view " << view << " (" << row << ", " << column << ")";
      }
    }
  }
}

TEST(TelecentricCalibrationTest, RecoversASimulatedCamera) {
  const Scene scene = MakeScene(TrueCamera(), 12, 0.0, 1);
  for (bool square : {false, true}) {
    TelecentricCalibrationOptions options;
    options.square_pixels = square;
    const TelecentricCalibrationResult result =
        CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight, options);
    SCOPED_TRACE(square ? "square pixels" : "separate fx, fy");
    EXPECT_TRUE(result.converged) << result.message;
    EXPECT_NEAR(result.magnification / kMagnification - 1, 0, 1e-6);
    EXPECT_NEAR(result.fx / kF - 1, 0, 1e-6);
    EXPECT_NEAR(result.fy / kF - 1, 0, 1e-6);
    EXPECT_LT(MaxRotationError(result, scene), 1e-6);
    EXPECT_LT(MaxTranslationError(result, scene), 1e-6);  // z = standoff, folded (tx, ty)
    EXPECT_LT(result.rms_px, 1e-6);
    ASSERT_EQ(result.view_rms_px.size(), 12u);
    EXPECT_EQ(result.camera.model(), CameraModel::kTelecentric);
    EXPECT_DOUBLE_EQ(result.camera.cx(), kFoldedCx);
    EXPECT_DOUBLE_EQ(result.camera.cy(), kFoldedCy);
    // The calibrated camera and poses reproduce the observed pixels.
    for (size_t view = 0; view < 12; ++view) {
      const auto pixels = Project(result.camera, result.cam_from_board[view], BoardCorners());
      for (size_t i = 0; i < pixels.size(); ++i) {
        EXPECT_LT((pixels[i] - scene.image_points[view][i]).norm(), 1e-6);
      }
    }
    std::cout << (square ? "[square] " : "[fx, fy] ") << "exact: magnification error "
              << result.magnification / kMagnification - 1 << ", rotation error "
              << MaxRotationError(result, scene) << " rad, rms " << result.rms_px << " px, "
              << result.iterations << " iterations\n";
  }
}

TEST(TelecentricCalibrationTest, RecoversASimulatedCameraFromNoisyCorners) {
  const Scene scene = MakeScene(TrueCamera(), 12, kNoisePx, 2);
  const TelecentricCalibrationResult result =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight);
  EXPECT_TRUE(result.converged) << result.message;
  const double magnification_error = result.magnification / kMagnification - 1;
  EXPECT_LT(std::abs(magnification_error), 1e-3);
  EXPECT_LT(std::abs(result.fy / kF - 1), 1e-3);
  for (size_t view = 0; view < 12; ++view) {
    EXPECT_LT(Degrees(result.cam_from_board[view].RotationAngleTo(scene.cam_from_board[view])),
              0.05)
        << "view " << view;
  }
  // Distance rms of isotropic noise: sigma * sqrt(2), less the fitted parameters.
  const double points = 12 * 63, parameters = 2 + 5 * 12;
  const double expected_rms = kNoisePx * std::sqrt(2 * (1 - parameters / (2 * points)));
  EXPECT_GT(result.rms_px, 0.5 * kNoisePx);
  EXPECT_LT(result.rms_px, 1.5 * kNoisePx);
  EXPECT_NEAR(result.rms_px / expected_rms, 1.0, 0.1);
  // The reported standard errors are consistent with the actual errors.
  EXPECT_GT(result.fx_std, 0);
  EXPECT_LT(std::abs(result.fx - kF), 5 * result.fx_std);
  EXPECT_LT(std::abs(result.fy - kF), 5 * result.fy_std);
  std::cout << "noisy: magnification error " << magnification_error << " (fx " << result.fx
            << " +- " << result.fx_std << ", fy " << result.fy << " +- " << result.fy_std
            << "), max rotation error " << Degrees(MaxRotationError(result, scene)) << " deg, rms "
            << result.rms_px << " px (expected " << expected_rms << "), closed form rms "
            << result.initial_rms_px << " px\n";
}

TEST(TelecentricCalibrationTest, SeparatesNonSquarePixels) {
  const double fx = kF, fy = 1.02 * kF;
  const Scene scene = MakeScene(TrueCamera(fx, fy), 12, kNoisePx, 3);
  const TelecentricCalibrationResult result =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight);
  EXPECT_TRUE(result.converged) << result.message;
  EXPECT_LT(std::abs(result.fx / fx - 1), 1e-3);
  EXPECT_LT(std::abs(result.fy / fy - 1), 1e-3);
  EXPECT_NEAR(result.fy / result.fx, 1.02, 1e-3);
  EXPECT_LT(Degrees(MaxRotationError(result, scene)), 0.05);
  EXPECT_LT(result.rms_px, 1.5 * kNoisePx);
  // One focal length cannot explain these images.
  TelecentricCalibrationOptions square;
  square.square_pixels = true;
  const TelecentricCalibrationResult forced =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight, square);
  EXPECT_GT(forced.rms_px, 5 * result.rms_px);
  std::cout << "non-square: fx error " << result.fx / fx - 1 << ", fy error " << result.fy / fy - 1
            << ", rms " << result.rms_px << " px; forced square rms " << forced.rms_px << " px\n";
}

TEST(TelecentricCalibrationTest, ClosedFormIsCloseAndTheRefinementLowersTheError) {
  // Exact points: the closed form is exact (with fx != fy too).
  const Scene exact = MakeScene(TrueCamera(kF, 1.02 * kF), 10, 0.0, 4);
  const TelecentricCalibrationResult exact_start =
      TelecentricClosedForm(exact.board_points, exact.image_points, kSensorWidth, kSensorHeight);
  EXPECT_NEAR(exact_start.fx / kF, 1.0, 1e-9);
  EXPECT_NEAR(exact_start.fy / (1.02 * kF), 1.0, 1e-9);
  EXPECT_LT(MaxRotationError(exact_start, exact), 1e-7);
  EXPECT_LT(MaxTranslationError(exact_start, exact), 1e-7);
  EXPECT_LT(exact_start.rms_px, 1e-6);

  const Scene scene = MakeScene(TrueCamera(kF, 1.02 * kF), 10, kNoisePx, 5);
  const TelecentricCalibrationResult start =
      TelecentricClosedForm(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight);
  EXPECT_EQ(start.iterations, 0);
  EXPECT_FALSE(start.converged);
  EXPECT_LT(std::abs(start.fx / kF - 1), 0.02);
  EXPECT_LT(std::abs(start.fy / (1.02 * kF) - 1), 0.02);
  EXPECT_LT(Degrees(MaxRotationError(start, scene)), 2.0);
  const TelecentricCalibrationResult refined =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight);
  EXPECT_DOUBLE_EQ(refined.initial_rms_px, start.rms_px);
  EXPECT_LT(refined.rms_px, start.rms_px);
  EXPECT_GT(refined.iterations, 0);
  // max_iterations 0 is the closed form.
  TelecentricCalibrationOptions no_refinement;
  no_refinement.max_iterations = 0;
  const TelecentricCalibrationResult unrefined =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight, no_refinement);
  EXPECT_DOUBLE_EQ(unrefined.fx, start.fx);
  EXPECT_DOUBLE_EQ(unrefined.rms_px, start.rms_px);
  std::cout << "closed form: fx error " << start.fx / kF - 1 << ", fy error "
            << start.fy / (1.02 * kF) - 1 << ", max rotation error "
            << Degrees(MaxRotationError(start, scene)) << " deg, rms " << start.rms_px
            << " px -> refined " << refined.rms_px << " px\n";
}

TEST(TelecentricCalibrationTest, ConvergesWithNearlyFrontalViews) {
  // A nearly frontal view's tilt barely changes its pixels (cos 0.3 deg): the refinement
  // meets a flat valley, which function_tolerance ends.
  Scene scene = MakeScene(TrueCamera(), 10, kNoisePx, 9);
  std::mt19937 rng(10);
  for (int k = 1; k <= 3; ++k) {
    const Rigid3 pose((Eigen::AngleAxisd(Radians(-0.3 * k), Eigen::Vector3d::UnitX()) *
                       Eigen::AngleAxisd(Radians(50.0 * k), Eigen::Vector3d::UnitZ()))
                          .toRotationMatrix(),
                      Eigen::Vector3d(-4, -3, kStandoffMm));
    scene.cam_from_board.push_back(pose);
    scene.board_points.push_back(BoardCorners());
    scene.image_points.push_back(Project(scene.camera, pose, BoardCorners()));
    AddNoise(&scene.image_points.back(), kNoisePx, &rng);
  }
  const TelecentricCalibrationResult result =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight);
  EXPECT_TRUE(result.converged) << result.message;
  EXPECT_LT(result.iterations, 100);
  EXPECT_LT(std::abs(result.fx / kF - 1), 1e-3);
  EXPECT_LT(std::abs(result.fy / kF - 1), 1e-3);
  EXPECT_LT(result.rms_px, 1.5 * kNoisePx);
  // The tilted views keep their accuracy; the frontal ones' in-plane angle too.
  for (size_t view = 0; view < 10; ++view) {
    EXPECT_LT(Degrees(result.cam_from_board[view].RotationAngleTo(scene.cam_from_board[view])),
              0.1);
  }
}

TEST(TelecentricCalibrationTest, MirrorAmbiguityFollowsTheFacingHint) {
  const Scene scene = MakeScene(TrueCamera(), 8, kNoisePx, 6);
  const TelecentricCalibrationResult result =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight);
  TelecentricCalibrationOptions flipped;
  flipped.facing_hint = Eigen::Vector2d(0.0, 1.0);
  const TelecentricCalibrationResult mirrored =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight, flipped);
  EXPECT_NEAR(mirrored.fx, result.fx, 1e-9 * kF);
  EXPECT_NEAR(mirrored.rms_px, result.rms_px, 1e-9);
  for (size_t view = 0; view < 8; ++view) {
    const Rigid3& truth = scene.cam_from_board[view];
    // The tilt really is ambiguous: far from the truth, close to its mirror.
    EXPECT_GT(Degrees(mirrored.cam_from_board[view].RotationAngleTo(truth)), 10.0);
    EXPECT_LT(Degrees(mirrored.cam_from_board[view].RotationAngleTo(MirrorTelecentricPose(truth))),
              0.05);
    // ... and both project the board to the same pixels.
    const auto pixels = Project(result.camera, result.cam_from_board[view], BoardCorners());
    const auto mirrored_pixels =
        Project(result.camera, MirrorTelecentricPose(result.cam_from_board[view]), BoardCorners());
    for (size_t i = 0; i < pixels.size(); ++i) {
      EXPECT_LT((pixels[i] - mirrored_pixels[i]).norm(), 1e-9);
    }
  }
}

// A board lying on a turntable, seen by a camera tilted 35 degrees from the table axis
// and rolled 10 degrees; the table centre is at (3.3, 2.7) on the board.
struct Turntable {
  Camera camera = TrueCamera();
  Rigid3 cam_from_table;
  Eigen::Vector3d centre_in_board = Eigen::Vector3d(3.3, 2.7, 0.0);

  Turntable() {
    const Eigen::Vector3d eye(0, -100 * std::sin(Radians(35)), 100 * std::cos(Radians(35)));
    const Rigid3 look = Rigid3::LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    cam_from_table = Rigid3::Translation(Eigen::Vector3d(0.37, -0.21, 0)) *
                     Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), Radians(10)) * look;
  }
  Rigid3 CamFromBoard(double angle_deg) const {
    return cam_from_table * Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), Radians(angle_deg)) *
           Rigid3::Translation(-centre_in_board);
  }
  Eigen::Vector2d CentrePx() const {
    Eigen::Vector2d pixel;
    camera.Project(cam_from_table * Eigen::Vector3d::Zero(), &pixel);
    return pixel;
  }
  // Per corner its pixels at 0, step, 2 step, ... degrees (count positions).
  std::vector<std::vector<Eigen::Vector2d>> Tracks(int count, double step_deg, double noise_px,
                                                   std::mt19937* rng) const {
    const std::vector<Eigen::Vector3d> corners = BoardCorners();
    std::vector<std::vector<Eigen::Vector2d>> tracks(corners.size());
    for (int k = 0; k < count; ++k) {
      const auto pixels = Project(camera, CamFromBoard(k * step_deg), corners);
      for (size_t i = 0; i < corners.size(); ++i) {
        EXPECT_TRUE(camera.IsInside(pixels[i]));
        tracks[i].push_back(pixels[i]);
      }
    }
    for (auto& track : tracks) AddNoise(&track, noise_px, rng);
    return tracks;
  }
};

TEST(TelecentricCalibrationTest, TurntableViewsNeedSquarePixels) {
  // A turning board keeps its normal in the camera: fx and fy cannot be told apart.
  const Turntable table;
  std::mt19937 rng(7);
  Scene scene{table.camera, {}, {}, {}};
  for (int k = 0; k < 12; ++k) {
    scene.cam_from_board.push_back(table.CamFromBoard(30.0 * k));
    scene.board_points.push_back(BoardCorners());
    scene.image_points.push_back(
        Project(table.camera, scene.cam_from_board.back(), BoardCorners()));
    AddNoise(&scene.image_points.back(), kNoisePx, &rng);
  }
  testing::ExpectInputErrorAt(
      [&] { CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight); },
      "<calibration>", "square_pixels", "cannot separate fx from fy");
  TelecentricCalibrationOptions options;
  options.square_pixels = true;
  const TelecentricCalibrationResult result =
      CalibrateTelecentric(scene.board_points, scene.image_points, kSensorWidth, kSensorHeight, options);
  EXPECT_TRUE(result.converged) << result.message;
  EXPECT_LT(std::abs(result.magnification / kMagnification - 1), 1e-3);
  EXPECT_LT(Degrees(MaxRotationError(result, scene)), 0.05);  // table leans image-up: the hint
}

TEST(TelecentricCalibrationTest, RejectsBadInput) {
  const Scene scene = MakeScene(TrueCamera(), 4, 0.0, 8);
  auto calibrate = [](std::vector<std::vector<Eigen::Vector3d>> board,
                      std::vector<std::vector<Eigen::Vector2d>> image,
                      TelecentricCalibrationOptions options = {}, int width = kSensorWidth) {
    return [=] { CalibrateTelecentric(board, image, width, kSensorHeight, options); };
  };
  const std::string file = "<calibration>";
  testing::ExpectInputErrorAt(calibrate({}, {}), file, "board_points", "at least one view");
  {
    auto image = scene.image_points;
    image.pop_back();
    testing::ExpectInputErrorAt(calibrate(scene.board_points, image), file, "image_points", "(4)");
  }
  {
    auto image = scene.image_points;
    image[2].pop_back();
    testing::ExpectInputErrorAt(calibrate(scene.board_points, image), file, "image_points[2]",
                     "expected as many points as board_points[2] (63)");
  }
  {
    auto board = scene.board_points;
    auto image = scene.image_points;
    board[1].resize(3);
    image[1].resize(3);
    testing::ExpectInputErrorAt(calibrate(board, image), file, "board_points[1]", "at least 4 points");
  }
  {
    auto board = scene.board_points;
    board[0][5].z() = 0.3;
    testing::ExpectInputErrorAt(calibrate(board, scene.image_points), file, "board_points[0]", "planar");
  }
  {
    auto board = scene.board_points;
    for (size_t i = 0; i < board[3].size(); ++i) board[3][i] = Eigen::Vector3d(i, 2.0 * i, 0);
    testing::ExpectInputErrorAt(calibrate(board, scene.image_points), file, "board_points[3]", "one line");
  }
  {
    auto image = scene.image_points;
    for (size_t i = 0; i < image[0].size(); ++i) image[0][i].y() = 100 + 0.5 * image[0][i].x();
    testing::ExpectInputErrorAt(calibrate(scene.board_points, image), file, "image_points[0]", "edge-on");
  }
  {
    auto image = scene.image_points;
    image[3][7].x() = std::numeric_limits<double>::quiet_NaN();
    testing::ExpectInputErrorAt(calibrate(scene.board_points, image), file, "image_points[3]", "finite");
  }
  {
    auto board = scene.board_points;
    board[2][1].y() = std::numeric_limits<double>::infinity();
    testing::ExpectInputErrorAt(calibrate(board, scene.image_points), file, "board_points[2]", "finite");
  }
  testing::ExpectInputErrorAt(calibrate(scene.board_points, scene.image_points, {}, 0), file, "width", "> 0");
  // Options.
  TelecentricCalibrationOptions options;
  options.pixel_size_mm = 0;
  testing::ExpectInputErrorAt(calibrate(scene.board_points, scene.image_points, options), "<options>",
                   "pixel_size_mm", "> 0");
  options = {};
  options.tolerance = -1;
  testing::ExpectInputErrorAt(calibrate(scene.board_points, scene.image_points, options), "<options>",
                   "tolerance", "> 0");
  options = {};
  options.function_tolerance = 1;
  testing::ExpectInputErrorAt(calibrate(scene.board_points, scene.image_points, options), "<options>",
                   "function_tolerance", "[0, 1)");
  options = {};
  options.max_iterations = -1;
  testing::ExpectInputErrorAt(calibrate(scene.board_points, scene.image_points, options), "<options>",
                   "max_iterations", ">= 0");
  options = {};
  options.facing_hint = Eigen::Vector2d::Zero();
  testing::ExpectInputErrorAt(calibrate(scene.board_points, scene.image_points, options), "<options>",
                   "facing_hint", "non-zero");
  // Every view frontal: with separate fx, fy the split is undetermined.
  {
    Scene frontal{TrueCamera(), {}, {}, {}};
    for (int k = 0; k < 4; ++k) {
      const Rigid3 pose(
          Eigen::AngleAxisd(Radians(40.0 * k), Eigen::Vector3d::UnitZ()).toRotationMatrix(),
          Eigen::Vector3d(-4, -3, kStandoffMm));
      frontal.board_points.push_back(BoardCorners());
      frontal.image_points.push_back(Project(frontal.camera, pose, BoardCorners()));
    }
    testing::ExpectInputErrorAt(calibrate(frontal.board_points, frontal.image_points), file, "square_pixels",
                     "cannot separate");
  }
  // A caller's bug in the helper is a failed check, not an InputError.
  EXPECT_THROW(FitPlanarAffine(BoardCorners(), {}), InternalError);
}

// ---------------------------------------------------------------------------------

TEST(TableCentreTest, EllipseFitMatchesOpenCv) {
  const Turntable table;
  std::mt19937 rng(21);
  const auto tracks = table.Tracks(360, 1.0, kNoisePx, &rng);
  for (int corner : {0, 30, 62}) {
    const EllipseFit direct = FitEllipseDirect(tracks[corner]);
    ASSERT_TRUE(direct.found) << direct.message;
    std::vector<cv::Point2f> points;
    for (const auto& p : tracks[corner]) points.emplace_back(p.x(), p.y());
    const cv::RotatedRect opencv = cv::fitEllipseDirect(points);
    // OpenCV fits single-precision points: agreement to its rounding.
    EXPECT_NEAR(direct.centre_px.x(), opencv.center.x, 2e-3);
    EXPECT_NEAR(direct.centre_px.y(), opencv.center.y, 2e-3);
    const double opencv_major = 0.5 * std::max(opencv.size.width, opencv.size.height);
    const double opencv_minor = 0.5 * std::min(opencv.size.width, opencv.size.height);
    EXPECT_NEAR(direct.semi_axes_px.x(), opencv_major, 2e-3);
    EXPECT_NEAR(direct.semi_axes_px.y(), opencv_minor, 2e-3);
    // Both near the truth; the refinement keeps it and reports the noise.
    EXPECT_LT((direct.centre_px - table.CentrePx()).norm(), 0.05);
    const EllipseFit refined = RefineEllipse(tracks[corner], direct);
    ASSERT_TRUE(refined.found);
    EXPECT_LT((refined.centre_px - table.CentrePx()).norm(), 0.05);
    EXPECT_NEAR(refined.rms_px, kNoisePx, 0.02);
    EXPECT_LE(refined.rms_px, direct.rms_px + 1e-12);
    EXPECT_GT(refined.centre_covariance_px2.trace(), 0);
  }
}

TEST(TableCentreTest, FindsTheCentreOfAFullTurn) {
  const Turntable table;
  std::mt19937 rng(22);
  const TableCentreResult result = FitTableCentre(table.Tracks(360, 1.0, kNoisePx, &rng));
  ASSERT_TRUE(result.found) << result.message;
  const double error = (result.centre_px - table.CentrePx()).norm();
  EXPECT_LT(error, 0.1);
  EXPECT_LT(error, 5 * result.centre_std_px + 1e-3);
  EXPECT_GE(result.inlier_corners.size(), 60u);
  EXPECT_EQ(result.skipped_corners, 0);
  EXPECT_LT(result.spread_px, 0.05);
  std::cout << "full turn: centre error " << error << " px (std " << result.centre_std_px
            << "), spread " << result.spread_px << " px, " << result.message << "\n";
}

TEST(TableCentreTest, FindsTheCentreOfAQuarterTurn) {
  const Turntable table;
  std::mt19937 rng(23);
  const TableCentreResult result = FitTableCentre(table.Tracks(91, 1.0, kNoisePx, &rng));
  ASSERT_TRUE(result.found) << result.message;
  const double error = (result.centre_px - table.CentrePx()).norm();
  EXPECT_LT(error, 0.1);
  EXPECT_GE(result.inlier_corners.size(), 55u);
  const double mean_error = (result.mean_centre_px - table.CentrePx()).norm();
  EXPECT_NEAR(result.minor_to_major, std::cos(Radians(35)), 1e-3);
  std::cout << "quarter turn: centre error " << error << " px (std " << result.centre_std_px
            << "), weighted mean of the corners " << mean_error << " px, spread "
            << result.spread_px << " px, " << result.message << "\n";
}

TEST(TableCentreTest, RejectsCorruptedTracks) {
  const Turntable table;
  std::mt19937 rng(24);
  auto tracks = table.Tracks(360, 1.0, kNoisePx, &rng);
  std::uniform_real_distribution<double> u(0, kSensorWidth), v(0, kSensorHeight);
  for (auto& pixel : tracks[5]) pixel = Eigen::Vector2d(u(rng), v(rng));
  for (auto& pixel : tracks[17]) pixel += Eigen::Vector2d(3.0, 4.0);  // 5 px off
  const TableCentreResult result = FitTableCentre(tracks);
  ASSERT_TRUE(result.found) << result.message;
  const double error = (result.centre_px - table.CentrePx()).norm();
  EXPECT_LT(error, 0.1);
  for (int corrupted : {5, 17}) {
    EXPECT_EQ(std::count(result.inlier_corners.begin(), result.inlier_corners.end(), corrupted), 0)
        << "track " << corrupted;
  }
  EXPECT_EQ(std::count(result.rejected_corners.begin(), result.rejected_corners.end(), 17), 1);
  EXPECT_GE(result.inlier_corners.size(), 58u);
  std::cout << "corrupted: centre error " << error << " px, " << result.message << "\n";
}

TEST(TableCentreTest, SkipsTracksThatAreNotEllipses) {
  const Turntable table;
  std::mt19937 rng(25);
  auto tracks = table.Tracks(360, 1.0, kNoisePx, &rng);
  tracks[0].resize(3);
  tracks[1].clear();
  for (size_t i = 0; i < tracks[2].size(); ++i)
    tracks[2][i] = Eigen::Vector2d(10.0 + i, 20.0 + 2 * i);
  const TableCentreResult result = FitTableCentre(tracks);
  ASSERT_TRUE(result.found) << result.message;
  EXPECT_EQ(result.skipped_corners, 3);
  EXPECT_FALSE(result.fits[0].found);
  EXPECT_NE(result.fits[0].message.find("too few points"), std::string::npos);
  EXPECT_NE(result.fits[2].message.find("line"), std::string::npos) << result.fits[2].message;
  EXPECT_LT((result.centre_px - table.CentrePx()).norm(), 0.1);

  // Nothing usable: an outcome, not an exception.
  const TableCentreResult none = FitTableCentre({tracks[0], tracks[1], tracks[2]});
  EXPECT_FALSE(none.found);
  EXPECT_EQ(none.skipped_corners, 3);
  EXPECT_NE(none.message.find("no track"), std::string::npos);
  EXPECT_FALSE(FitTableCentre({}).found);
}

TEST(TableCentreTest, FitsCirclesOfAHeadOnCamera) {
  // Camera along the table axis: the tracks are circles, the ellipse angle is free.
  Turntable table;
  table.cam_from_table = Rigid3::Translation(Eigen::Vector3d(0.37, -0.21, kStandoffMm));
  table.centre_in_board = Eigen::Vector3d(4.05, 2.95, 0.0);  // keeps the circles in the image
  std::mt19937 rng(26);
  const TableCentreResult result = FitTableCentre(table.Tracks(360, 1.0, kNoisePx, &rng));
  ASSERT_TRUE(result.found) << result.message;
  EXPECT_LT((result.centre_px - table.CentrePx()).norm(), 0.1);
  for (int i : result.inlier_corners) {
    EXPECT_TRUE(result.fits[i].centre_covariance_px2.allFinite());
    EXPECT_NEAR(result.fits[i].semi_axes_px.x(), result.fits[i].semi_axes_px.y(), 0.1);
  }
}

TEST(TableCentreTest, CentreOnPlaneIsTheTurntableAxis) {
  const Turntable table;
  // Exact: the truth's centre pixel maps back to the centre on the board.
  EXPECT_LT((TableCentreOnPlane(table.camera, table.CamFromBoard(0), table.CentrePx()) -
             table.centre_in_board)
                .norm(),
            1e-9);
  // The whole procedure: calibrate from 12 noisy turntable views (square pixels), fit
  // the centre from noisy tracks, intersect with the first view's board plane.
  std::mt19937 rng(27);
  std::vector<std::vector<Eigen::Vector3d>> board_points;
  std::vector<std::vector<Eigen::Vector2d>> image_points;
  for (int k = 0; k < 12; ++k) {
    board_points.push_back(BoardCorners());
    image_points.push_back(Project(table.camera, table.CamFromBoard(30.0 * k), BoardCorners()));
    AddNoise(&image_points.back(), kNoisePx, &rng);
  }
  TelecentricCalibrationOptions options;
  options.square_pixels = true;
  const TelecentricCalibrationResult calibration =
      CalibrateTelecentric(board_points, image_points, kSensorWidth, kSensorHeight, options);
  const TableCentreResult centre = FitTableCentre(table.Tracks(360, 1.0, kNoisePx, &rng));
  ASSERT_TRUE(centre.found);
  const Eigen::Vector3d centre_in_board =
      TableCentreOnPlane(calibration.camera, calibration.cam_from_board[0], centre.centre_px);
  const double error_mm = (centre_in_board - table.centre_in_board).norm();
  EXPECT_LT(error_mm, 0.01);
  EXPECT_EQ(centre_in_board.z(), 0.0);
  // The axis direction in the camera: the board normal, as the table's.
  EXPECT_LT(Degrees(std::acos(
                std::min(1.0, calibration.cam_from_board[0]
                                  .Rotate(Eigen::Vector3d::UnitZ())
                                  .dot(table.cam_from_table.Rotate(Eigen::Vector3d::UnitZ()))))),
            0.05);
  std::cout << "table centre on the board: error " << error_mm * 1000 << " um\n";
}

TEST(TableCentreTest, RejectsBadInput) {
  const Turntable table;
  std::mt19937 rng(28);
  auto tracks = table.Tracks(20, 1.0, kNoisePx, &rng);
  tracks[2][4].y() = std::numeric_limits<double>::quiet_NaN();
  testing::ExpectInputErrorAt([&] { FitTableCentre(tracks); }, "<table centre>", "tracks[2]", "finite");
  TableCentreOptions options;
  options.min_points_per_corner = 4;
  testing::ExpectInputErrorAt([&] { FitTableCentre({}, options); }, "<options>", "min_points_per_corner",
                   ">= 5");
  options = {};
  options.outlier_mads = 0;
  testing::ExpectInputErrorAt([&] { FitTableCentre({}, options); }, "<options>", "outlier_mads", "> 0");
  // Seen edge-on: the camera ray runs along the table plane.
  const Rigid3 edge_on(Eigen::AngleAxisd(Radians(90), Eigen::Vector3d::UnitX()).toRotationMatrix(),
                       Eigen::Vector3d(0, 0, kStandoffMm));
  testing::ExpectInputErrorAt([&] { TableCentreOnPlane(table.camera, edge_on, Eigen::Vector2d(600, 500)); },
                   "<table centre>", "cam_from_table", "edge-on");
  testing::ExpectInputErrorAt(
      [&] {
        TableCentreOnPlane(table.camera, table.CamFromBoard(0),
                           Eigen::Vector2d(std::numeric_limits<double>::infinity(), 0));
      },
      "<table centre>", "centre_px", "finite");
}

}  // namespace
}  // namespace cadinspect
