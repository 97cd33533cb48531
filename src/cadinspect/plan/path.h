// A short robot path through the chosen views and its cycle time: nearest neighbour from
// the first view, then 2-opt. A leg between two camera positions is the straight
// segment when it is free of the assembly; otherwise the camera goes up to a safe
// height above the assembly, across, and down (a conservative detour, not a planned
// collision-free trajectory).
#pragma once

#include <Eigen/Core>

#include <vector>

#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct PathOptions {
  double speed_mm_s = 250.0;  // the paper's robot
  double dwell_s = 2.0;       // per view: settle, exposures, capture
  bool closed = true;         // back to the first view at the end (a cycle)
  double safe_height_mm = 50; // detours go this far above the assembly's top
  Eigen::Vector3d up_in_world = Eigen::Vector3d::UnitZ();

  void Check() const;
};

struct PathResult {
  std::vector<int> order;      // indices into the positions, in visiting order
  double length_mm = 0;
  double nearest_neighbour_length_mm = 0;  // before 2-opt
  double cycle_time_s = 0;     // length / speed + dwell per view
};

// Length of one leg (straight or detour).
double LegLength(const Raycaster& raycaster, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                 const PathOptions& options);

PathResult PlanPath(const Raycaster& raycaster, const std::vector<Eigen::Vector3d>& positions,
                    const PathOptions& options);

}  // namespace cadinspect
