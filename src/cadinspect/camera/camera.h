// Camera models: pinhole with OpenCV's distortion (k1 k2 p1 p2 k3) and telecentric
// (orthographic). Camera frame is OpenCV's: x right, y down, z forward; pixel (0,0) is
// the centre of the top-left pixel. A value type: constructors check the invariants
// (positive size and focal lengths, finite values).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>

#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

enum class CameraModel { kPinhole, kTelecentric };

std::string ToString(CameraModel model);  // "pinhole" / "telecentric" (FORMATS.md)

// A ray in some frame: origin + t * direction, direction of unit length.
struct Ray3 {
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
};

class Camera {
 public:
  using Distortion = std::array<double, 5>;  // k1 k2 p1 p2 k3

  Camera() = default;  // an invalid camera (width 0); assign a factory's result
  static Camera Pinhole(int width, int height, double fx, double fy, double cx, double cy,
                        const Distortion& distortion = {});
  // fx, fy in pixels per millimetre.
  static Camera Telecentric(int width, int height, double fx, double fy, double cx, double cy);

  CameraModel model() const { return model_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  const Distortion& distortion() const { return distortion_; }
  bool HasDistortion() const;
  bool valid() const { return width_ > 0; }

  // Pixel of a point in the camera frame. False (pixel untouched) when a pinhole
  // camera's point is not in front of it (z <= 1e-9). The pixel may be outside the
  // image: see IsInside.
  bool Project(const Eigen::Vector3d& point_in_cam, Eigen::Vector2d* pixel) const;
  // The pixel box of a world box's eight corners seen from `cam_from_world` (where in the
  // image something inside the box can be). False (*pixels untouched) when a corner is
  // not in front of the camera.
  bool ProjectBox(const Eigen::AlignedBox3d& box_in_world, const Rigid3& cam_from_world,
                  Eigen::AlignedBox2d* pixels) const;
  // d pixel / d point_in_cam (2x3), including distortion.
  Eigen::Matrix<double, 2, 3> ProjectJacobian(const Eigen::Vector3d& point_in_cam) const;
  // d pixel / d twist for a left perturbation cam_from_world <- Exp(twist) *
  // cam_from_world, twist = (rho, phi), evaluated at point_in_cam (2x6).
  Eigen::Matrix<double, 2, 6> ProjectPoseJacobian(const Eigen::Vector3d& point_in_cam) const;

  // The ray in the camera frame through a pixel. Pinhole: origin 0, direction through
  // the undistorted normalised point, z > 0. Telecentric: origin (x, y, 0), direction +z.
  Ray3 Unproject(const Eigen::Vector2d& pixel) const;

  // Normalised image coordinates (x/z, y/z) through OpenCV's distortion and back
  // (iterative, converges for the distortion of real lenses within the image).
  Eigen::Vector2d Distort(const Eigen::Vector2d& undistorted) const;
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;

  bool IsInside(const Eigen::Vector2d& pixel, double margin = 0.0) const;
  // Same model with the image scaled by `factor` (resolution pyramids).
  Camera Scaled(double factor) const;

  bool operator==(const Camera& other) const = default;

 private:
  Camera(CameraModel model, int width, int height, double fx, double fy, double cx, double cy,
         const Distortion& distortion);

  CameraModel model_ = CameraModel::kPinhole;
  int width_ = 0;
  int height_ = 0;
  double fx_ = 0, fy_ = 0, cx_ = 0, cy_ = 0;
  Distortion distortion_{};
};

}  // namespace cadinspect
