// Guidance for the hand-held operator (issue 18, paper 000 §6.5): for each element not
// yet decided, the nearest viewpoint that would inspect it (from a plan, or the
// planner's candidates), and the camera motion that reaches it, in the current camera
// frame (x right, y down, z forward: OpenCV's).
//
// A viewpoint counts as visited once the tracked camera has come within reach of it
// (`reached_mm`, `reached_deg`); the next viewpoint of an element is the nearest one not
// visited, the nearest of all when every one has been. "Nearest" weighs a degree of turn
// like `mm_per_deg` millimetres of travel.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/plan/candidates.h"
#include "cadinspect/plan/plan_json.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct GuideViewpoint {
  std::string id;
  Rigid3 cam_from_world;
  std::vector<int> serves;  // part indices of the elements it inspects
};

// The views of a plan (plan/plan_json.h). InputError naming `file` and the key when a
// served element is not an inspected part of the assembly.
std::vector<GuideViewpoint> ViewpointsFromPlan(const std::vector<PlanViewpoint>& plan, const Assembly& assembly,
                                          const std::string& file);
// Without a plan: every inspected element's accessible candidates (plan/candidates.h),
// each serving its element; ids "<element>_c<n>".
std::vector<GuideViewpoint> CandidateViewpoints(const Assembly& assembly, const Raycaster& raycaster, const Camera& camera,
                                           const CandidateOptions& options = {});

struct GuidanceOptions {
  double mm_per_deg = 3.0;    // choosing the nearest viewpoint: a degree of turn costs this many mm of travel
  double reached_mm = 30.0;   // a viewpoint is visited when the camera centre comes this close ...
  double reached_deg = 10.0;  // ... turned less than this from it

  void Check() const;  // InputError("<options>", field, ...)
};

struct Guidance {
  int element = -1;             // part index
  std::string viewpoint;        // its id
  Eigen::Vector3d move_mm = Eigen::Vector3d::Zero();   // the camera centre's way to the viewpoint, current camera frame
  Eigen::Vector3d turn_deg = Eigen::Vector3d::Zero();  // rotation vector (axis x angle) taking the current axes onto the viewpoint's, current camera frame
  double distance_mm = 0;       // |move_mm|
  double angle_deg = 0;         // |turn_deg|
  bool visited = false;         // every viewpoint of the element is visited: this is the nearest of them
};

// The motion from camera pose `from` to camera pose `to` (both cam_from_world), in `from`'s frame.
Guidance MotionBetween(const Rigid3& from_cam_from_world, const Rigid3& to_cam_from_world);

class Guide {
 public:
  Guide(std::vector<GuideViewpoint> viewpoints, const GuidanceOptions& options = {});
  // Marks the viewpoints within reach of this camera pose as visited.
  void Visit(const Rigid3& cam_from_world);
  // For each part index in `needed`, in order: its next viewpoint. Parts no viewpoint
  // serves are left out.
  std::vector<Guidance> Next(const Rigid3& cam_from_world, const std::vector<int>& needed) const;
  const std::vector<GuideViewpoint>& viewpoints() const { return viewpoints_; }
  bool visited(std::size_t viewpoint) const { return visited_[viewpoint] != 0; }

 private:
  std::vector<GuideViewpoint> viewpoints_;
  GuidanceOptions options_;
  std::vector<std::uint8_t> visited_;
};

}  // namespace cadinspect
