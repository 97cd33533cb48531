// Property tests for Camera: round trips over the whole image, distortion against
// OpenCV (an independent implementation), Jacobians against central finite
// differences, telecentric geometry, image bounds, scaling and invariant checks.
#include "cadinspect/camera/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr int kCases = 2000;

// A typical lens (strong barrel with a little decentring) and a barrel / pincushion
// pair, all invertible over the image (the radial map is monotonic there).
constexpr Camera::Distortion kRealistic = {-0.28, 0.07, 1e-3, -5e-4, 0.0};
constexpr Camera::Distortion kBarrel = {-0.12, 0.015, -3e-4, 2e-4, -0.002};
constexpr Camera::Distortion kPincushion = {0.10, 0.02, 4e-4, -6e-4, 0.003};

Camera MakePinhole(const Camera::Distortion& distortion = {}) {
  return Camera::Pinhole(kWidth, kHeight, 520.0, 515.0, 322.3, 237.9, distortion);
}

Camera MakeTelecentric() {
  // 25 pixels per millimetre.
  return Camera::Telecentric(kWidth, kHeight, 25.0, 24.5, 318.7, 241.2);
}

std::vector<Camera> PinholeCameras() {
  return {MakePinhole(), MakePinhole(kRealistic), MakePinhole(kBarrel), MakePinhole(kPincushion)};
}

std::string Describe(const Camera& camera) {
  const auto& d = camera.distortion();
  return ToString(camera.model()) + " k1=" + std::to_string(d[0]) + " k2=" + std::to_string(d[1]) +
         " p1=" + std::to_string(d[2]) + " p2=" + std::to_string(d[3]) +
         " k3=" + std::to_string(d[4]);
}

// Uniform over the image area, edges included: [-0.5, width - 0.5) x [-0.5, height - 0.5).
Eigen::Vector2d RandomPixel(const Camera& camera, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.5, camera.width() - 0.5);
  std::uniform_real_distribution<double> v(-0.5, camera.height() - 0.5);
  return {u(rng), v(rng)};
}

// The four image corners and edge midpoints, where distortion is strongest.
std::vector<Eigen::Vector2d> BorderPixels(const Camera& camera) {
  const double u0 = -0.5, v0 = -0.5;
  const double u1 = camera.width() - 0.5, v1 = camera.height() - 0.5;
  const double um = 0.5 * (u0 + u1), vm = 0.5 * (v0 + v1);
  return {{u0, v0}, {u1, v0}, {u0, v1}, {u1, v1}, {um, v0}, {um, v1}, {u0, vm}, {u1, vm}};
}

// A point in front of the camera that projects inside the image, at depth in [0.05, 20].
Eigen::Vector3d RandomVisiblePoint(const Camera& camera, std::mt19937& rng) {
  std::uniform_real_distribution<double> depth(0.05, 20.0);
  for (;;) {
    // Undistorted normalised coordinates a little wider than the image.
    std::uniform_real_distribution<double> x(-0.8, 0.8), y(-0.6, 0.6);
    const double z = depth(rng);
    const Eigen::Vector3d point(x(rng) * z, y(rng) * z, z);
    Eigen::Vector2d pixel;
    if (camera.Project(point, &pixel) && camera.IsInside(pixel)) return point;
  }
}

Rigid3 RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Rigid3::Vector6 twist;
  for (int i = 0; i < 6; ++i) twist[i] = normal(rng);
  return Rigid3::Exp(twist);
}

cv::Mat CameraMatrix(const Camera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0,
          1);
}

cv::Mat DistortionCoefficients(const Camera& camera) {
  const auto& d = camera.distortion();
  return (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
}

// ||a - b|| / ||b|| in the Frobenius norm.
template <typename Matrix>
double RelativeError(const Matrix& a, const Matrix& b) {
  return (a - b).norm() / b.norm();
}

Eigen::Vector2d ProjectOrDie(const Camera& camera, const Eigen::Vector3d& point) {
  Eigen::Vector2d pixel;
  EXPECT_TRUE(camera.Project(point, &pixel)) << point.transpose();
  return pixel;
}

Eigen::Matrix<double, 2, 3> NumericProjectJacobian(const Camera& camera,
                                                   const Eigen::Vector3d& point) {
  const double h = 1e-6 * std::max(1.0, point.norm());
  Eigen::Matrix<double, 2, 3> jacobian;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d plus = point, minus = point;
    plus[i] += h;
    minus[i] -= h;
    jacobian.col(i) = (ProjectOrDie(camera, plus) - ProjectOrDie(camera, minus)) / (2 * h);
  }
  return jacobian;
}

// d pixel / d twist for cam_from_world <- Exp(twist) * cam_from_world.
Eigen::Matrix<double, 2, 6> NumericPoseJacobian(const Camera& camera, const Rigid3& cam_from_world,
                                                const Eigen::Vector3d& point_in_world) {
  const double h = 1e-6;
  Eigen::Matrix<double, 2, 6> jacobian;
  for (int i = 0; i < 6; ++i) {
    Rigid3::Vector6 twist = Rigid3::Vector6::Zero();
    twist[i] = h;
    const Eigen::Vector2d plus =
        ProjectOrDie(camera, Rigid3::Exp(twist) * cam_from_world * point_in_world);
    const Eigen::Vector2d minus =
        ProjectOrDie(camera, Rigid3::Exp(-twist) * cam_from_world * point_in_world);
    jacobian.col(i) = (plus - minus) / (2 * h);
  }
  return jacobian;
}

// ---------------------------------------------------------------------------------------
// Analytic golden values.

TEST(CameraTest, PinholeProjectsAnalyticPoint) {
  const Camera camera = Camera::Pinhole(640, 480, 500.0, 400.0, 320.0, 240.0);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(camera.Project({1.0, -2.0, 4.0}, &pixel));
  EXPECT_NEAR(pixel.x(), 500.0 * 0.25 + 320.0, 1e-12);
  EXPECT_NEAR(pixel.y(), 400.0 * -0.5 + 240.0, 1e-12);
  EXPECT_FALSE(camera.HasDistortion());
}

TEST(CameraTest, DistortMatchesHandComputedValues) {
  // Radial only: (0.5, 0) with r^2 = 0.25 scales by 1 + k1 r^2 + k2 r^4 + k3 r^6.
  const Camera radial = Camera::Pinhole(10, 10, 1, 1, 0, 0, {-0.2, 0.04, 0, 0, 0.008});
  const Eigen::Vector2d r = radial.Distort({0.5, 0.0});
  EXPECT_NEAR(r.x(), 0.5 * (1 - 0.2 * 0.25 + 0.04 * 0.0625 + 0.008 * 0.015625), 1e-15);
  EXPECT_NEAR(r.y(), 0.0, 1e-15);
  // Tangential only, (x, y) = (0.3, 0.4), r^2 = 0.25:
  // x + 2 p1 x y + p2 (r^2 + 2 x^2), y + p1 (r^2 + 2 y^2) + 2 p2 x y.
  const double p1 = 0.01, p2 = -0.02;
  const Camera tangential = Camera::Pinhole(10, 10, 1, 1, 0, 0, {0, 0, p1, p2, 0});
  const Eigen::Vector2d t = tangential.Distort({0.3, 0.4});
  EXPECT_NEAR(t.x(), 0.3 + 2 * p1 * 0.12 + p2 * (0.25 + 0.18), 1e-15);
  EXPECT_NEAR(t.y(), 0.4 + p1 * (0.25 + 0.32) + 2 * p2 * 0.12, 1e-15);
  EXPECT_TRUE(tangential.HasDistortion());
}

// ---------------------------------------------------------------------------------------
// Pinhole round trips.

TEST(CameraTest, ProjectOfUnprojectReturnsThePixelOverTheWholeImage) {
  std::mt19937 rng(12345);
  for (const Camera& camera : PinholeCameras()) {
    SCOPED_TRACE(Describe(camera));
    std::vector<Eigen::Vector2d> pixels = BorderPixels(camera);
    for (int i = 0; i < kCases; ++i) pixels.push_back(RandomPixel(camera, rng));
    std::uniform_real_distribution<double> depth(0.01, 100.0);
    double worst = 0;
    for (const Eigen::Vector2d& pixel : pixels) {
      const Ray3 ray = camera.Unproject(pixel);
      EXPECT_EQ(ray.origin, Eigen::Vector3d::Zero());
      EXPECT_NEAR(ray.direction.norm(), 1.0, 1e-12);
      EXPECT_GT(ray.direction.z(), 0.0);
      Eigen::Vector2d reprojected;
      ASSERT_TRUE(camera.Project(ray.origin + depth(rng) * ray.direction, &reprojected));
      worst = std::max(worst, (reprojected - pixel).norm());
    }
    EXPECT_LT(worst, 1e-6);
  }
}

TEST(CameraTest, UnprojectOfProjectReturnsTheRayDirection) {
  std::mt19937 rng(23456);
  for (const Camera& camera : PinholeCameras()) {
    SCOPED_TRACE(Describe(camera));
    double worst = 0;
    for (int i = 0; i < kCases; ++i) {
      const Eigen::Vector3d point = RandomVisiblePoint(camera, rng);
      const Ray3 ray = camera.Unproject(ProjectOrDie(camera, point));
      worst = std::max(worst, (ray.direction - point.normalized()).norm());
    }
    EXPECT_LT(worst, 1e-10);
  }
}

TEST(CameraTest, DistortOfUndistortIsIdentityOverTheImage) {
  std::mt19937 rng(34567);
  for (const Camera& camera : PinholeCameras()) {
    SCOPED_TRACE(Describe(camera));
    std::vector<Eigen::Vector2d> pixels = BorderPixels(camera);
    for (int i = 0; i < kCases; ++i) pixels.push_back(RandomPixel(camera, rng));
    double worst_forward = 0, worst_backward = 0;
    for (const Eigen::Vector2d& pixel : pixels) {
      // The distorted normalised coordinates the image spans.
      const Eigen::Vector2d distorted((pixel.x() - camera.cx()) / camera.fx(),
                                      (pixel.y() - camera.cy()) / camera.fy());
      const Eigen::Vector2d undistorted = camera.Undistort(distorted);
      worst_forward = std::max(worst_forward, (camera.Distort(undistorted) - distorted).norm());
      worst_backward = std::max(worst_backward,
                                (camera.Undistort(camera.Distort(distorted)) - distorted).norm());
    }
    EXPECT_LT(worst_forward, 1e-10);
    EXPECT_LT(worst_backward, 1e-10);
  }
}

TEST(CameraTest, DistortionIsNotTrivialAtTheCorners) {
  // Guards the round-trip tests against a Distort that does nothing.
  const Camera camera = MakePinhole(kRealistic);
  const Eigen::Vector2d corner((-0.5 - camera.cx()) / camera.fx(),
                               (-0.5 - camera.cy()) / camera.fy());
  const Eigen::Vector2d undistorted = camera.Undistort(corner);
  // Barrel: the true (undistorted) point lies further out, by tens of pixels.
  EXPECT_GT(undistorted.norm() - corner.norm(), 40.0 / camera.fx());
  EXPECT_EQ(MakePinhole().Undistort(corner), corner);
  EXPECT_EQ(MakePinhole().Distort(corner), corner);
}

// ---------------------------------------------------------------------------------------
// Independent check against OpenCV.

TEST(CameraTest, ProjectAgreesWithOpenCvProjectPoints) {
  std::mt19937 rng(45678);
  for (const Camera& camera : PinholeCameras()) {
    SCOPED_TRACE(Describe(camera));
    // Points in a world frame seen through a random pose, so that OpenCV's rvec/tvec
    // path is exercised too.
    const Rigid3 cam_from_world = RandomPose(rng);
    const Rigid3 world_from_cam = cam_from_world.Inverse();
    std::vector<cv::Point3d> points_in_world;
    std::vector<Eigen::Vector2d> expected;
    for (int i = 0; i < kCases; ++i) {
      const Eigen::Vector3d point_in_cam = RandomVisiblePoint(camera, rng);
      const Eigen::Vector3d point_in_world = world_from_cam * point_in_cam;
      points_in_world.emplace_back(point_in_world.x(), point_in_world.y(), point_in_world.z());
      expected.push_back(ProjectOrDie(camera, cam_from_world * point_in_world));
    }
    const Eigen::AngleAxisd angle_axis(cam_from_world.rotation());
    const Eigen::Vector3d rotation_vector = angle_axis.angle() * angle_axis.axis();
    const cv::Vec3d rvec(rotation_vector.x(), rotation_vector.y(), rotation_vector.z());
    const cv::Vec3d tvec(cam_from_world.translation().x(), cam_from_world.translation().y(),
                         cam_from_world.translation().z());
    std::vector<cv::Point2d> projected;
    cv::projectPoints(points_in_world, rvec, tvec, CameraMatrix(camera),
                      DistortionCoefficients(camera), projected);
    ASSERT_EQ(projected.size(), expected.size());
    double worst = 0;
    for (size_t i = 0; i < projected.size(); ++i) {
      worst =
          std::max(worst, (Eigen::Vector2d(projected[i].x, projected[i].y) - expected[i]).norm());
    }
    EXPECT_LT(worst, 1e-6);
  }
}

TEST(CameraTest, UndistortAgreesWithOpenCvUndistortPoints) {
  std::mt19937 rng(56789);
  for (const Camera& camera : PinholeCameras()) {
    SCOPED_TRACE(Describe(camera));
    std::vector<Eigen::Vector2d> pixels = BorderPixels(camera);
    for (int i = 0; i < kCases; ++i) pixels.push_back(RandomPixel(camera, rng));
    std::vector<cv::Point2d> source;
    for (const Eigen::Vector2d& p : pixels) source.emplace_back(p.x(), p.y());
    std::vector<cv::Point2d> undistorted;
    // OpenCV's fixed-point iteration; the default 5 iterations are too few for a
    // strong lens at the corners, so iterate to convergence.
    cv::undistortPoints(source, undistorted, CameraMatrix(camera), DistortionCoefficients(camera),
                        cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT, 500, 0.0));
    ASSERT_EQ(undistorted.size(), pixels.size());
    double worst = 0;
    for (size_t i = 0; i < pixels.size(); ++i) {
      const Eigen::Vector2d distorted((pixels[i].x() - camera.cx()) / camera.fx(),
                                      (pixels[i].y() - camera.cy()) / camera.fy());
      const Eigen::Vector2d ours = camera.Undistort(distorted);
      worst = std::max(worst, (ours - Eigen::Vector2d(undistorted[i].x, undistorted[i].y)).norm());
    }
    // Normalised units: 1e-9 is about 5e-7 pixels.
    EXPECT_LT(worst, 1e-9);
  }
}

// ---------------------------------------------------------------------------------------
// Jacobians against central finite differences.

TEST(CameraTest, ProjectJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(67890);
  std::vector<Camera> cameras = PinholeCameras();
  cameras.push_back(MakeTelecentric());
  std::normal_distribution<double> normal(0.0, 5.0);
  for (const Camera& camera : cameras) {
    SCOPED_TRACE(Describe(camera));
    double worst = 0;
    for (int i = 0; i < kCases; ++i) {
      const Eigen::Vector3d point = camera.model() == CameraModel::kTelecentric
                                        ? Eigen::Vector3d(normal(rng), normal(rng), normal(rng))
                                        : RandomVisiblePoint(camera, rng);
      worst = std::max(worst, RelativeError(camera.ProjectJacobian(point),
                                            NumericProjectJacobian(camera, point)));
    }
    EXPECT_LT(worst, 1e-5);
  }
}

TEST(CameraTest, ProjectPoseJacobianMatchesFiniteDifferencesOfLeftPerturbation) {
  std::mt19937 rng(78901);
  std::vector<Camera> cameras = PinholeCameras();
  cameras.push_back(MakeTelecentric());
  std::normal_distribution<double> normal(0.0, 5.0);
  for (const Camera& camera : cameras) {
    SCOPED_TRACE(Describe(camera));
    double worst = 0;
    for (int i = 0; i < kCases; ++i) {
      const Rigid3 cam_from_world = RandomPose(rng);
      const Eigen::Vector3d point_in_cam =
          camera.model() == CameraModel::kTelecentric
              ? Eigen::Vector3d(normal(rng), normal(rng), normal(rng))
              : RandomVisiblePoint(camera, rng);
      const Eigen::Vector3d point_in_world = cam_from_world.Inverse() * point_in_cam;
      const Eigen::Matrix<double, 2, 6> analytic = camera.ProjectPoseJacobian(point_in_cam);
      const Eigen::Matrix<double, 2, 6> numeric =
          NumericPoseJacobian(camera, cam_from_world, point_in_world);
      worst = std::max(worst, RelativeError(analytic, numeric));
    }
    EXPECT_LT(worst, 1e-5);
  }
}

TEST(CameraTest, ProjectPoseJacobianIsNotTheRightPerturbation) {
  // The convention matters: a right perturbation cam_from_world * Exp(twist) gives a
  // different Jacobian for a general pose, so the finite-difference test above does
  // discriminate between the two.
  std::mt19937 rng(89012);
  const Camera camera = MakePinhole(kRealistic);
  const Rigid3 cam_from_world = RandomPose(rng);
  const Eigen::Vector3d point_in_cam = RandomVisiblePoint(camera, rng);
  const Eigen::Vector3d point_in_world = cam_from_world.Inverse() * point_in_cam;
  const double h = 1e-6;
  Eigen::Matrix<double, 2, 6> right;
  for (int i = 0; i < 6; ++i) {
    Rigid3::Vector6 twist = Rigid3::Vector6::Zero();
    twist[i] = h;
    right.col(i) = (ProjectOrDie(camera, cam_from_world * Rigid3::Exp(twist) * point_in_world) -
                    ProjectOrDie(camera, cam_from_world * Rigid3::Exp(-twist) * point_in_world)) /
                   (2 * h);
  }
  EXPECT_GT(RelativeError(camera.ProjectPoseJacobian(point_in_cam), right), 1e-2);
}

TEST(CameraTest, ProjectJacobianRejectsPointsBehindPinhole) {
  const Camera camera = MakePinhole(kRealistic);
  EXPECT_THROW(camera.ProjectJacobian({0.1, 0.2, 0.0}), InternalError);
  EXPECT_THROW(camera.ProjectJacobian({0.1, 0.2, -1.0}), InternalError);
  EXPECT_THROW(camera.ProjectPoseJacobian({0.1, 0.2, -1.0}), InternalError);
}

// ---------------------------------------------------------------------------------------
// Telecentric.

TEST(CameraTest, TelecentricProjectsIndependentlyOfDepth) {
  std::mt19937 rng(90123);
  const Camera camera = MakeTelecentric();
  std::uniform_real_distribution<double> coordinate(-15.0, 15.0), depth(-1000.0, 1000.0);
  for (int i = 0; i < kCases; ++i) {
    const double x = coordinate(rng), y = coordinate(rng);
    const Eigen::Vector2d pixel = ProjectOrDie(camera, {x, y, depth(rng)});
    EXPECT_NEAR(pixel.x(), camera.fx() * x + camera.cx(), 1e-12);
    EXPECT_NEAR(pixel.y(), camera.fy() * y + camera.cy(), 1e-12);
    EXPECT_EQ(ProjectOrDie(camera, {x, y, depth(rng)}), pixel);
  }
}

TEST(CameraTest, TelecentricUnprojectGivesOriginOnPlaneAndDirectionPlusZ) {
  std::mt19937 rng(11223);
  const Camera camera = MakeTelecentric();
  std::uniform_real_distribution<double> t(-500.0, 500.0);
  std::vector<Eigen::Vector2d> pixels = BorderPixels(camera);
  for (int i = 0; i < kCases; ++i) pixels.push_back(RandomPixel(camera, rng));
  double worst = 0;
  for (const Eigen::Vector2d& pixel : pixels) {
    const Ray3 ray = camera.Unproject(pixel);
    EXPECT_EQ(ray.origin.z(), 0.0);
    EXPECT_EQ(ray.direction, Eigen::Vector3d::UnitZ());
    EXPECT_NEAR(ray.origin.x(), (pixel.x() - camera.cx()) / camera.fx(), 1e-14);
    EXPECT_NEAR(ray.origin.y(), (pixel.y() - camera.cy()) / camera.fy(), 1e-14);
    // Every point of the ray, also behind the plane z = 0, lands on the pixel.
    const Eigen::Vector2d reprojected = ProjectOrDie(camera, ray.origin + t(rng) * ray.direction);
    worst = std::max(worst, (reprojected - pixel).norm());
  }
  EXPECT_LT(worst, 1e-6);
}

// ---------------------------------------------------------------------------------------
// Visibility and image bounds.

TEST(CameraTest, PinholeRejectsPointsBehindOrOnTheCameraPlane) {
  std::mt19937 rng(22334);
  std::normal_distribution<double> normal(0.0, 3.0);
  std::uniform_real_distribution<double> behind(-50.0, 0.0);
  for (const Camera& camera : PinholeCameras()) {
    for (int i = 0; i < kCases; ++i) {
      const Eigen::Vector3d point(normal(rng), normal(rng), behind(rng));
      Eigen::Vector2d pixel(-7.0, 13.0);
      EXPECT_FALSE(camera.Project(point, &pixel)) << point.transpose();
      EXPECT_EQ(pixel, Eigen::Vector2d(-7.0, 13.0));  // untouched
    }
    Eigen::Vector2d pixel(-7.0, 13.0);
    EXPECT_FALSE(camera.Project({0.0, 0.0, 0.0}, &pixel));
    EXPECT_FALSE(camera.Project({1e-12, 0.0, 1e-10}, &pixel));
    EXPECT_EQ(pixel, Eigen::Vector2d(-7.0, 13.0));
    EXPECT_TRUE(camera.Project({1e-7, 0.0, 1e-6}, &pixel));
  }
  // A telecentric camera sees points on both sides of its reference plane.
  Eigen::Vector2d pixel;
  EXPECT_TRUE(MakeTelecentric().Project({1.0, 2.0, -5.0}, &pixel));
}

TEST(CameraTest, IsInsideFollowsPixelCentreConvention) {
  const Camera camera = MakePinhole();
  const double w = kWidth, h = kHeight, tiny = 1e-9;
  EXPECT_TRUE(camera.IsInside({-0.5, -0.5}));
  EXPECT_TRUE(camera.IsInside({0.0, 0.0}));
  EXPECT_TRUE(camera.IsInside({w - 1.0, h - 1.0}));
  EXPECT_TRUE(camera.IsInside({w - 0.5 - tiny, h - 0.5 - tiny}));
  EXPECT_FALSE(camera.IsInside({-0.5 - tiny, 10.0}));
  EXPECT_FALSE(camera.IsInside({10.0, -0.5 - tiny}));
  EXPECT_FALSE(camera.IsInside({w - 0.5, 10.0}));
  EXPECT_FALSE(camera.IsInside({10.0, h - 0.5}));
  EXPECT_FALSE(camera.IsInside({std::nan(""), 10.0}));
  // A margin shrinks the image on every side.
  EXPECT_TRUE(camera.IsInside({1.5, 1.5}, 2.0));
  EXPECT_FALSE(camera.IsInside({1.5 - tiny, 100.0}, 2.0));
  EXPECT_FALSE(camera.IsInside({100.0, 1.5 - tiny}, 2.0));
  EXPECT_TRUE(camera.IsInside({w - 2.5 - tiny, h - 2.5 - tiny}, 2.0));
  EXPECT_FALSE(camera.IsInside({w - 2.5, 100.0}, 2.0));
  EXPECT_FALSE(camera.IsInside({100.0, h - 2.5}, 2.0));
}

TEST(CameraTest, IsInsideAgreesWithRoundingToAPixelIndex) {
  // Inside iff the nearest pixel centre (floor(u + 0.5)) is a valid index.
  std::mt19937 rng(33445);
  const Camera camera = MakePinhole();
  std::uniform_real_distribution<double> u(-20.0, kWidth + 20.0), v(-20.0, kHeight + 20.0);
  for (int i = 0; i < 10 * kCases; ++i) {
    const Eigen::Vector2d pixel(u(rng), v(rng));
    const long col = std::lround(std::floor(pixel.x() + 0.5));
    const long row = std::lround(std::floor(pixel.y() + 0.5));
    const bool expected = col >= 0 && col < kWidth && row >= 0 && row < kHeight;
    EXPECT_EQ(camera.IsInside(pixel), expected) << pixel.transpose();
  }
}

// ---------------------------------------------------------------------------------------
// Scaling.

TEST(CameraTest, ScaledHalfMapsPixelsThroughPixelCentres) {
  std::mt19937 rng(44556);
  std::vector<Camera> cameras = PinholeCameras();
  cameras.push_back(MakeTelecentric());
  std::normal_distribution<double> normal(0.0, 5.0);
  for (const Camera& camera : cameras) {
    SCOPED_TRACE(Describe(camera));
    const Camera half = camera.Scaled(0.5);
    EXPECT_EQ(half.model(), camera.model());
    EXPECT_EQ(half.width(), kWidth / 2);
    EXPECT_EQ(half.height(), kHeight / 2);
    EXPECT_EQ(half.distortion(), camera.distortion());
    double worst = 0;
    for (int i = 0; i < kCases; ++i) {
      const Eigen::Vector3d point = camera.model() == CameraModel::kTelecentric
                                        ? Eigen::Vector3d(normal(rng), normal(rng), normal(rng))
                                        : RandomVisiblePoint(camera, rng);
      const Eigen::Vector2d full = ProjectOrDie(camera, point);
      const Eigen::Vector2d expected = (full.array() + 0.5) * 0.5 - 0.5;
      worst = std::max(worst, (ProjectOrDie(half, point) - expected).norm());
    }
    EXPECT_LT(worst, 1e-9);
  }
  // The image border maps onto the image border.
  const Camera half = MakePinhole().Scaled(0.5);
  EXPECT_TRUE(half.IsInside({-0.5, -0.5}));
  EXPECT_FALSE(half.IsInside({kWidth / 2 - 0.5, 0.0}));
}

// ---------------------------------------------------------------------------------------
// Invariants.

TEST(CameraTest, InvalidConstructionThrows) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Camera::Pinhole(640, 480, 0.0, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, -500, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, 500, 0.0, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(0, 480, 500, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 0, 500, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(-640, 480, 500, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, nan, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, 500, nan, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, inf, 500, 320, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, 500, 500, nan, 240), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, 500, 500, 320, inf), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, 500, 500, 320, 240, {nan, 0, 0, 0, 0}), InternalError);
  EXPECT_THROW(Camera::Pinhole(640, 480, 500, 500, 320, 240, {0, 0, 0, 0, inf}), InternalError);
  EXPECT_THROW(Camera::Telecentric(640, 480, 0.0, 25, 320, 240), InternalError);
  EXPECT_THROW(Camera::Telecentric(0, 480, 25, 25, 320, 240), InternalError);
  EXPECT_THROW(Camera::Telecentric(640, 480, 25, nan, 320, 240), InternalError);
  EXPECT_NO_THROW(Camera::Pinhole(1, 1, 1e-3, 1e-3, -1e3, 1e3, kRealistic));
  EXPECT_THROW(MakePinhole().Scaled(0.0), InternalError);
  EXPECT_THROW(MakePinhole().Scaled(-0.5), InternalError);
}

TEST(CameraTest, DefaultCameraIsInvalidAndRefusesToProject) {
  const Camera camera;
  EXPECT_FALSE(camera.valid());
  Eigen::Vector2d pixel;
  EXPECT_THROW(camera.Project({0, 0, 1}, &pixel), InternalError);
  EXPECT_THROW(camera.Unproject({0, 0}), InternalError);
  EXPECT_TRUE(MakePinhole().valid());
  EXPECT_EQ(ToString(CameraModel::kPinhole), "pinhole");
  EXPECT_EQ(ToString(CameraModel::kTelecentric), "telecentric");
}

}  // namespace
}  // namespace cadinspect
