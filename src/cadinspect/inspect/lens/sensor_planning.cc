#include "cadinspect/inspect/lens/sensor_planning.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr char kSensor[] = "<sensor>";
constexpr char kConstraints[] = "<constraints>";
constexpr char kModel[] = "<lens planning>";

bool Finite(double value) { return std::isfinite(value); }

// The 3x4 projection of eq. 3: [K | 0] * cam_from_lens. The paper writes a 4x4
// "homogeneous transform" whose fourth row (a_41 .. a_44) gives the homogeneous
// divisor cP_4; for a pinhole camera that divisor is the camera-frame depth z, which
// is the third row of K * [R | t] (K's last row is (0 0 1)). So eq. 1-2 read here
// x = row0 . [P; 1] / row2 . [P; 1], y = row1 . [P; 1] / row2 . [P; 1]: the paper's a_4j
// is our row 2, and the depth row a_3j, which only matters for a z-buffer, is left out.
Eigen::Matrix<double, 3, 4> ProjectionEq3(const Camera& camera, const Rigid3& cam_from_lens) {
  Eigen::Matrix<double, 3, 4> intrinsic = Eigen::Matrix<double, 3, 4>::Zero();
  intrinsic(0, 0) = camera.fx();
  intrinsic(0, 2) = camera.cx();
  intrinsic(1, 1) = camera.fy();
  intrinsic(1, 2) = camera.cy();
  intrinsic(2, 2) = 1.0;
  return intrinsic * cam_from_lens.matrix();
}

// Eq. 1-2 with a prepared matrix; false when the point is not in front of the camera
// (the same 1e-9 mm as Camera::Project, so both agree on what is "behind").
bool ProjectWith(const Eigen::Matrix<double, 3, 4>& p, const Eigen::Vector3d& point,
                 Eigen::Vector2d* pixel) {
  const Eigen::Vector4d homogeneous(point.x(), point.y(), point.z(), 1.0);
  const Eigen::Vector3d c = p * homogeneous;
  if (c.z() <= 1e-9) return false;
  *pixel = {c.x() / c.z(), c.y() / c.z()};
  return true;
}

// What the cheap (ray-free) part of the constraints needs for one view.
struct ViewFrame {
  Eigen::Vector3d centre_in_lens;
  Eigen::Matrix<double, 3, 4> projection;
};

ViewFrame MakeFrame(const Camera& camera, const ViewPose& view) {
  return {view.cam_from_lens.Inverse().translation(), ProjectionEq3(camera, view.cam_from_lens)};
}

// The occlusion ray of element e: from the camera centre towards its centre, with the
// distance before which a hit occludes it. RayQuery has one t_max per call, and every
// element needs its own, so the rays are cast for their first hit (Raycaster::Cast,
// one batch) and the hit distance is compared here; with t_min = 0 "the first hit is
// at or before t_max" is exactly "something is hit in [0, t_max]", what Occluded
// would answer. Check() uses the same ray and comparison, so one element checked alone
// and a batch agree bit for bit (every ray is traced by itself, rtcIntersect1).
struct OcclusionRay {
  Ray3 ray;
  float t_max = 0;
  bool needed = false;  // false: the element is within epsilon of the camera, nothing can hide it
};

OcclusionRay MakeOcclusionRay(const Eigen::Vector3d& centre_in_lens,
                              const Eigen::Vector3d& element_centre, double epsilon) {
  OcclusionRay out;
  const Eigen::Vector3d d = element_centre - centre_in_lens;
  const double distance = d.norm();
  const double t_max = distance - epsilon;
  if (!(t_max > 0)) return out;
  out.ray = {centre_in_lens, d / distance};
  out.t_max = static_cast<float>(t_max);
  out.needed = true;
  return out;
}

bool Blocked(const RayHit& hit, float t_max) { return hit.hit() && hit.distance <= t_max; }

}  // namespace

std::string ToString(LensConstraint constraint) {
  switch (constraint) {
    case LensConstraint::kSatisfied:
      return "satisfied";
    case LensConstraint::kVisibility:
      return "visibility";
    case LensConstraint::kFieldOfView:
      return "field of view";
    case LensConstraint::kViewingAngle:
      return "viewing angle";
    case LensConstraint::kResolution:
      return "resolution";
  }
  return "unknown";
}

void LensSensor::Check() const {
  if (width < 2) throw InputError(kSensor, "width", "expected >= 2 pixels");
  if (height < 2) throw InputError(kSensor, "height", "expected >= 2 pixels");
  if (!(Finite(pixel_mm) && pixel_mm > 0)) throw InputError(kSensor, "pixel_mm", "expected > 0");
  if (!(Finite(focal_mm) && focal_mm > 0)) throw InputError(kSensor, "focal_mm", "expected > 0");
  if (!(Finite(min_distance_mm) && min_distance_mm > 0))
    throw InputError(kSensor, "min_distance_mm", "expected > 0");
  if (!(Finite(max_distance_mm) && max_distance_mm >= min_distance_mm))
    throw InputError(kSensor, "max_distance_mm", "expected >= min_distance_mm");
}

Camera LensSensor::MakeCamera() const {
  Check();
  const double f_px = focal_mm / pixel_mm;
  return Camera::Pinhole(width, height, f_px, f_px, 0.5 * (width - 1), 0.5 * (height - 1));
}

double LensSensor::ViewAreaMm2At(double depth_mm) const {
  const double mm_per_px = MmPerPxAt(depth_mm);
  return (width * mm_per_px) * (height * mm_per_px);
}

void ConstraintOptions::Check() const {
  if (!(Finite(max_view_angle_deg) && max_view_angle_deg > 0 && max_view_angle_deg < 90))
    throw InputError(kConstraints, "max_view_angle_deg", "expected 0 < angle < 90 degrees");
  if (!(Finite(fov_margin_px) && fov_margin_px >= 0))
    throw InputError(kConstraints, "fov_margin_px", "expected >= 0");
  if (!(Finite(visibility_epsilon_mm) && visibility_epsilon_mm >= 0))
    throw InputError(kConstraints, "visibility_epsilon_mm", "expected >= 0");
}

LensPlanningModel::LensPlanningModel(std::shared_ptr<const Mesh> lens_mesh,
                                     std::vector<LensElement> elements,
                                     std::vector<double> required_mm_per_px,
                                     const LensSensor& sensor, const ConstraintOptions& options)
    : mesh_(std::move(lens_mesh)),
      elements_(std::move(elements)),
      required_(std::move(required_mm_per_px)),
      sensor_(sensor),
      options_(options) {
  sensor_.Check();
  options_.Check();
  // The margin must leave some of the image: [m, w-1-m] would be empty otherwise.
  if (2 * options_.fov_margin_px >= std::min(sensor_.width, sensor_.height) - 1)
    throw InputError(kConstraints, "fov_margin_px", "expected less than half the image");
  if (mesh_ == nullptr || mesh_->empty())
    throw InputError(kModel, "lens_mesh", "expected a non-empty mesh");
  if (elements_.empty()) throw InputError(kModel, "elements", "expected at least one element");
  if (required_.size() != elements_.size())
    throw InputError(kModel, "required_mm_per_px", "expected one value per element");
  for (std::size_t e = 0; e < elements_.size(); ++e) {
    LensElement& element = elements_[e];
    const std::string key = "elements[" + std::to_string(e) + "]";
    if (!element.centre_in_lens.allFinite())
      throw InputError(kModel, key + ".centre_in_lens", "expected finite");
    const double n = element.normal_in_lens.norm();
    if (!(Finite(n) && n > 1e-9))
      throw InputError(kModel, key + ".normal_in_lens", "expected a non-zero normal");
    element.normal_in_lens /=
        n;  // unit by contract; normalising costs nothing and absorbs rounding
    if (!(Finite(element.area_mm2) && element.area_mm2 >= 0))
      throw InputError(kModel, key + ".area_mm2", "expected >= 0");
    if (!(Finite(required_[e]) && required_[e] > 0))
      throw InputError(kModel, "required_mm_per_px[" + std::to_string(e) + "]", "expected > 0");
    lens_area_mm2_ += element.area_mm2;
  }
  camera_ = sensor_.MakeCamera();
  Assembly scene;
  Part part;
  part.name = "lens";
  part.mesh = mesh_;
  scene.parts.push_back(part);
  raycaster_ = std::make_unique<Raycaster>(scene);
}

int LensPlanningModel::NearestElement(const Eigen::Vector3d& point_in_lens) const {
  int best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int e = 0; e < static_cast<int>(elements_.size()); ++e) {
    const double d2 = (elements_[e].centre_in_lens - point_in_lens).squaredNorm();
    if (d2 < best_d2) {  // strict: ties go to the lower index
      best_d2 = d2;
      best = e;
    }
  }
  return best;
}

ViewPose LensPlanningModel::Decode(const Viewpoint& viewpoint) const {
  ViewPose out;
  out.viewpoint = viewpoint;
  const Eigen::Vector3d centre(viewpoint.x, viewpoint.y, viewpoint.z);
  out.aim_element = NearestElement(centre);
  const LensElement& aim = elements_[out.aim_element];
  const Eigen::Vector3d to_aim = aim.centre_in_lens - centre;
  out.aim_distance_mm = to_aim.norm();
  // The optical axis: towards the aim; a camera sitting on the aim looks into the
  // surface along -normal, the only direction that still "looks inward".
  const Eigen::Vector3d z = out.aim_distance_mm > 1e-9
                                ? Eigen::Vector3d(to_aim / out.aim_distance_mm)
                                : Eigen::Vector3d(-aim.normal_in_lens);
  // theta_z = 0: image x along the lens x axis projected on the image plane. When the
  // axis is (nearly) along lens x the projection vanishes; lens y is then the
  // reference, which keeps the decoding continuous for any reachable direction.
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX() - z.x() * z;
  if (reference.norm() < 1e-3) reference = Eigen::Vector3d::UnitY() - z.y() * z;
  reference.normalize();
  // Rotating the camera about its own z by theta_z: x' = cos x + sin y with y = z x x
  // (OpenCV frame, right-handed: y down when x is right and z forward).
  const Eigen::Vector3d y0 = z.cross(reference);
  const Eigen::Vector3d x =
      std::cos(viewpoint.theta_z) * reference + std::sin(viewpoint.theta_z) * y0;
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d lens_from_cam_rotation;
  lens_from_cam_rotation.col(0) = x;
  lens_from_cam_rotation.col(1) = y;
  lens_from_cam_rotation.col(2) = z;
  out.cam_from_lens = Rigid3::FromNoisyRotation(lens_from_cam_rotation, centre).Inverse();
  return out;
}

bool LensPlanningModel::ProjectEq1(const ViewPose& view, const Eigen::Vector3d& point_in_lens,
                                   Eigen::Vector2d* pixel) const {
  return ProjectWith(ProjectionEq3(camera_, view.cam_from_lens), point_in_lens, pixel);
}

namespace {

// The constraints that need no ray, in the paper's order after visibility's facing
// test. Returns the first failed, kSatisfied when all hold (the ray is still to cast).
LensConstraint CheapChecks(const LensPlanningModel& model, const ViewFrame& frame,
                           const ViewPose& view, int e) {
  const LensElement& element = model.elements()[static_cast<std::size_t>(e)];
  const LensSensor& sensor = model.sensor();
  const ConstraintOptions& options = model.options();
  const Eigen::Vector3d sight = frame.centre_in_lens - element.centre_in_lens;  // element -> camera
  // Visibility, first half: a face turned away is hidden by the lens itself.
  if (!(element.normal_in_lens.dot(sight) > 0)) return LensConstraint::kVisibility;
  // Field of view (eq. 1-3).
  Eigen::Vector2d pixel;
  const double m = options.fov_margin_px;
  if (!ProjectWith(frame.projection, element.centre_in_lens, &pixel) || pixel.x() < m ||
      pixel.x() > sensor.width - 1 - m || pixel.y() < m || pixel.y() > sensor.height - 1 - m)
    return LensConstraint::kFieldOfView;
  // Viewing angle, compared through its cosine (the normal is unit).
  const double cos_angle = element.normal_in_lens.dot(sight) / sight.norm();
  if (cos_angle < std::cos(options.max_view_angle_deg * std::numbers::pi / 180.0))
    return LensConstraint::kViewingAngle;
  // Resolution (eq. 4, p = 1): h is the depth along the optical axis.
  const double h = (view.cam_from_lens * element.centre_in_lens).z();
  if (h < sensor.min_distance_mm || h > sensor.max_distance_mm ||
      sensor.MmPerPxAt(h) > model.required_mm_per_px()[static_cast<std::size_t>(e)])
    return LensConstraint::kResolution;
  return LensConstraint::kSatisfied;
}

}  // namespace

LensConstraint LensPlanningModel::Check(const ViewPose& view, int element) const {
  CADINSPECT_CHECK(element >= 0 && element < static_cast<int>(elements_.size()))
      << "element " << element;
  const ViewFrame frame = MakeFrame(camera_, view);
  const LensConstraint cheap = CheapChecks(*this, frame, view, element);
  // The facing test is visibility's; it fails before anything else.
  if (cheap == LensConstraint::kVisibility) return cheap;
  const OcclusionRay ray = MakeOcclusionRay(frame.centre_in_lens, elements_[element].centre_in_lens,
                                            options_.visibility_epsilon_mm);
  if (ray.needed) {
    const std::vector<RayHit> hit = raycaster_->Cast(std::span<const Ray3>(&ray.ray, 1));
    if (Blocked(hit[0], ray.t_max)) return LensConstraint::kVisibility;
  }
  return cheap;
}

std::vector<int> LensPlanningModel::Covered(const ViewPose& view) const {
  const ViewFrame frame = MakeFrame(camera_, view);
  // Cheap tests for every element first: most elements of a lens fall outside one
  // view's field of view, and only the survivors need a ray. The set is the same as
  // checking each element in the paper's order, since an element is covered only when
  // it passes all four.
  std::vector<int> survivors;
  std::vector<Ray3> rays;
  std::vector<float> t_max;
  std::vector<int> unneeded;  // survivors too close to need a ray
  for (int e = 0; e < static_cast<int>(elements_.size()); ++e) {
    if (CheapChecks(*this, frame, view, e) != LensConstraint::kSatisfied) continue;
    const OcclusionRay ray = MakeOcclusionRay(frame.centre_in_lens, elements_[e].centre_in_lens,
                                              options_.visibility_epsilon_mm);
    if (!ray.needed) {
      unneeded.push_back(e);
      continue;
    }
    survivors.push_back(e);
    rays.push_back(ray.ray);
    t_max.push_back(ray.t_max);
  }
  std::vector<int> covered = unneeded;
  if (!rays.empty()) {
    const std::vector<RayHit> hits = raycaster_->Cast(rays);
    for (std::size_t i = 0; i < survivors.size(); ++i)
      if (!Blocked(hits[i], t_max[i])) covered.push_back(survivors[i]);
  }
  std::sort(covered.begin(), covered.end());
  return covered;
}

std::vector<int> QualityMatrix::ZeroColumns() const {
  std::vector<char> seen(static_cast<std::size_t>(elements), 0);
  for (const auto& row : rows)
    for (int e : row) seen[static_cast<std::size_t>(e)] = 1;
  std::vector<int> out;
  for (int e = 0; e < elements; ++e)
    if (!seen[static_cast<std::size_t>(e)]) out.push_back(e);
  return out;
}

int QualityMatrix::CoveredCount(const std::vector<int>& views) const {
  std::vector<char> seen(static_cast<std::size_t>(elements), 0);
  const auto mark = [&](const std::vector<int>& row) {
    for (int e : row) seen[static_cast<std::size_t>(e)] = 1;
  };
  if (views.empty()) {
    for (const auto& row : rows) mark(row);
  } else {
    for (int v : views) {
      CADINSPECT_CHECK(v >= 0 && v < static_cast<int>(rows.size())) << "view " << v;
      mark(rows[static_cast<std::size_t>(v)]);
    }
  }
  return static_cast<int>(std::count(seen.begin(), seen.end(), 1));
}

QualityMatrix BuildQualityMatrix(const LensPlanningModel& model,
                                 const std::vector<ViewPose>& views) {
  QualityMatrix q;
  q.elements = static_cast<int>(model.elements().size());
  q.rows.resize(views.size());
  // Each row is computed by itself into its own slot: the matrix does not depend on
  // the thread count.
  tbb::parallel_for(std::size_t{0}, views.size(),
                    [&](std::size_t i) { q.rows[i] = model.Covered(views[i]); });
  return q;
}

}  // namespace cadinspect
