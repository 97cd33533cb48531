#include "cadinspect/plan/candidates.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::vector<double> Steps(double min, double max, double step, bool full_circle) {
  std::vector<double> values;
  const double end = full_circle ? max - 1e-9 : max + 1e-9;
  for (int i = 0;; ++i) {
    const double v = min + i * step;
    if (v > end) break;
    values.push_back(v);
  }
  return values;
}

}  // namespace

void CandidateOptions::Check() const {
  if (!(radius_mm >= 0)) throw InputError("<options>", "radius_mm", "expected >= 0 (0: automatic)");
  if (!(fill > 0 && fill <= 1)) throw InputError("<options>", "fill", "expected 0 < fill <= 1");
  if (!(min_clearance_mm >= 0)) throw InputError("<options>", "min_clearance_mm", "expected >= 0");
  if (!(longitude_step_deg > 0 && longitude_max_deg >= longitude_min_deg && longitude_max_deg - longitude_min_deg <= 360))
    throw InputError("<options>", "longitude", "expected min <= max, max - min <= 360 and step > 0");
  if (!(colatitude_step_deg > 0 && colatitude_min_deg >= 0 && colatitude_max_deg <= 180 &&
        colatitude_max_deg >= colatitude_min_deg))
    throw InputError("<options>", "colatitude", "expected 0 <= min <= max <= 180 and step > 0");
  if (!(up_in_world.norm() > 0.5)) throw InputError("<options>", "up", "expected a non-zero direction");
  const double count = std::floor((longitude_max_deg - longitude_min_deg) / longitude_step_deg + 1) *
                       std::floor((colatitude_max_deg - colatitude_min_deg) / colatitude_step_deg + 1);
  if (count > 1e6) throw InputError("<options>", "longitude/colatitude steps", "expected at most a million candidates");
}

Eigen::Vector3d ElementCentre(const Assembly& assembly, int element) {
  const Part& part = assembly.parts.at(static_cast<std::size_t>(element));
  return part.world_from_part * part.mesh->bounding_box().center();
}

double CandidateRadius(const Assembly& assembly, int element, const Camera& camera, const CandidateOptions& options) {
  if (options.radius_mm > 0) return options.radius_mm;
  const Part& part = assembly.parts.at(static_cast<std::size_t>(element));
  const double radius = std::max(1.0, 0.5 * part.mesh->bounding_box().diagonal().norm());
  double distance = radius + options.min_clearance_mm;
  if (camera.model() == CameraModel::kPinhole) {
    const double half = std::atan(0.5 * options.fill * std::min(camera.width() / camera.fx(), camera.height() / camera.fy()));
    distance = std::max(distance, radius / std::sin(half));
  }
  return distance;
}

bool IsInsideGeometry(const Raycaster& raycaster, const Eigen::Vector3d& point_in_world, int* part) {
  std::vector<Ray3> rays;
  for (int axis = 0; axis < 3; ++axis)
    for (int sign : {1, -1}) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[axis] = sign;
      // A slight tilt so that rays do not run along axis-aligned faces and edges.
      d += Eigen::Vector3d(0.0123, 0.0217, 0.0311);
      rays.push_back({point_in_world, d.normalized()});
    }
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  int inside = 0, last = -1;
  for (std::size_t i = 0; i < rays.size(); ++i)
    if (hits[i].hit() && hits[i].normal_in_world.cast<double>().dot(rays[i].direction) > 0) {
      ++inside;
      last = hits[i].part;
    }
  if (part) *part = last;
  return inside >= 4;
}

std::vector<Candidate> MakeCandidates(const Assembly& assembly, const Raycaster& raycaster, int element,
                                      const Camera& camera, const CandidateOptions& options) {
  options.Check();
  CADINSPECT_CHECK(element >= 0 && element < static_cast<int>(assembly.parts.size())) << "element " << element;
  const Eigen::Vector3d centre = ElementCentre(assembly, element);
  const double rho = CandidateRadius(assembly, element, camera, options);
  // An orthonormal frame (east, north, up) of the sphere.
  const Eigen::Vector3d up = options.up_in_world.normalized();
  const Eigen::Vector3d seed = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d east = (seed - seed.dot(up) * up).normalized();
  const Eigen::Vector3d north = up.cross(east);
  const bool full_circle = options.longitude_max_deg - options.longitude_min_deg >= 360 - 1e-9;
  const std::vector<double> longitudes =
      Steps(options.longitude_min_deg, options.longitude_max_deg, options.longitude_step_deg, full_circle);
  const std::vector<double> colatitudes =
      Steps(options.colatitude_min_deg, options.colatitude_max_deg, options.colatitude_step_deg, false);
  std::vector<Candidate> out;
  for (double colatitude : colatitudes) {
    const bool pole = colatitude < 1e-9 || colatitude > 180 - 1e-9;
    for (double longitude : longitudes) {
      Candidate c;
      c.element = element;
      c.longitude_deg = longitude;
      c.colatitude_deg = colatitude;
      const double t = colatitude * kDeg, p = longitude * kDeg;
      const Eigen::Vector3d direction =
          std::sin(t) * (std::cos(p) * east + std::sin(p) * north) + std::cos(t) * up;
      c.eye_in_world = centre + rho * direction;
      // At the pole the image's up is the longitude's direction, elsewhere the sphere's up.
      const Eigen::Vector3d image_up = pole ? Eigen::Vector3d(std::cos(p) * east + std::sin(p) * north) : up;
      c.cam_from_world = Rigid3::LookAt(c.eye_in_world, centre, image_up);
      out.push_back(c);
      if (pole) break;  // one candidate at a pole
    }
  }
  // Accessibility: rays from every eye toward the centre, and the inside test.
  std::vector<Ray3> sight(out.size());
  for (std::size_t i = 0; i < out.size(); ++i) sight[i] = {out[i].eye_in_world, centre - out[i].eye_in_world};
  const std::vector<RayHit> hits = raycaster.Cast(sight);
  for (std::size_t i = 0; i < out.size(); ++i) {
    Candidate& c = out[i];
    int inside_part = -1;
    if (IsInsideGeometry(raycaster, c.eye_in_world, &inside_part)) {
      c.blocked_by = "inside " + assembly.parts[static_cast<std::size_t>(inside_part)].name;
      continue;
    }
    const RayHit& hit = hits[i];
    // Blocked when another part is hit before the element's centre is reached.
    if (hit.hit() && hit.part != element && hit.distance < rho) {
      c.blocked_by = "line of sight cut by " + assembly.parts[static_cast<std::size_t>(hit.part)].name;
      continue;
    }
    c.accessible = true;
  }
  return out;
}

}  // namespace cadinspect
