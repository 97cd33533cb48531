// Edge-based refinement of a believed camera pose (the moving-edge principle of ViSP's
// model-based tracker): the visible edgelets of the *context* parts are projected, the
// nearest image edge of the right orientation is searched along each normal, and the
// pose is moved to minimise the distances along the normals, robustly (Tukey's
// biweight, scale from the median absolute deviation), by Gauss-Newton on se(3). The
// elements under inspection are left out so that a missing or moved element cannot pull
// the pose towards its own wrong place.
#pragma once

#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/image_edges.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/localize/tukey_system.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

// A second term of the refinement's cost, solved jointly with the edges (the tracker's
// dense photometric term, localize/photometric_term.h). At each Gauss-Newton step the
// edges' and the term's robust normal equations are each divided by their own robust
// scale squared (so both are dimensionless) and added, the term's times
// weight() x (the edges' inliers / its inliers): at weight 1 its residuals together
// have as much say as the edges' together, however many pixels it has.
class PoseCostTerm {
 public:
  virtual ~PoseCostTerm() = default;
  // Its normal equations at `cam_from_world` on pyramid level `level` (0: full
  // resolution, l: the camera scaled by 0.5^l), on the context's parts alone or on every
  // part's (as the edges were chosen); inliers 0 when it has nothing to say there.
  virtual TukeySystem Build(const Rigid3& cam_from_world, int level, bool all_parts) const = 0;
  virtual double weight() const = 0;
};

struct PoseRefinementOptions {
  bool enabled = true;               // refine the believed pose before inspecting
  int max_iterations = 12;           // Gauss-Newton iterations at full resolution
  int pyramid_levels = 1;            // levels of the edge pyramid (1: full resolution only; 3-4 for a robot's cm errors)
  int coarse_iterations = 6;         // iterations on each coarser level
  double search_half_length_px = 12; // search line half length (the believed pose may be a few px off)
  double final_search_half_length_px = 5;  // after the first iterations the search narrows to this
  double max_orientation_deg = 25;   // gradient vs search line
  double min_scale_px = 0.6;         // floor of the robust scale
  int min_edgelets = 40;             // fewer matched context edgelets: fall back (see below)
  int max_edgelets = 2000;           // more visible edgelets are thinned evenly to this many (speed)
  bool fall_back_to_all_parts = true;  // too little context: use every part (robustly) rather than none
  bool all_parts = false;            // use every part's edgelets, not only the context's
  double max_translation_mm = 20;    // a larger correction is rejected as a divergence
  double max_rotation_deg = 3;

  void Check() const;
};

struct PoseRefinementResult {
  Rigid3 cam_from_world;       // refined (or the initial one when refinement was not possible)
  bool refined = false;
  bool used_all_parts = false; // the context alone had too few edgelets
  int edgelets = 0;            // visible edgelets used
  int inliers = 0;             // with a non-zero final weight
  int iterations = 0;
  double initial_median_px = 0;  // median |distance| to the matched edges before
  double final_median_px = 0;    // and after
  int extra_inliers = 0;         // of the extra term at the last step (0: none, or it had nothing to say)
  std::string stop_reason;
};

// part_edgelets[i] holds the edgelets of assembly part i (static + silhouette for this
// view, in the part frame). pyramid[l] are the image's edges at scale 0.5^l (level 0 the
// full image); the refinement runs from the coarsest level to the finest.
PoseRefinementResult RefinePoseOnEdges(const std::vector<const ImageEdges*>& pyramid, const Camera& camera,
                                       const Rigid3& believed_cam_from_world,
                                       const Assembly& assembly, const Raycaster& raycaster,
                                       const std::vector<std::vector<Edgelet>>& part_edgelets,
                                       const PoseRefinementOptions& options, const FilterOptions& filter,
                                       const PoseCostTerm* extra = nullptr);

}  // namespace cadinspect
