#include "cadinspect/sim/sim_positioner.h"

#include <cmath>
#include <numbers>

#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void PositionerErrorOptions::Check() const {
  if (!(min_translation_error_mm >= 0 && max_translation_error_mm >= min_translation_error_mm))
    throw InputError("<options>", "translation_error_mm", "expected 0 <= min <= max");
  if (!(correlation_length_mm > 0)) throw InputError("<options>", "correlation_length_mm", "expected > 0");
  if (!(min_rotation_error_deg >= 0 && max_rotation_error_deg >= min_rotation_error_deg && max_rotation_error_deg < 30))
    throw InputError("<options>", "rotation_error_deg", "expected 0 <= min <= max < 30");
}

double SimPositioner::Field::Evaluate(const Eigen::Vector3d& p) const {
  double sum = 0;
  for (int k = 0; k < kTerms; ++k) sum += weight[k] * std::cos(frequency[k].dot(p) + phase[k]);
  return sum;  // weights sum to 1: in [-1, 1]
}

SimPositioner::SimPositioner(const PositionerErrorOptions& options) : options_(options) {
  options_.Check();
  Random random(options.seed);
  auto make_field = [&](Field* field) {
    double total = 0;
    for (int k = 0; k < Field::kTerms; ++k) {
      // Wavelengths from the correlation length up to 3x it, random directions.
      const double wavelength = options_.correlation_length_mm * random.Uniform(1.0, 3.0);
      Eigen::Vector3d direction(random.Normal(), random.Normal(), random.Normal());
      direction.normalize();
      field->frequency[k] = direction * (2 * std::numbers::pi / wavelength);
      field->phase[k] = random.Uniform(0, 2 * std::numbers::pi);
      field->weight[k] = random.Uniform(0.5, 1.0);
      total += field->weight[k];
    }
    for (double& w : field->weight) w /= total;
  };
  make_field(&size_);
  make_field(&azimuth_);
  make_field(&elevation_);
  make_field(&rotation_size_);
  for (auto& axis : rotation_axis_) make_field(&axis);
  base_azimuth_ = random.Uniform(0, 2 * std::numbers::pi);
  base_elevation_ = random.Uniform(-0.5, 0.5);
}

Eigen::Vector3d SimPositioner::TranslationError(const Eigen::Vector3d& p) const {
  const double s = 0.5 + 0.5 * size_.Evaluate(p);
  const double magnitude = options_.min_translation_error_mm +
                           (options_.max_translation_error_mm - options_.min_translation_error_mm) * s;
  // The direction turns slowly over the workspace (a systematic calibration error).
  const double azimuth = base_azimuth_ + 0.5 * azimuth_.Evaluate(p);
  const double elevation = base_elevation_ + 0.3 * elevation_.Evaluate(p);
  return magnitude * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                     std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
}

Eigen::Vector3d SimPositioner::RotationError(const Eigen::Vector3d& p) const {
  Eigen::Vector3d axis(1.0 + rotation_axis_[0].Evaluate(p), rotation_axis_[1].Evaluate(p),
                       rotation_axis_[2].Evaluate(p));
  axis.normalize();
  const double s = 0.5 + 0.5 * rotation_size_.Evaluate(p);
  const double degrees = options_.min_rotation_error_deg +
                         (options_.max_rotation_error_deg - options_.min_rotation_error_deg) * s;
  return axis * degrees * std::numbers::pi / 180.0;
}

Rigid3 SimPositioner::Reach(const Rigid3& commanded) const {
  const Eigen::Vector3d target = commanded.translation();
  const Eigen::Vector3d rotation_vector = RotationError(target);
  const double angle = rotation_vector.norm();
  Rigid3 turn;
  if (angle > 0) turn = Rigid3::AxisAngle(rotation_vector / angle, angle);
  // world_from_reached = translate(error) * commanded * turn (the turn in the camera frame).
  return Rigid3::Translation(TranslationError(target)) * commanded * turn;
}

double PaperOrientationCosineDistance(const Rigid3& a, const Rigid3& b) {
  auto euler = [](const Rigid3& pose) -> Eigen::Vector3d {  // a value: not an Eigen expression of temporaries
    // Roll-pitch-yaw (x, y, z) in degrees: R = Rz(yaw) Ry(pitch) Rx(roll).
    const Eigen::Matrix3d& r = pose.rotation();
    const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
    const double roll = std::atan2(r(2, 1), r(2, 2));
    const double yaw = std::atan2(r(1, 0), r(0, 0));
    return Eigen::Vector3d(roll, pitch, yaw) * 180.0 / std::numbers::pi;
  };
  const Eigen::Vector3d ea = euler(a);
  Eigen::Vector3d eb = euler(b);
  // Angles near +-180 deg wrap: take b's angles on the branch nearest a's, so that a small
  // rotation gives a small distance (the paper's raw formula jumps there).
  for (int i = 0; i < 3; ++i) eb(i) = ea(i) + std::remainder(eb(i) - ea(i), 360.0);
  const double na = ea.norm(), nb = eb.norm();
  if (na == 0 || nb == 0) return na == nb ? 0.0 : 1.0;
  return 1.0 - ea.dot(eb) / (na * nb);
}

}  // namespace cadinspect
