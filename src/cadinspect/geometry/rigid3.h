// Rigid3: the one pose type. A rigid transform y = R x + t with R orthonormal (det +1).
// Name instances <to>_from_<from> (cam_from_world, world_from_part); composition reads
// right to left: cam_from_part = cam_from_world * world_from_part.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <string>

namespace cadinspect {

class Rigid3 {
 public:
  using Matrix3 = Eigen::Matrix3d;
  using Vector3 = Eigen::Vector3d;
  using Vector6 = Eigen::Matrix<double, 6, 1>;

  Rigid3() : rotation_(Matrix3::Identity()), translation_(Vector3::Zero()) {}
  // Checks that rotation is orthonormal with det +1 (tolerance 1e-6): a caller's bug
  // otherwise. Use FromMatrixChecked or FromNoisyRotation for input data.
  Rigid3(const Matrix3& rotation, const Vector3& translation);
  Rigid3(const Eigen::Quaterniond& rotation, const Vector3& translation);

  static Rigid3 Identity() { return Rigid3(); }
  static Rigid3 Translation(const Vector3& translation);
  // Rotation of angle_rad about a unit axis, with no translation.
  static Rigid3 AxisAngle(const Vector3& axis, double angle_rad);
  // Repairs a nearly orthonormal rotation (nearest rotation by SVD).
  static Rigid3 FromNoisyRotation(const Matrix3& rotation, const Vector3& translation);
  // A camera at `eye` looking at `target`, OpenCV camera frame (x right, y down, z
  // forward); `up` is the world direction that appears up in the image (-y).
  // Returns cam_from_world.
  static Rigid3 LookAt(const Vector3& eye, const Vector3& target, const Vector3& up);

  // Exponential map of se(3): twist = (rho, phi) with phi the rotation vector; the
  // translation follows the left Jacobian (as Sophus). Log is its inverse.
  static Rigid3 Exp(const Vector6& twist);
  Vector6 Log() const;

  const Matrix3& rotation() const { return rotation_; }
  const Vector3& translation() const { return translation_; }
  Eigen::Quaterniond quaternion() const { return Eigen::Quaterniond(rotation_); }
  Eigen::Matrix4d matrix() const;

  Rigid3 Inverse() const;
  Rigid3 operator*(const Rigid3& other) const;
  Vector3 operator*(const Vector3& point) const { return rotation_ * point + translation_; }
  Vector3 Rotate(const Vector3& direction) const { return rotation_ * direction; }

  // Angle of the relative rotation, radians, and distance between translations.
  double RotationAngleTo(const Rigid3& other) const;
  double TranslationDistanceTo(const Rigid3& other) const;

  // Row-major 4x4 as in FORMATS.md.
  std::array<double, 16> ToRowMajor() const;

 private:
  Matrix3 rotation_;
  Vector3 translation_;
};

// Result of checking 16 numbers from a file.
struct RowMajorCheck {
  bool ok = false;
  std::string problem;  // what is wrong, when !ok
};

// FORMATS.md: rejects a rotation that is not orthonormal within `tolerance` (1e-4),
// det != +1, or a last row other than 0 0 0 1.
RowMajorCheck CheckRowMajor(const double* values16, double tolerance = 1e-4);
// Builds from checked numbers; the rotation is re-orthonormalised so that the value
// keeps its invariant exactly. Throws InternalError if CheckRowMajor fails (callers
// that read files check first and raise an InputError naming the file and key).
Rigid3 Rigid3FromRowMajor(const double* values16, double tolerance = 1e-4);

}  // namespace cadinspect
