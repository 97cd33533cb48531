#include "cadinspect/locate/locate.h"

#include <cmath>
#include <numbers>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

double WrapAngle(double a) {
  while (a > std::numbers::pi) a -= 2 * std::numbers::pi;
  while (a <= -std::numbers::pi) a += 2 * std::numbers::pi;
  return a;
}
}  // namespace

void LocateOptions::Check() const {
  detection.Check();
  top_view.Check();
  if (max_moves < 1) throw InputError("<options>", "max_moves", "expected >= 1");
  if (!(tolerance_mm > 0 && tolerance_deg > 0)) throw InputError("<options>", "tolerance_mm", "expected > 0");
  if (!(upright_within_deg >= 0 && upright_within_deg < 90))
    throw InputError("<options>", "upright_within_deg", "expected 0..90 degrees");
}

PartLocator::PartLocator(std::vector<LocateModel> models, const Camera& eye_camera, const LocateOptions& options,
                         const ModelDatabase* database)
    : models_(std::move(models)), eye_camera_(eye_camera), options_(options) {
  options_.Check();
  for (const LocateModel& m : models_) {
    CADINSPECT_CHECK(m.mesh) << "model without a mesh";
    meshes_.push_back({m.name, m.mesh});
  }
  database_ = database ? *database : BuildModelDatabase(meshes_);
  for (const LocateModel& m : models_) {
    Assembly alone;
    alone.name = m.name;
    Part part;
    part.name = m.name;
    part.mesh = m.mesh;
    part.mesh_source = "<" + m.name + ">";
    part.material = m.material;
    alone.AddPart(part);
    references_.push_back(RenderTopViewReference(alone, eye_camera_, options_.reference));
  }
}

LocateResult PartLocator::Locate(const PointCloud& scene, const Eigen::Vector3d& depth_camera, const EyeInHandCapture& capture) const {
  LocateResult out;
  out.detection = DetectParts(scene, database_, meshes_, depth_camera, options_.detection);
  for (const DetectedObject& rough : out.detection.objects) {
    LocatedObject o;
    o.rough = rough;
    o.world_from_object = rough.world_from_object;
    if (!rough.recognised) {
      o.message = "not recognised by the 3D stage";
      out.objects.push_back(o);
      continue;
    }
    const Eigen::Vector3d z = rough.world_from_object.rotation().col(2);
    if (std::acos(std::clamp(z.dot(out.detection.table.normal), -1.0, 1.0)) > options_.upright_within_deg * kDeg) {
      o.message = "not upright: the rough pose is kept (the 2D stage sees the top of upright parts)";
      out.objects.push_back(o);
      continue;
    }
    // Position and angle on the table from the rough pose.
    double x = rough.world_from_object.translation().x(), y = rough.world_from_object.translation().y();
    const Eigen::Vector3d x_axis = rough.world_from_object.rotation().col(0);
    double angle = std::atan2(x_axis.y(), x_axis.x());
    const TopViewReference& reference = references_[static_cast<std::size_t>(rough.model)];
    for (int move = 0; move < options_.max_moves; ++move) {
      // Straight above the estimate, the image turned with it (the reference's orientation).
      const Rigid3 cam_from_world = DownwardCameraFromTable(x, y, reference.camera_height_mm, angle);
      const cv::Mat image = capture(cam_from_world);
      ++o.moves;
      const TopViewResult r = EstimateTopView(image, eye_camera_, cam_from_world, reference, options_.top_view);
      if (!r.success) {
        o.message = "2D stage failed at move " + std::to_string(o.moves) + ": " + r.message;
        break;
      }
      o.last_correction_mm = std::hypot(r.x_mm - x, r.y_mm - y);
      o.last_correction_deg = std::abs(WrapAngle(r.angle_rad - angle)) / kDeg;
      x = r.x_mm;
      y = r.y_mm;
      angle = r.angle_rad;
      if (o.last_correction_mm < options_.tolerance_mm && o.last_correction_deg < options_.tolerance_deg) {
        o.refined = true;
        break;
      }
    }
    o.converged = o.refined;
    if (o.refined || (o.moves == options_.max_moves && o.message.empty())) {
      o.refined = true;  // the last 2D estimate, converged or not (it is better than the rough one)
      o.world_from_object = Rigid3(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(x, y, 0));
      char text[160];
      std::snprintf(text, sizeof text, "%d moves%s; last correction %.3f mm, %.3f deg", o.moves,
                    o.converged ? "" : " (not converged)", o.last_correction_mm, o.last_correction_deg);
      o.message = text;
    }
    out.objects.push_back(o);
  }
  return out;
}

}  // namespace cadinspect
