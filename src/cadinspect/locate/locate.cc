#include "cadinspect/locate/locate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "cadinspect/render/renderer.h"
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

// The 6-DoF stage's camera for an object at world_from_object whose CAD fills `box` (object
// frame). It looks at the box's centre from above, tilted by tilt_deg from the vertical
// towards the horizontal part of the object's z axis (a fallen part's top, which carries
// its details; a flat side seen straight down has few features away from its outline),
// its image x axis horizontal. Straight down (tilt 0, or an object z axis that is
// vertical) the image x axis lies along the object's longest horizontal side. The
// distance to the centre is distance_mm, or when 0 the smallest that keeps the box's
// corners inside the image less `margin` (a fraction of its size) on each side.
Rigid3 SixDofCamera(const Eigen::AlignedBox3d& box, const Rigid3& world_from_object, const Camera& camera,
                    double tilt_deg, double margin, double distance_mm) {
  const Eigen::Vector3d centre = world_from_object * box.center();
  Eigen::Vector3d top = world_from_object.rotation().col(2);
  top.z() = 0;
  Eigen::Matrix3d cam_from_world_rotation;
  Eigen::Vector3d to_camera = Eigen::Vector3d::UnitZ();  // from the centre, unit
  if (tilt_deg > 0 && top.norm() > 1e-3) {
    top.normalize();
    to_camera = std::cos(tilt_deg * kDeg) * Eigen::Vector3d::UnitZ() + std::sin(tilt_deg * kDeg) * top;
    cam_from_world_rotation = Rigid3::LookAt(centre + to_camera, centre, Eigen::Vector3d::UnitZ()).rotation();
  } else {
    const Eigen::Vector3d extent = box.sizes();
    double best = -1, yaw = 0;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d axis = world_from_object.rotation().col(i);
      const double horizontal = axis.head<2>().norm();
      if (horizontal > 1e-6 && horizontal * extent[i] > best + 1e-9) {
        best = horizontal * extent[i];
        yaw = std::atan2(axis.y(), axis.x());
      }
    }
    cam_from_world_rotation = DownwardCameraFromTable(0, 0, 1, yaw).rotation();
  }
  double distance = distance_mm;
  if (!(distance > 0)) {
    const double half_width = 0.5 * camera.width() * (1 - 2 * margin);
    const double half_height = 0.5 * camera.height() * (1 - 2 * margin);
    distance = 0;
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d q = cam_from_world_rotation *
                                (world_from_object * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner)) - centre);
      // The corner is at depth q.z() + distance in the camera frame.
      distance = std::max({distance, camera.fx() * std::abs(q.x()) / half_width - q.z(),
                           camera.fy() * std::abs(q.y()) / half_height - q.z(), 10 - q.z()});
    }
  }
  return Rigid3(cam_from_world_rotation, -(cam_from_world_rotation * (centre + distance * to_camera)));
}
// The grey (0..1) around the CAD's outline in a capture: the median of the pixels between
// inner_px and outer_px from the silhouette of the CAD rendered at cam_from_object (the
// table next to the part, what the render's background should be for the features on
// the outline to match). Negative when no such pixel is in the image.
double GreyAroundOutline(const cv::Mat& image, const Camera& camera, const Raycaster& raycaster,
                         const Rigid3& cam_from_object, int inner_px, int outer_px) {
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_object, RenderOptions::DepthOnly());
  const cv::Mat silhouette = buffers.depth > 0;
  const auto dilated = [&](int radius) {
    cv::Mat out;
    cv::dilate(silhouette, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
    return out;
  };
  const cv::Mat ring = dilated(outer_px) & ~dilated(inner_px);
  cv::Mat grey8;
  if (image.depth() == CV_8U) grey8 = image;
  else image.convertTo(grey8, CV_8U, 255.0);
  long long histogram[256] = {};
  long long count = 0;
  for (int y = 0; y < grey8.rows; ++y) {
    const std::uint8_t* g = grey8.ptr<std::uint8_t>(y);
    const std::uint8_t* m = ring.ptr<std::uint8_t>(y);
    for (int x = 0; x < grey8.cols; ++x)
      if (m[x]) ++histogram[g[x]], ++count;
  }
  if (count == 0) return -1;
  long long seen = 0;
  for (int v = 0; v < 256; ++v)
    if ((seen += histogram[v]) * 2 >= count) return v / 255.0;
  return -1;
}
}  // namespace

void LocateOptions::Check() const {
  detection.Check();
  top_view.Check();
  if (max_moves < 1) throw InputError("<options>", "max_moves", "expected >= 1");
  if (!(tolerance_mm > 0 && tolerance_deg > 0)) throw InputError("<options>", "tolerance_mm", "expected > 0");
  if (!(upright_within_deg >= 0 && upright_within_deg < 90))
    throw InputError("<options>", "upright_within_deg", "expected 0..90 degrees");
  if (!(six_dof_tilt_deg >= 0 && six_dof_tilt_deg <= 80))
    throw InputError("<options>", "six_dof_tilt_deg", "expected 0..80 degrees");
  if (!(six_dof_margin >= 0 && six_dof_margin < 0.5)) throw InputError("<options>", "six_dof_margin", "expected 0..0.5");
  if (!(six_dof_distance_mm >= 0 && std::isfinite(six_dof_distance_mm)))
    throw InputError("<options>", "six_dof_distance_mm", "expected >= 0 (0: automatic)");
  pnp.Check();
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
    // The 6-DoF stage's CAD: the same part alone, its frame the PnP's "world".
    raycasters_.push_back(std::make_shared<const Raycaster>(alone));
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
      if (!options_.six_dof)
        o.message = "not upright: the rough pose is kept (the 2D stage sees the top of upright parts)";
      else
        LocateSixDof(rough, capture, &o);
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

void PartLocator::LocateSixDof(const DetectedObject& rough, const EyeInHandCapture& capture, LocatedObject* o) const {
  o->six_dof = true;
  const std::size_t model = static_cast<std::size_t>(rough.model);
  const Raycaster& raycaster = *raycasters_[model];
  const Eigen::AlignedBox3d& box = raycaster.world_bounds();  // the object frame
  // One move: the camera above `estimate`, a capture, the model-based PnP from there.
  ModelPnpResult r, last_ok;  // the last PnP, and the last that succeeded
  const auto pnp_from = [&](const Rigid3& estimate, Rigid3* next) {
    const Rigid3 cam_from_world =
        SixDofCamera(box, estimate, eye_camera_, options_.six_dof_tilt_deg, options_.six_dof_margin, options_.six_dof_distance_mm);
    const cv::Mat image = capture(cam_from_world);
    ++o->moves;
    // The PnP's world is the object frame: the planned cam_from_object from the estimate.
    const Rigid3 planned = cam_from_world * estimate;
    ModelPnpOptions pnp = options_.pnp;
    if (options_.six_dof_measure_background && image.channels() == 1) {
      const double grey = GreyAroundOutline(image, eye_camera_, raycaster, planned, 10, 40);
      if (grey >= 0) pnp.shading.background = grey;
    }
    r = EstimatePoseModelPnp(image, eye_camera_, planned, raycaster, pnp);
    if (!r.success) return false;
    // The arm reached cam_from_world; the estimate is cam_from_object.
    *next = cam_from_world.Inverse() * r.cam_from_world;
    last_ok = r;
    return true;
  };
  // The first move starts at the rough pose; when that fails, at the rough pose turned
  // half a turn about each object axis through the box's centre (the depth camera can
  // take a fallen part for itself turned over: the same box, its small details on the
  // other side), while captures are left.
  std::vector<std::pair<Rigid3, std::string>> starts = {{rough.world_from_object, ""}};
  if (options_.six_dof_half_turns) {
    const Eigen::Vector3d centre = box.center();
    const char* names[] = {"x", "y", "z"};
    for (int axis = 0; axis < 3; ++axis)
      starts.emplace_back(rough.world_from_object * Rigid3::Translation(centre) *
                              Rigid3::AxisAngle(Eigen::Vector3d::Unit(axis), std::numbers::pi) *
                              Rigid3::Translation(-centre),
                          std::string(" (from the rough pose turned half a turn about its ") + names[axis] + " axis)");
  }
  Rigid3 estimate = rough.world_from_object;
  std::string first_failure, start_note;
  bool started = false;
  for (const auto& [start, note] : starts) {
    if (o->moves >= options_.max_moves) break;
    Rigid3 next;
    if (pnp_from(start, &next)) {
      o->last_correction_mm = (next.translation() - start.translation()).norm();
      o->last_correction_deg = next.RotationAngleTo(start) / kDeg;
      estimate = next;
      start_note = note;
      started = true;
      break;
    }
    if (first_failure.empty()) first_failure = ToString(r.stop) + ": " + r.message;
  }
  const bool failed = !started;
  if (failed) {
    o->message = "6-DoF (model PnP) failed at move 1: " + first_failure;
    if (o->moves > 1) o->message += "; from the rough pose's half turns too (" + std::to_string(o->moves) + " captures)";
  }
  // Further moves above the new estimate until the correction is below the tolerances.
  o->converged = started && o->last_correction_mm < options_.tolerance_mm && o->last_correction_deg < options_.tolerance_deg;
  std::string late_failure;
  while (started && !o->converged && o->moves < options_.max_moves) {
    Rigid3 next;
    if (!pnp_from(estimate, &next)) {
      // The estimate of the move before is kept (a later capture's failure does not undo it).
      late_failure = "; move " + std::to_string(o->moves) + " failed (" + ToString(r.stop) + ": " + r.message + ")";
      break;
    }
    o->last_correction_mm = (next.translation() - estimate.translation()).norm();
    o->last_correction_deg = next.RotationAngleTo(estimate) / kDeg;
    estimate = next;
    o->converged = o->last_correction_mm < options_.tolerance_mm && o->last_correction_deg < options_.tolerance_deg;
  }
  if (failed) return;  // the rough pose is kept
  o->refined = true;  // the last estimate, converged or not (it is better than the rough one)
  o->world_from_object = estimate;
  char text[320];
  std::snprintf(text, sizeof text,
                "6-DoF (model PnP): %d moves%s; last correction %.3f mm, %.3f deg; last PnP %s, %d inliers of %d "
                "matches, %.2f px",
                o->moves, o->converged ? "" : " (not converged)", o->last_correction_mm, o->last_correction_deg,
                ToString(last_ok.stop).c_str(), last_ok.inliers, last_ok.matches, last_ok.rms_reprojection_px);
  o->message = text + start_note + late_failure;
}

}  // namespace cadinspect
