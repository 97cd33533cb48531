// Sensor planning for headlamp lens inspection (paper 004, §3.1.1): the constraints an
// admissible viewpoint must satisfy for a surface element, checked in the paper's
// order (visibility, field of view eq. 1-3, viewing angle, resolution eq. 4), and the
// quality matrix of eq. 8.
//
// Frames: "lens" is the CAD frame of the lens (x along its length, y across, z out of
// its outer face, towards the cameras). A camera frame is OpenCV's (x right, y down,
// z forward along the optical axis). Poses are named to_from_from: cam_from_lens.
//
// A viewpoint is the paper's four planned parameters (x, y, z, theta_z): the camera
// centre in the lens frame and its rotation about its own optical axis. The other two
// angles are not planned: "the optical axis of every point of view is set to look
// inward to the nearer lens area", i.e. along the line from the centre to the nearest
// surface element (its aim). theta_z = 0 puts the image x axis as close as possible to
// the lens x axis (projected on the image plane); theta_z turns it about the axis.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/inspect/lens/guideline.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

// One finite element of the lens CAD (a small patch of its outer surface).
struct LensElement {
  Eigen::Vector3d centre_in_lens = Eigen::Vector3d::Zero();  // mm
  Eigen::Vector3d normal_in_lens = Eigen::Vector3d::UnitZ();  // unit, outwards (cameras' side)
  double area_mm2 = 0;
  LensZone zone = LensZone::kGreen;
};

// The vision sensor: a pinhole camera (the paper's table 1 by default) and the range the
// robot can place it in.
struct LensSensor {
  int width = 1034;             // pixels
  int height = 778;
  double pixel_mm = 0.00465;    // x_c, the pixel size
  double focal_mm = 25.0;       // f
  double min_distance_mm = 300; // h range along the optical axis (depth of field, reach)
  double max_distance_mm = 650;

  void Check() const;  // InputError("<sensor>", field, ...)
  // The pinhole camera: fx = fy = f / x_c pixels, principal point at the image centre.
  Camera MakeCamera() const;
  // Lens millimetres per pixel at depth h (eq. 4 with p = 1): h / f * x_c.
  double MmPerPxAt(double depth_mm) const { return depth_mm / focal_mm * pixel_mm; }
  // The area of the lens plane seen at depth h, (width x_c h / f) (height x_c h / f).
  double ViewAreaMm2At(double depth_mm) const;
};

struct ConstraintOptions {
  double max_view_angle_deg = 25.0;  // viewing angle: between the line of sight and the
                                     // element normal
  double fov_margin_px = 20.0;       // field of view: the projection must lie this far
                                     // inside the image (room for pose errors)
  double visibility_epsilon_mm = 0.5;  // a hit this close before the element is itself

  void Check() const;  // InputError("<constraints>", field, ...)
};

// The paper's planned parameters of one viewpoint.
struct Viewpoint {
  double x = 0, y = 0, z = 0;  // camera centre in the lens frame, mm
  double theta_z = 0;          // rotation about the optical axis, rad, in [-pi, pi]
  bool operator==(const Viewpoint&) const = default;
};

// A viewpoint decoded into a full pose.
struct ViewPose {
  Viewpoint viewpoint;
  Rigid3 cam_from_lens;
  int aim_element = -1;  // the nearest element, which the optical axis passes through
  double aim_distance_mm = 0;
};

// Which constraint an element fails first for a view, in the paper's order.
enum class LensConstraint { kSatisfied, kVisibility, kFieldOfView, kViewingAngle, kResolution };
std::string ToString(LensConstraint constraint);

// The lens prepared for planning: its mesh (for visibility), its elements and the
// resolution each one requires (mm/px, from the fuzzy system).
class LensPlanningModel {
 public:
  // required_mm_per_px: one per element, > 0. InputError on sizes, sensor or options.
  LensPlanningModel(std::shared_ptr<const Mesh> lens_mesh, std::vector<LensElement> elements,
                    std::vector<double> required_mm_per_px, const LensSensor& sensor,
                    const ConstraintOptions& options = {});

  // The pose of a viewpoint (aim at the nearest element centre; see the file comment).
  ViewPose Decode(const Viewpoint& viewpoint) const;
  // The first constraint element e fails for the view (kSatisfied if none), in order:
  //  visibility: the element faces the camera and the ray from the camera centre to its
  //    centre hits nothing before it;
  //  field of view: its centre projects inside the image (eq. 1-3, margin);
  //  viewing angle: the angle between the line of sight and its normal <= the limit;
  //  resolution (eq. 4): its depth h lies in the sensor's range and h / f * x_c <=
  //    the element's required mm/px.
  LensConstraint Check(const ViewPose& view, int element) const;
  // The elements satisfying every constraint (one row of the quality matrix), sorted.
  // Visibility rays are cast in one batch for the elements that pass the cheap tests.
  std::vector<int> Covered(const ViewPose& view) const;
  // Eq. 1-2 with the 4x4 matrix of eq. 3 (intrinsics x cam_from_lens): image (x, y) of
  // a lens point; false when it is behind the camera.
  bool ProjectEq1(const ViewPose& view, const Eigen::Vector3d& point_in_lens,
                  Eigen::Vector2d* pixel) const;

  const std::vector<LensElement>& elements() const { return elements_; }
  const std::vector<double>& required_mm_per_px() const { return required_; }
  const LensSensor& sensor() const { return sensor_; }
  const ConstraintOptions& options() const { return options_; }
  const Mesh& mesh() const { return *mesh_; }
  const Raycaster& raycaster() const { return *raycaster_; }
  double lens_area_mm2() const { return lens_area_mm2_; }
  // Nearest element centre to a point (brute force over the elements' centres).
  int NearestElement(const Eigen::Vector3d& point_in_lens) const;

 private:
  std::shared_ptr<const Mesh> mesh_;
  std::vector<LensElement> elements_;
  std::vector<double> required_;
  LensSensor sensor_;
  ConstraintOptions options_;
  Camera camera_;
  std::unique_ptr<Raycaster> raycaster_;
  double lens_area_mm2_ = 0;
};

// Eq. 8: q_m(i, j) = 1 when element j satisfies every constraint for view i. Stored by
// rows (the covered elements of each view).
struct QualityMatrix {
  int elements = 0;
  std::vector<std::vector<int>> rows;  // per view, sorted element indices
  // Elements that no view covers (the zero columns: no complete plan exists).
  std::vector<int> ZeroColumns() const;
  // Columns covered by at least one of the given rows (all rows when empty).
  int CoveredCount(const std::vector<int>& views = {}) const;
};
QualityMatrix BuildQualityMatrix(const LensPlanningModel& model, const std::vector<ViewPose>& views);

}  // namespace cadinspect
