// Candidate viewpoints for one element (paper 000 §5.1): camera positions on a sphere
// of radius ρ around the element's centre, evenly spaced in longitude and colatitude
// (about the world's `up` axis), each looking at the centre.
//
// A candidate is accessible (the paper's figure 20, green) when the camera is outside all
// geometry and its line of sight to the element's centre is not cut by another part;
// otherwise (red) `blocked_by` says why.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct CandidateOptions {
  double radius_mm = 0.0;       // ρ, the safe distance from the element's centre (0: from `fill`)
  double fill = 0.25;           // ρ = 0: the element's bounding sphere spans this fraction of the image's smaller side ...
  double min_clearance_mm = 50; // ... and ρ is at least the element's radius plus this
  double longitude_min_deg = 0, longitude_max_deg = 360, longitude_step_deg = 15;
  double colatitude_min_deg = 0, colatitude_max_deg = 70, colatitude_step_deg = 10;  // 0: straight down the up axis
  Eigen::Vector3d up_in_world = Eigen::Vector3d::UnitZ();  // the sphere's pole; appears up in the image

  void Check() const;  // InputError("<options>", field, ...)
};

struct Candidate {
  int element = -1;  // part index
  double longitude_deg = 0, colatitude_deg = 0;
  Eigen::Vector3d eye_in_world = Eigen::Vector3d::Zero();
  Rigid3 cam_from_world;
  bool accessible = false;
  std::string blocked_by;  // why not accessible: "inside <part>" or "line of sight cut by <part>"
};

// The element's centre (its world bounding-box centre) and the sphere radius used.
Eigen::Vector3d ElementCentre(const Assembly& assembly, int element);
double CandidateRadius(const Assembly& assembly, int element, const Camera& camera, const CandidateOptions& options);

std::vector<Candidate> MakeCandidates(const Assembly& assembly, const Raycaster& raycaster, int element,
                                      const Camera& camera, const CandidateOptions& options);

// True when `point_in_world` is inside a closed part: most of six axis rays from it
// leave through a back face first.
bool IsInsideGeometry(const Raycaster& raycaster, const Eigen::Vector3d& point_in_world, int* part = nullptr);

}  // namespace cadinspect
