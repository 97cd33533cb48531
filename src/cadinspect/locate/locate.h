// Locating parts on a table (paper 001, figure 2): the 3D detection system gives each
// object's identity and a rough pose from the depth camera (localize/detect_parts.h);
// the 2D alignment system moves the eye-in-hand camera straight above each upright
// object's estimate, matches the capture with the model's reference top view
// (localize/top_view_refinement.h) and moves again above the new estimate until the
// correction is below a tolerance.
//
// Acquisition is a function, as in the pore loop: a simulated eye-in-hand camera or a
// real arm. The robot's kinematics give the camera pose of each capture.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/localize/detect_parts.h"
#include "cadinspect/localize/top_view_refinement.h"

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
  void Check() const;
};

struct LocatedObject {
  DetectedObject rough;          // the 3D stage
  bool refined = false;          // the pose is the 2D stage's
  bool converged = false;        // and its last move corrected less than the tolerances
  std::string message;           // why not, or how
  Rigid3 world_from_object;      // refined when `refined`, else the rough pose
  int moves = 0;                 // eye-in-hand captures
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
  // Builds the model database (or takes a loaded one: CheckModels first) and renders each
  // model's reference top view with `eye_camera`.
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
  std::vector<LocateModel> models_;
  std::vector<NamedMesh> meshes_;
  Camera eye_camera_;
  LocateOptions options_;
  ModelDatabase database_;
  std::vector<TopViewReference> references_;
};

}  // namespace cadinspect
