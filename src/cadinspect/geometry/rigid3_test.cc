#include "cadinspect/geometry/rigid3.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

class Rigid3Property : public ::testing::Test {
 protected:
  Rigid3::Vector3 RandomVector(double scale) {
    std::uniform_real_distribution<double> u(-scale, scale);
    return {u(rng_), u(rng_), u(rng_)};
  }
  Rigid3 RandomPose() {
    std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
    Rigid3::Vector3 axis = RandomVector(1.0);
    if (axis.norm() < 1e-3) axis = Rigid3::Vector3::UnitZ();
    return Rigid3::Translation(RandomVector(500.0)) * Rigid3::AxisAngle(axis, angle(rng_));
  }

  std::mt19937 rng_{20240611};
};

void ExpectNear(const Rigid3& a, const Rigid3& b, double tolerance) {
  EXPECT_LT(a.RotationAngleTo(b), tolerance);
  EXPECT_LT(a.TranslationDistanceTo(b), tolerance * (1 + b.translation().norm()));
}

TEST_F(Rigid3Property, ComposeThenInvert) {
  for (int i = 0; i < 200; ++i) {
    const Rigid3 a_from_b = RandomPose();
    const Rigid3 b_from_c = RandomPose();
    const Rigid3 a_from_c = a_from_b * b_from_c;
    ExpectNear(a_from_c.Inverse(), b_from_c.Inverse() * a_from_b.Inverse(), 1e-9);
    ExpectNear(a_from_b * a_from_b.Inverse(), Rigid3::Identity(), 1e-9);
    ExpectNear(a_from_b.Inverse().Inverse(), a_from_b, 1e-9);
    const Rigid3::Vector3 point_in_c = RandomVector(100.0);
    EXPECT_LT((a_from_c * point_in_c - a_from_b * (b_from_c * point_in_c)).norm(), 1e-9);
    EXPECT_LT((a_from_c.Inverse() * (a_from_c * point_in_c) - point_in_c).norm(), 1e-9);
    // The matrix form composes the same way.
    EXPECT_TRUE(a_from_c.matrix().isApprox(a_from_b.matrix() * b_from_c.matrix(), 1e-12));
  }
}

TEST_F(Rigid3Property, ExpLogRoundTrip) {
  std::uniform_real_distribution<double> angle(0.0, std::numbers::pi - 1e-3);
  for (int i = 0; i < 200; ++i) {
    Rigid3::Vector6 twist;
    const Rigid3::Vector3 axis = RandomVector(1.0).normalized();
    twist.head<3>() = RandomVector(50.0);
    twist.tail<3>() = axis * angle(rng_);
    const Rigid3::Vector6 back = Rigid3::Exp(twist).Log();
    EXPECT_LT((back - twist).norm(), 1e-8 * (1 + twist.norm())) << twist.transpose();
    const Rigid3 pose = RandomPose();
    ExpectNear(Rigid3::Exp(pose.Log()), pose, 1e-9);
  }
}

TEST_F(Rigid3Property, ExpOfSmallTwists) {
  for (double scale : {0.0, 1e-12, 1e-9, 1e-6}) {
    Rigid3::Vector6 twist;
    twist << 1, 2, 3, scale, -scale, 2 * scale;
    const Rigid3 pose = Rigid3::Exp(twist);
    EXPECT_LT((pose.translation() - Rigid3::Vector3(1, 2, 3)).norm(), 1e-5);
    EXPECT_LT((pose.Log() - twist).norm(), 1e-9);
  }
  // A pure rotation's translation follows the left Jacobian: rotation about z by pi/2
  // with rho = (1, 0, 0) moves along the arc to (2/pi, 2/pi, 0).
  Rigid3::Vector6 quarter;
  quarter << 1, 0, 0, 0, 0, std::numbers::pi / 2;
  const Rigid3 pose = Rigid3::Exp(quarter);
  EXPECT_NEAR(pose.translation().x(), 2 / std::numbers::pi, 1e-12);
  EXPECT_NEAR(pose.translation().y(), 2 / std::numbers::pi, 1e-12);
}

TEST_F(Rigid3Property, LookAtPutsTheTargetOnPlusZ) {
  for (int i = 0; i < 100; ++i) {
    const Rigid3::Vector3 eye = RandomVector(1000.0);
    const Rigid3::Vector3 target = RandomVector(100.0);
    Rigid3::Vector3 up = RandomVector(1.0);
    if (up.norm() < 1e-3) up = Rigid3::Vector3::UnitZ();
    const Rigid3 cam_from_world = Rigid3::LookAt(eye, target, up);
    const Rigid3::Vector3 target_in_cam = cam_from_world * target;
    const double distance = (target - eye).norm();
    EXPECT_NEAR(target_in_cam.z(), distance, 1e-9 * distance);
    EXPECT_LT(target_in_cam.head<2>().norm(), 1e-9 * distance);
    EXPECT_LT((cam_from_world * eye).norm(), 1e-9 * (1 + eye.norm()));
    // `up` appears up in the image (-y), unless it is along the viewing direction.
    const Rigid3::Vector3 up_in_cam = cam_from_world.Rotate(up.normalized());
    if (up_in_cam.head<2>().norm() > 1e-3) {
      EXPECT_LT(up_in_cam.y(), 0.0);
      EXPECT_NEAR(up_in_cam.x(), 0.0, 1e-9);
    }
  }
  // Up parallel to the viewing direction still gives a valid pose.
  const Rigid3 straight_down = Rigid3::LookAt({0, 0, 10}, {0, 0, 0}, {0, 0, 1});
  EXPECT_NEAR((straight_down * Rigid3::Vector3::Zero()).z(), 10.0, 1e-12);
}

std::array<double, 16> RowMajor(const Rigid3& pose) { return pose.ToRowMajor(); }

TEST_F(Rigid3Property, RowMajorRoundTrip) {
  for (int i = 0; i < 50; ++i) {
    const Rigid3 pose = RandomPose();
    const auto values = RowMajor(pose);
    ASSERT_TRUE(CheckRowMajor(values.data()).ok);
    ExpectNear(Rigid3FromRowMajor(values.data()), pose, 1e-12);
  }
}

TEST(Rigid3, CheckRowMajorRejectsBadInput) {
  const Rigid3 pose = Rigid3::Translation({1, 2, 3}) * Rigid3::AxisAngle({1, 2, 3}, 0.7);
  auto values = pose.ToRowMajor();

  auto off = values;
  off[1] += 1e-3;  // not orthonormal
  const RowMajorCheck off_check = CheckRowMajor(off.data());
  EXPECT_FALSE(off_check.ok);
  EXPECT_NE(off_check.problem.find("orthonormal"), std::string::npos) << off_check.problem;
  EXPECT_THROW(Rigid3FromRowMajor(off.data()), InternalError);

  auto nearly = values;
  nearly[1] += 1e-5;  // within the default tolerance 1e-4: accepted and repaired
  EXPECT_TRUE(CheckRowMajor(nearly.data()).ok);
  const Rigid3 repaired = Rigid3FromRowMajor(nearly.data());
  EXPECT_LT((repaired.rotation().transpose() * repaired.rotation() - Eigen::Matrix3d::Identity())
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
  EXPECT_LT(repaired.RotationAngleTo(pose), 1e-4);

  auto reflection = values;
  for (int c = 0; c < 3; ++c) reflection[c] = -reflection[c];  // flip the first row
  const RowMajorCheck reflection_check = CheckRowMajor(reflection.data());
  EXPECT_FALSE(reflection_check.ok);
  EXPECT_NE(reflection_check.problem.find("reflection"), std::string::npos);

  auto last_row = values;
  last_row[14] = 0.5;
  const RowMajorCheck last_row_check = CheckRowMajor(last_row.data());
  EXPECT_FALSE(last_row_check.ok);
  EXPECT_NE(last_row_check.problem.find("last row"), std::string::npos);
  last_row = values;
  last_row[15] = 2.0;
  EXPECT_FALSE(CheckRowMajor(last_row.data()).ok);

  auto not_finite = values;
  not_finite[5] = std::nan("");
  EXPECT_FALSE(CheckRowMajor(not_finite.data()).ok);

  // A looser tolerance accepts what the default rejects.
  EXPECT_TRUE(CheckRowMajor(off.data(), 1e-2).ok);
}

TEST(Rigid3, ConstructorChecksTheRotation) {
  Eigen::Matrix3d scaled = 1.01 * Eigen::Matrix3d::Identity();
  EXPECT_THROW(Rigid3(scaled, Eigen::Vector3d::Zero()), InternalError);
  Eigen::Matrix3d mirror = Eigen::Matrix3d::Identity();
  mirror(2, 2) = -1;
  EXPECT_THROW(Rigid3(mirror, Eigen::Vector3d::Zero()), InternalError);
  EXPECT_THROW(Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, std::nan(""), 0)),
               InternalError);
  EXPECT_THROW(Rigid3::AxisAngle(Eigen::Vector3d::Zero(), 1.0), InternalError);
  // FromNoisyRotation repairs a nearly orthonormal matrix.
  const Rigid3 repaired = Rigid3::FromNoisyRotation(scaled, Eigen::Vector3d::Zero());
  EXPECT_LT(repaired.RotationAngleTo(Rigid3::Identity()), 1e-12);
}

TEST(Rigid3, QuaternionAndAngles) {
  const Rigid3 pose = Rigid3::AxisAngle({0, 0, 1}, 0.5);
  const Rigid3 from_quaternion(pose.quaternion(), Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(from_quaternion.RotationAngleTo(pose), 0.0, 1e-7);
  EXPECT_NEAR(Rigid3::Identity().RotationAngleTo(pose), 0.5, 1e-12);
  EXPECT_NEAR(from_quaternion.TranslationDistanceTo(pose), 1.0, 1e-12);
}

}  // namespace
}  // namespace cadinspect
