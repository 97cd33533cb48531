#include "cadinspect/geometry/rigid3.h"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "cadinspect/util/check.h"

namespace cadinspect {
namespace {

constexpr double kConstructTolerance = 1e-6;

double OrthonormalityError(const Eigen::Matrix3d& r) {
  return (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace

Rigid3::Rigid3(const Matrix3& rotation, const Vector3& translation)
    : rotation_(rotation), translation_(translation) {
  CADINSPECT_CHECK(rotation.allFinite() && translation.allFinite()) << "non-finite pose";
  CADINSPECT_CHECK(OrthonormalityError(rotation) < kConstructTolerance &&
                   rotation.determinant() > 0)
      << "rotation is not orthonormal with det +1";
}

Rigid3::Rigid3(const Eigen::Quaterniond& rotation, const Vector3& translation)
    : Rigid3(rotation.normalized().toRotationMatrix(), translation) {}

Rigid3 Rigid3::Translation(const Vector3& translation) {
  return Rigid3(Matrix3::Identity(), translation);
}

Rigid3 Rigid3::AxisAngle(const Vector3& axis, double angle_rad) {
  CADINSPECT_CHECK(axis.norm() > 0) << "zero rotation axis";
  return Rigid3(Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix(),
                Vector3::Zero());
}

Rigid3 Rigid3::FromNoisyRotation(const Matrix3& rotation, const Vector3& translation) {
  CADINSPECT_CHECK(rotation.allFinite()) << "non-finite rotation";
  return Rigid3(NearestRotation(rotation), translation);
}

Rigid3 Rigid3::LookAt(const Vector3& eye, const Vector3& target, const Vector3& up) {
  const Vector3 z = (target - eye).normalized();
  CADINSPECT_CHECK((target - eye).norm() > 0) << "eye equals target";
  Vector3 x = z.cross(up);  // right = forward x up flips to image-right with y down
  if (x.norm() < 1e-9) {
    // up parallel to the viewing direction: pick any perpendicular.
    x = z.unitOrthogonal();
  }
  x.normalize();
  const Vector3 y = z.cross(x);  // down
  Matrix3 world_from_cam_rotation;
  world_from_cam_rotation.col(0) = x;
  world_from_cam_rotation.col(1) = y;
  world_from_cam_rotation.col(2) = z;
  const Rigid3 world_from_cam = FromNoisyRotation(world_from_cam_rotation, eye);
  return world_from_cam.Inverse();
}

Rigid3 Rigid3::Exp(const Vector6& twist) {
  const Vector3 rho = twist.head<3>();
  const Vector3 phi = twist.tail<3>();
  const double theta = phi.norm();
  const Matrix3 phi_hat = Hat(phi);
  Matrix3 rotation;
  Matrix3 left_jacobian;
  if (theta < 1e-8) {
    rotation = Matrix3::Identity() + phi_hat;
    left_jacobian = Matrix3::Identity() + 0.5 * phi_hat;
  } else {
    rotation = Eigen::AngleAxisd(theta, phi / theta).toRotationMatrix();
    const double t2 = theta * theta;
    left_jacobian = Matrix3::Identity() + (1 - std::cos(theta)) / t2 * phi_hat +
                    (theta - std::sin(theta)) / (t2 * theta) * phi_hat * phi_hat;
  }
  return FromNoisyRotation(rotation, left_jacobian * rho);
}

Rigid3::Vector6 Rigid3::Log() const {
  const Eigen::AngleAxisd angle_axis(rotation_);
  const double theta = angle_axis.angle();
  const Vector3 phi = angle_axis.axis() * theta;
  const Matrix3 phi_hat = Hat(phi);
  Matrix3 inverse_jacobian;
  if (theta < 1e-8) {
    inverse_jacobian = Matrix3::Identity() - 0.5 * phi_hat;
  } else {
    const double half = 0.5 * theta;
    inverse_jacobian = Matrix3::Identity() - 0.5 * phi_hat +
                       (1 - half * std::cos(half) / std::sin(half)) / (theta * theta) *
                           phi_hat * phi_hat;
  }
  Vector6 twist;
  twist.head<3>() = inverse_jacobian * translation_;
  twist.tail<3>() = phi;
  return twist;
}

Eigen::Matrix4d Rigid3::matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = rotation_;
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

Rigid3 Rigid3::Inverse() const {
  const Matrix3 inverse_rotation = rotation_.transpose();
  return Rigid3(inverse_rotation, -(inverse_rotation * translation_));
}

Rigid3 Rigid3::operator*(const Rigid3& other) const {
  // Re-orthonormalise occasionally drifting products so the invariant holds exactly.
  Matrix3 rotation = rotation_ * other.rotation_;
  if (OrthonormalityError(rotation) > 1e-9) rotation = NearestRotation(rotation);
  return Rigid3(rotation, rotation_ * other.translation_ + translation_);
}

double Rigid3::RotationAngleTo(const Rigid3& other) const {
  // atan2 of sine and cosine: acos of the trace alone cannot resolve angles below ~2e-8.
  const Matrix3 relative = rotation_.transpose() * other.rotation_;
  const Vector3 twice_sine_axis(relative(2, 1) - relative(1, 2), relative(0, 2) - relative(2, 0),
                                relative(1, 0) - relative(0, 1));
  return std::atan2(0.5 * twice_sine_axis.norm(), 0.5 * (relative.trace() - 1.0));
}

double Rigid3::TranslationDistanceTo(const Rigid3& other) const {
  return (translation_ - other.translation_).norm();
}

std::array<double, 16> Rigid3::ToRowMajor() const {
  std::array<double, 16> values{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) values[r * 4 + c] = rotation_(r, c);
    values[r * 4 + 3] = translation_(r);
  }
  values[15] = 1.0;
  return values;
}

RowMajorCheck CheckRowMajor(const double* v, double tolerance) {
  RowMajorCheck check;
  for (int i = 0; i < 16; ++i) {
    if (!std::isfinite(v[i])) {
      check.problem = "expected 16 finite numbers";
      return check;
    }
  }
  if (std::abs(v[12]) > 1e-9 || std::abs(v[13]) > 1e-9 || std::abs(v[14]) > 1e-9 ||
      std::abs(v[15] - 1.0) > 1e-9) {
    check.problem = "expected the last row to be 0 0 0 1";
    return check;
  }
  Eigen::Matrix3d r;
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) r(row, col) = v[row * 4 + col];
  const double error = OrthonormalityError(r);
  if (error > tolerance) {
    std::ostringstream s;
    s << "expected an orthonormal rotation (tolerance " << tolerance << "), off by " << error;
    check.problem = s.str();
    return check;
  }
  if (r.determinant() < 0) {
    check.problem = "expected a rotation with determinant +1, got a reflection";
    return check;
  }
  check.ok = true;
  return check;
}

Rigid3 Rigid3FromRowMajor(const double* v, double tolerance) {
  const RowMajorCheck check = CheckRowMajor(v, tolerance);
  CADINSPECT_CHECK(check.ok) << check.problem;
  Eigen::Matrix3d r;
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) r(row, col) = v[row * 4 + col];
  return Rigid3::FromNoisyRotation(r, Eigen::Vector3d(v[3], v[7], v[11]));
}

}  // namespace cadinspect
