// SimPositioner: a robot arm that carries the camera and reaches a commanded camera pose
// with the error profiled in RoboCam (003_0c824efdb6eed75e.txt §3.2): a translation
// error of 0.9-2.2 cm that varies smoothly with the target (targets < 5 cm apart get
// errors < 1 cm apart) and a little orientation error. Seeded and deterministic: the
// same target always gives the same error, as a real arm's repeatable error does.
//
// The model: the error is a smooth field over the target camera position. Its size
// m(p) = min + (max - min) * s(p) and its direction (azimuth, elevation) are sums of a
// few random cosines with wavelengths of `correlation_length_mm` and more, so the field
// is smooth with bounded gradient. The orientation error is a rotation vector field of
// the same kind with magnitude up to `max_rotation_error_deg`.
//
// The paper reports the orientation error as a cosine distance of ~0.01 between the
// Euler-angle vectors of the planned and reached poses. Taken literally, 0.01 on vectors
// of ~180 deg (a camera looking down) means some 25 deg, which contradicts the paper's
// own reading ("little orientation error") and its sub-pixel rectified results; we model
// a small rotation (0.2-1 deg) and test that the paper's cosine distance stays <= 0.01.
#pragma once

#include <cstdint>

#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct PositionerErrorOptions {
  std::uint64_t seed = 7;                 // the arm's individual error field
  double min_translation_error_mm = 9.0;  // smallest error size over the workspace
  double max_translation_error_mm = 22.0; // largest error size
  double correlation_length_mm = 600.0;   // shortest wavelength of the field (smoothness)
  double min_rotation_error_deg = 0.2;    // orientation error size range
  double max_rotation_error_deg = 1.0;

  void Check() const;  // InputError("<options>", field, ...)
};

class SimPositioner {
 public:
  explicit SimPositioner(const PositionerErrorOptions& options = {});

  // The camera pose actually reached when commanded to world_from_cam.
  Rigid3 Reach(const Rigid3& commanded_world_from_cam) const;
  // The error applied at a target camera position: reached = commanded translated by
  // TranslationError(p) and rotated (in the camera frame) by RotationError(p).
  Eigen::Vector3d TranslationError(const Eigen::Vector3d& target_in_world) const;
  Eigen::Vector3d RotationError(const Eigen::Vector3d& target_in_world) const;  // rotation vector, rad

  const PositionerErrorOptions& options() const { return options_; }

 private:
  // One smooth scalar field in [-1, 1]: a normalised sum of cosines.
  struct Field {
    static constexpr int kTerms = 4;
    Eigen::Vector3d frequency[kTerms];
    double phase[kTerms];
    double weight[kTerms];
    double Evaluate(const Eigen::Vector3d& p) const;
  };
  PositionerErrorOptions options_;
  Field size_, azimuth_, elevation_, rotation_size_, rotation_axis_[3];
  double base_azimuth_ = 0, base_elevation_ = 0;
};

// The paper's orientation error C_m: the cosine distance between the (roll, pitch, yaw)
// vectors of two poses, in degrees (xyz Euler angles of world_from_cam), with b's angles
// unwrapped to the branch nearest a's.
double PaperOrientationCosineDistance(const Rigid3& a_world_from_cam, const Rigid3& b_world_from_cam);

}  // namespace cadinspect
