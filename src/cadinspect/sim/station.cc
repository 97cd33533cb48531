#include "cadinspect/sim/station.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "cadinspect/sim/random.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void StationOptions::Check() const {
  camera.Check();
  positioner.Check();
  if (!(tracking_error_px >= 0 && tracking_error_px < 100))
    throw InputError("<options>", "tracking_error_px", "expected 0 <= error < 100 px");
}

double ReprojectionErrorPx(const Assembly& assembly, const Camera& camera, const Rigid3& a,
                           const Rigid3& b, std::size_t max_points) {
  std::size_t total = 0;
  for (const Part& part : assembly.parts) total += part.mesh->vertex_count();
  const std::size_t stride = std::max<std::size_t>(1, total / std::max<std::size_t>(1, max_points));
  double sum = 0;
  std::size_t count = 0, index = 0;
  for (const Part& part : assembly.parts) {
    const Rigid3 a_from_part = a * part.world_from_part, b_from_part = b * part.world_from_part;
    for (const auto& v : part.mesh->vertices()) {
      if (index++ % stride != 0) continue;
      Eigen::Vector2d pa, pb;
      const Eigen::Vector3d p = v.cast<double>();
      if (!camera.Project(a_from_part * p, &pa) || !camera.Project(b_from_part * p, &pb)) continue;
      sum += (pa - pb).squaredNorm();
      ++count;
    }
  }
  return count ? std::sqrt(sum / static_cast<double>(count)) : 0.0;
}

Rigid3 PerturbToReprojectionError(const Assembly& assembly, const Camera& camera, const Rigid3& exact,
                                  double error_px, std::uint64_t random_seed) {
  if (error_px <= 0) return exact;
  Random random(random_seed);
  Rigid3::Vector6 direction;
  // Translation in mm and rotation in rad on comparable image scales: 1 mrad ~ 1 mm at 1 m.
  for (int i = 0; i < 3; ++i) direction(i) = random.Normal();
  for (int i = 3; i < 6; ++i) direction(i) = 1e-3 * random.Normal();
  direction.normalize();
  // The error grows about linearly with the step: scale, then correct by secant steps.
  double step = 1e-3;
  for (int iteration = 0; iteration < 30; ++iteration) {
    const double error = ReprojectionErrorPx(assembly, camera, Rigid3::Exp(step * direction) * exact, exact);
    if (error <= 0) {
      step *= 10;
      continue;
    }
    if (std::abs(error - error_px) < 1e-3 * error_px) break;
    step *= error_px / error;
  }
  return Rigid3::Exp(step * direction) * exact;
}

SimulatedViews SimulateViews(const Assembly& nominal, const TrueScene& scene, const ViewSet& planned,
                             const StationOptions& options) {
  options.Check();
  SimulatedViews out;
  out.views = planned;
  out.truth = scene.PartsTruth(nominal);
  const SimPositioner positioner(options.positioner);
  std::map<std::string, std::unique_ptr<SimCamera>> cameras;
  for (const auto& [name, camera] : planned.cameras)
    cameras[name] = std::make_unique<SimCamera>(scene, camera, options.camera);
  for (std::size_t i = 0; i < planned.views.size(); ++i) {
    View& view = out.views.views[i];
    const Camera& camera = planned.CameraOf(view);
    Rigid3 exact = view.cam_from_world;
    if (options.pose_source != PoseSource::kTracking) exact = positioner.Reach(view.cam_from_world.Inverse()).Inverse();
    if (options.pose_source == PoseSource::kRobot) {
      // believed = commanded: view.cam_from_world stays.
    } else {
      view.cam_from_world = PerturbToReprojectionError(
          nominal, camera, exact, options.tracking_error_px, Random::Mix(options.seed + 1000 * i + 17));
    }
    out.truth.cam_from_world[view.id] = exact;
    out.truth.reprojection_error_px[view.id] =
        std::round(ReprojectionErrorPx(nominal, camera, view.cam_from_world, exact) * 1e4) / 1e4;
    out.images.push_back(cameras.at(view.camera)->Capture(exact, i));
  }
  out.truth.extra["pose_source"] = options.pose_source == PoseSource::kRobot          ? "robot"
                                   : options.pose_source == PoseSource::kRobotTracked ? "robot, tracked"
                                                                                      : "tracking";
  return out;
}

Camera DefaultInspectionCamera() { return Camera::Pinhole(1280, 960, 1800, 1800, 639.5, 479.5); }

double ViewingDistance(const Assembly& assembly, const Camera& camera, double fill) {
  const double radius = 0.5 * assembly.WorldBoundingBox().diagonal().norm();
  if (camera.model() == CameraModel::kTelecentric) return 3 * radius + 100;
  const double half_angle = std::atan(0.5 * fill * std::min(camera.width() / camera.fx(), camera.height() / camera.fy()));
  return radius / std::sin(half_angle);
}

ViewSet MakeOrbitViews(const Assembly& assembly, const Camera& camera, const OrbitOptions& options) {
  CADINSPECT_CHECK(options.count >= 1 && options.fill > 0 && options.fill <= 1);
  ViewSet set;
  set.cameras["inspection"] = camera;
  const Eigen::Vector3d centre = assembly.WorldBoundingBox().center();
  const double distance = ViewingDistance(assembly, camera, options.fill);
  const double elevation = options.elevation_deg * std::numbers::pi / 180;
  for (int i = 0; i < options.count; ++i) {
    const double azimuth = (options.azimuth_offset_deg + 360.0 * i / options.count) * std::numbers::pi / 180;
    const Eigen::Vector3d eye = centre + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                                    std::cos(elevation) * std::sin(azimuth),
                                                                    std::sin(elevation));
    char id[16];
    std::snprintf(id, sizeof id, "v%02d", i);
    View view;
    view.id = id;
    view.camera = "inspection";
    view.image = std::string("images/") + id + ".png";
    view.cam_from_world = Rigid3::LookAt(eye, centre, Eigen::Vector3d::UnitZ());
    set.views.push_back(view);
  }
  return set;
}

}  // namespace cadinspect
