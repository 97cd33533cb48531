#include "cadinspect/inspect/handheld/guidance.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <limits>
#include <numbers>

#include "cadinspect/util/error.h"

namespace cadinspect {

std::vector<GuideViewpoint> ViewpointsFromPlan(const std::vector<PlanViewpoint>& plan, const Assembly& assembly,
                                          const std::string& file) {
  std::vector<GuideViewpoint> viewpoints;
  for (std::size_t v = 0; v < plan.size(); ++v) {
    GuideViewpoint viewpoint{plan[v].view.id, plan[v].view.cam_from_world, {}};
    for (std::size_t s = 0; s < plan[v].serves.size(); ++s) {
      const std::string& name = plan[v].serves[s];
      const int part = assembly.FindPart(name);
      if (part < 0 || !assembly.parts[static_cast<std::size_t>(part)].inspect)
        throw InputError(file, "views[" + std::to_string(v) + "].serves[" + std::to_string(s) + "].element",
                         "expected an inspected part of the sequence's assembly, got '" + name + "'");
      viewpoint.serves.push_back(part);
    }
    viewpoints.push_back(std::move(viewpoint));
  }
  return viewpoints;
}

std::vector<GuideViewpoint> CandidateViewpoints(const Assembly& assembly, const Raycaster& raycaster, const Camera& camera,
                                           const CandidateOptions& options) {
  std::vector<GuideViewpoint> viewpoints;
  for (int part : assembly.InspectedPartIndices()) {
    int n = 0;
    for (const Candidate& candidate : MakeCandidates(assembly, raycaster, part, camera, options)) {
      if (!candidate.accessible) continue;
      viewpoints.push_back({assembly.parts[static_cast<std::size_t>(part)].name + "_c" + std::to_string(n++),
                            candidate.cam_from_world, {part}});
    }
  }
  return viewpoints;
}

void GuidanceOptions::Check() const {
  if (!(mm_per_deg >= 0)) throw InputError("<options>", "mm_per_deg", "expected >= 0");
  if (!(reached_mm > 0)) throw InputError("<options>", "reached_mm", "expected > 0 mm");
  if (!(reached_deg > 0)) throw InputError("<options>", "reached_deg", "expected > 0 deg");
}

Guidance MotionBetween(const Rigid3& from_cam_from_world, const Rigid3& to_cam_from_world) {
  Guidance g;
  // The target camera's centre, seen from the current camera.
  const Eigen::Vector3d to_centre_in_world = to_cam_from_world.Inverse().translation();
  g.move_mm = from_cam_from_world * to_centre_in_world;
  // The target's axes in the current frame are the columns of R_from R_to^T: the
  // rotation that takes the current axes onto them, in the current frame.
  const Eigen::AngleAxisd turn(from_cam_from_world.rotation() * to_cam_from_world.rotation().transpose());
  g.turn_deg = turn.axis() * (turn.angle() * 180 / std::numbers::pi);
  g.distance_mm = g.move_mm.norm();
  g.angle_deg = turn.angle() * 180 / std::numbers::pi;
  return g;
}

Guide::Guide(std::vector<GuideViewpoint> viewpoints, const GuidanceOptions& options)
    : viewpoints_(std::move(viewpoints)), options_(options), visited_(viewpoints_.size(), 0) {
  options_.Check();
}

void Guide::Visit(const Rigid3& cam_from_world) {
  for (std::size_t v = 0; v < viewpoints_.size(); ++v) {
    const Guidance g = MotionBetween(cam_from_world, viewpoints_[v].cam_from_world);
    if (g.distance_mm <= options_.reached_mm && g.angle_deg <= options_.reached_deg) visited_[v] = 1;
  }
}

std::vector<Guidance> Guide::Next(const Rigid3& cam_from_world, const std::vector<int>& needed) const {
  std::vector<Guidance> motions;
  motions.reserve(viewpoints_.size());
  for (const GuideViewpoint& v : viewpoints_) motions.push_back(MotionBetween(cam_from_world, v.cam_from_world));
  std::vector<Guidance> next;
  for (int part : needed) {
    int best = -1;
    bool best_visited = true;
    double best_cost = std::numeric_limits<double>::infinity();
    for (std::size_t v = 0; v < viewpoints_.size(); ++v) {
      if (std::find(viewpoints_[v].serves.begin(), viewpoints_[v].serves.end(), part) == viewpoints_[v].serves.end())
        continue;
      const bool seen = visited_[v] != 0;
      const double cost = motions[v].distance_mm + options_.mm_per_deg * motions[v].angle_deg;
      // An unvisited viewpoint beats any visited one; then the cheaper.
      if (best < 0 || (best_visited && !seen) || (seen == best_visited && cost < best_cost)) {
        best = static_cast<int>(v);
        best_visited = seen;
        best_cost = cost;
      }
    }
    if (best < 0) continue;
    Guidance g = motions[static_cast<std::size_t>(best)];
    g.element = part;
    g.viewpoint = viewpoints_[static_cast<std::size_t>(best)].id;
    g.visited = best_visited;
    next.push_back(std::move(g));
  }
  return next;
}

}  // namespace cadinspect
