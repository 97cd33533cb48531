// Locating parts on a table (paper 001, figure 2): the 3D detection system gives each
// object's identity and a rough pose from the depth camera (localize/detect_parts.h);
// the 2D alignment system moves the eye-in-hand camera straight above each upright
// object's estimate, matches the capture with the model's reference top view
// (localize/top_view_refinement.h) and moves again above the new estimate until the
// correction is below a tolerance.
//
// The 6-DoF variant (paper 001 §3.2, issue 6) refines the objects that are not upright
// (their z axis more than upright_within_deg from the table's normal: fallen onto a
// side), whose top the 2D stage cannot see. It reuses the model-based PnP of the pore
// module (localize/model_pnp.h): per model the constructor builds a raycaster of the
// mesh alone in its own frame, which is the PnP's "world". For each such object:
//   - the eye-in-hand camera is commanded to look at the centre of the object's
//     bounding box at the estimate, from above but tilted by six_dof_tilt_deg towards
//     the object's top (a fallen part's top, with its bosses and details, then faces
//     sideways; straight down the camera sees a flat side with few features away from
//     its outline: part A on its +x side gave too few matches there), from the nearest
//     distance that keeps the whole box in the image (six_dof_margin) or from
//     six_dof_distance_mm;
//   - EstimatePoseModelPnp(capture, eye camera, cam_from_world * world_from_object,
//     raycaster, pnp) estimates cam_from_object; the arm reached cam_from_world (its
//     kinematics), so world_from_object = cam_from_world⁻¹ * cam_from_object, a full 3D
//     pose. The render's background grey is the table's, measured in the capture around
//     the part's outline (six_dof_measure_background), else the PnP loses the features
//     on the outline;
//   - the camera moves again above the new estimate until a move changes
//     world_from_object by less than tolerance_mm and tolerance_deg, or max_moves
//     captures were taken (the last estimate is kept either way, refined = true, and
//     converged says which).
// When the first PnP fails, it is tried from the rough pose turned half a turn about each
// object axis through the box's centre (six_dof_half_turns): the depth camera cannot
// tell some fallen parts from themselves turned over, the eye-in-hand image can. When
// every start fails the rough pose is kept (refined = false) and the message says why; a
// later move's failure keeps the estimate of the move before (converged = false).
// six_dof = false keeps the rough pose of every object that is not upright (the paper).
//
// Acquisition is a function, as in the pore loop: a simulated eye-in-hand camera or a
// real arm. The robot's kinematics give the camera pose of each capture.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/localize/detect_parts.h"
#include "cadinspect/localize/model_pnp.h"
#include "cadinspect/localize/top_view_refinement.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct LocateModel {
  std::string name;
  std::shared_ptr<const Mesh> mesh;  // upright: bottom at z = 0, origin the located point
  Material material;                 // for the reference top view's greys
};

struct LocateOptions {
  DetectionOptions detection;
  TopViewReferenceOptions reference;  // camera height above the table: camera_height_mm
  TopViewOptions top_view = [] {
    TopViewOptions t;
    t.ratio = 0.85;      // machined parts have few distinct keypoints
    t.min_inliers = 8;
    return t;
  }();
  int max_moves = 5;                 // eye-in-hand captures per object at most
  double tolerance_mm = 0.05;        // stop when a move corrects less than this ...
  double tolerance_deg = 0.05;       // ... and this
  double upright_within_deg = 10;    // objects whose z axis is this close to the table's normal get the 2D stage
  // The others get the 6-DoF stage (model-based PnP of the eye-in-hand image, see the
  // header comment) unless six_dof is false.
  bool six_dof = true;
  // The 6-DoF stage's camera looks at the centre of the object's bounding box, tilted
  // from the vertical by this towards the object's top (0: straight down),
  double six_dof_tilt_deg = 45;
  // from this far (mm; 0: the nearest that keeps the whole box in view with a margin of
  // this fraction of the image on each side).
  double six_dof_distance_mm = 0;
  double six_dof_margin = 0.1;
  // When the PnP from the rough pose fails, try the rough pose turned half a turn about
  // each object axis through its bounding box's centre (within max_moves captures).
  bool six_dof_half_turns = true;
  // The PnP renders the CAD alone: its background grey (pnp.shading.background) is
  // measured in each capture, the median 10-40 px around the part's outline at the
  // estimate (the table there), so that the features along the outline match; false:
  // pnp.shading.background as given.
  bool six_dof_measure_background = true;
  ModelPnpOptions pnp = [] {
    ModelPnpOptions p;
    p.shading.background = 0.35;  // the table's grey under the ring light, 45 degrees off its normal
    return p;
  }();
  void Check() const;
};

struct LocatedObject {
  DetectedObject rough;          // the 3D stage
  bool refined = false;          // the pose is the eye-in-hand stage's (2D, or 6-DoF when six_dof)
  bool converged = false;        // and its last move corrected less than the tolerances
  bool six_dof = false;          // the eye-in-hand stage was the 6-DoF one (not upright)
  std::string message;           // why not, or how
  Rigid3 world_from_object;      // refined when `refined`, else the rough pose
  int moves = 0;                 // eye-in-hand captures (6-DoF: the half-turn tries included)
  double last_correction_mm = 0, last_correction_deg = 0;
};

struct LocateResult {
  DetectionResult detection;
  std::vector<LocatedObject> objects;
};

// The eye-in-hand camera: commanded to a camera pose (cam_from_world, world = table),
// returns the image taken there.
using EyeInHandCapture = std::function<cv::Mat(const Rigid3& cam_from_world)>;

class PartLocator {
 public:
  // Builds the model database (or takes a loaded one: CheckModels first), renders each
  // model's reference top view with `eye_camera` and builds its raycaster (6-DoF stage).
  PartLocator(std::vector<LocateModel> models, const Camera& eye_camera, const LocateOptions& options = {},
              const ModelDatabase* database = nullptr);

  LocateResult Locate(const PointCloud& scene_in_world, const Eigen::Vector3d& depth_camera_in_world,
                      const EyeInHandCapture& capture) const;

  const ModelDatabase& database() const { return database_; }
  const TopViewReference& reference(int model) const { return references_.at(static_cast<std::size_t>(model)); }
  const Camera& eye_camera() const { return eye_camera_; }
  const LocateOptions& options() const { return options_; }
  const std::vector<LocateModel>& models() const { return models_; }

 private:
  // The 6-DoF stage for a recognised object that is not upright (see the header comment).
  void LocateSixDof(const DetectedObject& rough, const EyeInHandCapture& capture, LocatedObject* o) const;

  std::vector<LocateModel> models_;
  std::vector<NamedMesh> meshes_;
  Camera eye_camera_;
  LocateOptions options_;
  ModelDatabase database_;
  std::vector<TopViewReference> references_;
  // Per model: its mesh alone in its own frame, for the 6-DoF stage's model-based PnP.
  std::vector<std::shared_ptr<const Raycaster>> raycasters_;
};

}  // namespace cadinspect
