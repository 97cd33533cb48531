#include "cadinspect/camera/camera.h"

#include <cmath>

#include "cadinspect/util/check.h"

namespace cadinspect {
namespace {

constexpr double kMinDepth = 1e-9;

void CheckIntrinsics(int width, int height, double fx, double fy, double cx, double cy) {
  CADINSPECT_CHECK(width > 0 && height > 0) << "camera size must be positive";
  CADINSPECT_CHECK(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0)
      << "focal lengths must be positive";
  CADINSPECT_CHECK(std::isfinite(cx) && std::isfinite(cy)) << "principal point must be finite";
}

}  // namespace

std::string ToString(CameraModel model) {
  return model == CameraModel::kPinhole ? "pinhole" : "telecentric";
}

Camera Camera::Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                       const Distortion& distortion) {
  for (double d : distortion) CADINSPECT_CHECK(std::isfinite(d)) << "distortion must be finite";
  return Camera(CameraModel::kPinhole, width, height, fx, fy, cx, cy, distortion);
}

Camera Camera::Telecentric(int width, int height, double fx, double fy, double cx, double cy) {
  return Camera(CameraModel::kTelecentric, width, height, fx, fy, cx, cy, {});
}

Camera::Camera(CameraModel model, int width, int height, double fx, double fy, double cx, double cy,
               const Distortion& distortion)
    : model_(model), width_(width), height_(height), fx_(fx), fy_(fy), cx_(cx), cy_(cy), distortion_(distortion) {
  CheckIntrinsics(width, height, fx, fy, cx, cy);
}

bool Camera::HasDistortion() const {
  for (double d : distortion_)
    if (d != 0.0) return true;
  return false;
}

Eigen::Vector2d Camera::Distort(const Eigen::Vector2d& p) const {
  const auto& [k1, k2, p1, p2, k3] = distortion_;
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d Camera::Undistort(const Eigen::Vector2d& distorted) const {
  if (!HasDistortion()) return distorted;
  // Newton iterations on Distort(p) = distorted, starting from the distorted point.
  Eigen::Vector2d p = distorted;
  const auto& [k1, k2, p1, p2, k3] = distortion_;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
    Eigen::Matrix2d jacobian;
    jacobian(0, 0) = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
    jacobian(0, 1) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    jacobian(1, 0) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    jacobian(1, 1) = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
    const Eigen::Vector2d residual = Distort(p) - distorted;
    if (residual.squaredNorm() < 1e-28) break;
    p -= jacobian.inverse() * residual;
  }
  return p;
}

bool Camera::ProjectBox(const Eigen::AlignedBox3d& box_in_world, const Rigid3& cam_from_world,
                        Eigen::AlignedBox2d* pixels) const {
  Eigen::AlignedBox2d seen;
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector2d pixel;
    if (!Project(cam_from_world * box_in_world.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)), &pixel))
      return false;
    seen.extend(pixel);
  }
  *pixels = seen;
  return true;
}

bool Camera::Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) const {
  CADINSPECT_CHECK(valid()) << "camera not initialised";
  if (model_ == CameraModel::kTelecentric) {
    *pixel = {fx_ * point_in_cam.x() + cx_, fy_ * point_in_cam.y() + cy_};
    return true;
  }
  if (point_in_cam.z() <= kMinDepth) return false;
  Eigen::Vector2d normalised(point_in_cam.x() / point_in_cam.z(),
                             point_in_cam.y() / point_in_cam.z());
  if (HasDistortion()) normalised = Distort(normalised);
  *pixel = {fx_ * normalised.x() + cx_, fy_ * normalised.y() + cy_};
  return true;
}

Eigen::Matrix<double, 2, 3> Camera::ProjectJacobian(const Eigen::Vector3d& point_in_cam) const {
  Eigen::Matrix<double, 2, 3> jacobian = Eigen::Matrix<double, 2, 3>::Zero();
  if (model_ == CameraModel::kTelecentric) {
    jacobian(0, 0) = fx_;
    jacobian(1, 1) = fy_;
    return jacobian;
  }
  const double z = point_in_cam.z();
  CADINSPECT_CHECK_GT(z, kMinDepth);
  const double x = point_in_cam.x() / z, y = point_in_cam.y() / z;
  // d normalised / d point
  Eigen::Matrix<double, 2, 3> dn;
  dn << 1 / z, 0, -x / z, 0, 1 / z, -y / z;
  Eigen::Matrix2d dd = Eigen::Matrix2d::Identity();
  if (HasDistortion()) {
    const auto& [k1, k2, p1, p2, k3] = distortion_;
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double dradial = k1 + r2 * (2 * k2 + 3 * k3 * r2);
    dd(0, 0) = radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x;
    dd(0, 1) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    dd(1, 0) = 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y;
    dd(1, 1) = radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
  }
  Eigen::Matrix2d scale;
  scale << fx_, 0, 0, fy_;
  jacobian = scale * dd * dn;
  return jacobian;
}

Eigen::Matrix<double, 2, 6> Camera::ProjectPoseJacobian(const Eigen::Vector3d& point_in_cam) const {
  // Left perturbation: p' = Exp(twist) p ~ p + rho + phi x p, so dp'/d(rho, phi) =
  // [I, -hat(p)].
  Eigen::Matrix<double, 3, 6> dpoint;
  dpoint.leftCols<3>().setIdentity();
  const Eigen::Vector3d& p = point_in_cam;
  dpoint.rightCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;
  return ProjectJacobian(point_in_cam) * dpoint;
}

Ray3 Camera::Unproject(const Eigen::Vector2d& pixel) const {
  CADINSPECT_CHECK(valid()) << "camera not initialised";
  const double x = (pixel.x() - cx_) / fx_;
  const double y = (pixel.y() - cy_) / fy_;
  if (model_ == CameraModel::kTelecentric) {
    return {Eigen::Vector3d(x, y, 0.0), Eigen::Vector3d::UnitZ()};
  }
  const Eigen::Vector2d undistorted = Undistort({x, y});
  return {Eigen::Vector3d::Zero(), Eigen::Vector3d(undistorted.x(), undistorted.y(), 1.0).normalized()};
}

bool Camera::IsInside(const Eigen::Vector2d& pixel, double margin) const {
  return pixel.x() >= -0.5 + margin && pixel.y() >= -0.5 + margin &&
         pixel.x() < width_ - 0.5 - margin && pixel.y() < height_ - 0.5 - margin;
}

Camera Camera::Scaled(double factor) const {
  CADINSPECT_CHECK_GT(factor, 0.0);
  Camera scaled = *this;
  scaled.width_ = std::max(1, static_cast<int>(std::lround(width_ * factor)));
  scaled.height_ = std::max(1, static_cast<int>(std::lround(height_ * factor)));
  scaled.fx_ = fx_ * factor;
  scaled.fy_ = fy_ * factor;
  // Pixel centres: (u + 0.5) scales, so c' = (c + 0.5) * factor - 0.5.
  scaled.cx_ = (cx_ + 0.5) * factor - 0.5;
  scaled.cy_ = (cy_ + 0.5) * factor - 0.5;
  return scaled;
}

}  // namespace cadinspect
