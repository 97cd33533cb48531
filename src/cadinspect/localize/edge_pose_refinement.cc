#include "cadinspect/localize/edge_pose_refinement.h"

#include <Eigen/Cholesky>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "cadinspect/localize/tukey_system.h"
#include "cadinspect/util/check.h"
#include <numbers>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// Iterations on the finest level with the wide search, before it narrows to the final one.
constexpr int kWideIterations = 3;

struct Sample {
  Eigen::Vector3d point_in_world;
  Eigen::Vector3d direction_in_world;
};

}  // namespace

void PoseRefinementOptions::Check() const {
  if (pyramid_levels < 1 || pyramid_levels > 6) throw InputError("<options>", "refine_pyramid_levels", "expected 1..6");
  if (coarse_iterations < 0) throw InputError("<options>", "refine_coarse_iterations", "expected >= 0");
  if (max_iterations < 1 || max_iterations > 200) throw InputError("<options>", "refine_iterations", "expected 1..200");
  if (!(search_half_length_px >= 1 && final_search_half_length_px >= 1))
    throw InputError("<options>", "refine_search_half_length_px", "expected >= 1 px");
  if (!(min_scale_px > 0)) throw InputError("<options>", "refine_min_scale_px", "expected > 0");
  if (min_edgelets < 6) throw InputError("<options>", "refine_min_edgelets", "expected >= 6");
}

PoseRefinementResult RefinePoseOnEdges(const std::vector<const ImageEdges*>& pyramid, const Camera& camera,
                                       const Rigid3& believed,
                                       const Assembly& assembly, const Raycaster& raycaster,
                                       const std::vector<std::vector<Edgelet>>& part_edgelets,
                                       const PoseRefinementOptions& options, const FilterOptions& filter,
                                       const PoseCostTerm* extra) {
  options.Check();
  CADINSPECT_CHECK(!pyramid.empty() && pyramid[0] != nullptr) << "an edge pyramid of at least one level";
  PoseRefinementResult result;
  result.cam_from_world = believed;
  if (!options.enabled) {
    result.stop_reason = "disabled";
    return result;
  }
  // Visible edgelets at the believed pose, context parts first.
  auto collect = [&](bool context_only) {
    std::vector<Sample> samples;
    for (std::size_t p = 0; p < assembly.parts.size(); ++p) {
      const Part& part = assembly.parts[p];
      if (context_only && part.inspect) continue;
      const auto projected = ProjectEdgelets(part_edgelets[p], part.world_from_part, camera, believed, filter);
      // Visibility only (a context edge near another edge is fine for the pose).
      const auto status = FilterEdgelets(raycaster, camera, believed, static_cast<int>(p), projected, 0.0, filter);
      for (std::size_t i = 0; i < projected.size(); ++i) {
        if (status[i] != EdgeletStatus::kConsidered) continue;
        samples.push_back({projected[i].point_in_world,
                           part.world_from_part.Rotate(part_edgelets[p][i].direction.cast<double>())});
      }
    }
    return samples;
  };
  std::vector<Sample> samples = collect(!options.all_parts);
  result.used_all_parts = options.all_parts;
  if (!options.all_parts && static_cast<int>(samples.size()) < options.min_edgelets && options.fall_back_to_all_parts) {
    samples = collect(false);
    result.used_all_parts = true;
  }
  if (static_cast<int>(samples.size()) > options.max_edgelets) {
    std::vector<Sample> thinned;
    thinned.reserve(static_cast<std::size_t>(options.max_edgelets));
    for (int i = 0; i < options.max_edgelets; ++i)
      thinned.push_back(samples[static_cast<std::size_t>(i) * samples.size() / static_cast<std::size_t>(options.max_edgelets)]);
    samples = std::move(thinned);
  }
  result.edgelets = static_cast<int>(samples.size());
  if (static_cast<int>(samples.size()) < options.min_edgelets) {
    result.stop_reason = "too few visible edgelets";
    return result;
  }

  Rigid3 pose = believed;
  std::vector<double> residuals;
  std::vector<Eigen::Matrix<double, 1, 6>> rows;
  // One Gauss-Newton run on one pyramid level; returns false when it had to stop.
  auto run_level = [&](const ImageEdges& edges, const Camera& camera, int iterations, bool finest, int level) {
  MatchOptions match;
  match.max_orientation_deg = options.max_orientation_deg;
  for (int iteration = 0; iteration < iterations; ++iteration) {
    match.search_half_length_px =
        (!finest || iteration < kWideIterations) ? options.search_half_length_px : options.final_search_half_length_px;
    residuals.clear();
    rows.clear();
    // Matches in parallel into per-sample slots, gathered in sample order (deterministic).
    std::vector<std::uint8_t> found(samples.size(), 0);
    std::vector<double> slot_residual(samples.size());
    std::vector<Eigen::Matrix<double, 1, 6>> slot_row(samples.size());
    tbb::parallel_for(std::size_t{0}, samples.size(), [&](std::size_t k) {
      const Sample& s = samples[k];
      ProjectedEdgelet e;
      const Eigen::Vector3d p_cam = pose * s.point_in_world;
      Eigen::Vector2d a, b;
      const double step = 0.05;
      if (!camera.Project(p_cam, &e.pixel) || !camera.Project(pose * (s.point_in_world - step * s.direction_in_world), &a) ||
          !camera.Project(pose * (s.point_in_world + step * s.direction_in_world), &b))
        return;
      if (!camera.IsInside(e.pixel, 1.0) || (b - a).norm() < 1e-9) return;
      const Eigen::Vector2d u = (b - a).normalized();
      e.normal = Eigen::Vector2d(-u.y(), u.x());
      const EdgeMatch m = MatchAlongNormal(edges, e, match);
      if (!m.found) return;
      // residual = n . (projection - edge) = -offset; d residual / d twist = n^T J.
      slot_residual[k] = -m.offset_px;
      slot_row[k] = e.normal.transpose() * camera.ProjectPoseJacobian(p_cam);
      found[k] = 1;
    });
    for (std::size_t k = 0; k < samples.size(); ++k) {
      if (!found[k]) continue;
      residuals.push_back(slot_residual[k]);
      rows.push_back(slot_row[k]);
    }
    if (static_cast<int>(residuals.size()) < options.min_edgelets) {
      result.stop_reason = "too few matched edgelets";
      return false;
    }
    TukeySystem system = BuildTukeySystem(residuals, rows, options.min_scale_px);
    const double median = system.median_abs;
    if (finest) {
      if (iteration == 0) result.initial_median_px = median;
      result.final_median_px = median;
    }
    Eigen::Matrix<double, 6, 6>& h = system.h;
    const Eigen::Matrix<double, 6, 1>& g = system.g;
    const int inliers = system.inliers;
    result.inliers = inliers;
    if (inliers < options.min_edgelets) {
      result.stop_reason = "too few inliers";
      return false;
    }
    // The extra term, jointly: both systems made dimensionless by their own scale.
    result.extra_inliers = 0;
    // Once the edges have brought the pose near (the finest level, the search narrowed):
    // a photometric term's basin is a fraction of its texture's scale, and from a start
    // several pixels off (fast motion) it pulled towards a wrong minimum (3.3 px at worst
    // on the 60 deg/s test, against 2 px with the edges alone).
    const bool narrowed = finest && iteration >= kWideIterations;
    if (extra != nullptr && extra->weight() > 0 && narrowed) {
      const TukeySystem other = extra->Build(pose, level, result.used_all_parts);
      if (other.inliers > 0) {
        const double edges_norm = 1.0 / (system.scale * system.scale);
        const double other_norm = extra->weight() * inliers / static_cast<double>(other.inliers) / (other.scale * other.scale);
        h = edges_norm * h + other_norm * other.h;
        system.g = edges_norm * system.g + other_norm * other.g;
        result.extra_inliers = other.inliers;
      }
    }
    // Levenberg-style damping keeps poorly constrained directions still.
    const double damping = 1e-6 * h.trace() / 6.0 + 1e-12;
    h.diagonal().array() += damping;
    const Eigen::Matrix<double, 6, 1> delta = -h.ldlt().solve(g);
    if (!delta.allFinite()) {
      result.stop_reason = "singular system";
      return false;
    }
    pose = Rigid3::Exp(delta) * pose;
    ++result.iterations;
    // (With an extra term, not before it has been solved with the edges.)
    const bool joint_done = extra == nullptr || extra->weight() <= 0 || narrowed;
    if (joint_done && delta.head<3>().norm() < 1e-3 && delta.tail<3>().norm() < 1e-6) {
      result.stop_reason = "converged";
      break;
    }
    if (iteration + 1 == iterations) result.stop_reason = "iteration limit";
  }
  return true;
  };
  // Coarse to fine: a coarse level sees a pose error of many pixels as a few.
  const int levels = static_cast<int>(pyramid.size());
  for (int level = levels - 1; level >= 0; --level) {
    const Camera level_camera = level == 0 ? camera : camera.Scaled(std::pow(0.5, level));
    if (!run_level(*pyramid[static_cast<std::size_t>(level)], level_camera,
                   level == 0 ? options.max_iterations : options.coarse_iterations, level == 0, level) &&
        level == 0)
      break;
  }
  // Reject a divergence: the correction must stay within what a tracker's error can be.
  const Rigid3 correction = pose * believed.Inverse();
  const double moved_mm = (pose.Inverse().translation() - believed.Inverse().translation()).norm();
  const double turned_deg = correction.RotationAngleTo(Rigid3()) * 180 / std::numbers::pi;
  if (result.iterations > 0 && moved_mm <= options.max_translation_mm && turned_deg <= options.max_rotation_deg &&
      result.final_median_px <= result.initial_median_px + 0.25) {
    result.cam_from_world = pose;
    result.refined = true;
  } else if (result.iterations > 0) {
    result.stop_reason += "; rejected (moved " + std::to_string(moved_mm) + " mm, " + std::to_string(turned_deg) + " deg)";
  }
  return result;
}

}  // namespace cadinspect
