// How well a view shows an element (paper 000 §5.2), from the CAD alone.
//
// The raw figures of a view, computed with the inspection's own code (compare/:
// SelectViewEdgelets, ProjectEdgelets, FilterEdgelets, CompareShapes), so that a view
// is planned with what it will be inspected with:
// - visibility: the element's pixels in a part-id render of the element's image box,
//   occlusion included (rays through every `stride`-th pixel, each counting stride^2);
// - considered: the element's edgelets left after the hidden and parasitic filtering
//   (§4.4.1, §4.4.4) - the paper's f_parasite criterion "edgelets after filtering";
// - similarity: Shape Context similarity of the considered edgelets to all projected
//   in-image edgelets (the expected shape, §5.2.3).
// f_visibility, f_parasite and f_shape are these figures divided by their largest value
// over the element's candidates, so each is 0..1; f_score = w_v f_v + w_p f_p + w_s f_s.
// A view is inspectable for the element when at least min_considered edgelets remain,
// the inspection's own rule for `uninspectable`.
#pragma once

#include <memory>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/shape_context.h"
#include "cadinspect/compare/view_edgelets.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct ViewScoreOptions {
  // What the inspection will use (its defaults).
  EdgeletOptions edgelets;
  ViewEdgeletOptions view_edgelets;
  FilterOptions filter;
  double search_half_length_px = 12.0;
  int min_considered = 20;
  // Weights of f_score (the paper's defaults); they must sum to 1.
  double w_visibility = 0.5, w_parasite = 0.25, w_shape = 0.25;
  // Planning cost bounds: the figures are estimated from at most this many rays and
  // edgelets (evenly strided; counts scaled back), and Shape Context on fewer points.
  int max_visibility_rays = 1024;
  int max_edgelets = 160;
  ShapeContextOptions shape = [] {
    ShapeContextOptions s;
    s.max_points = 48;
    return s;
  }();

  void Check() const;
};

struct ViewFigures {
  double visibility_px = 0;  // element pixels, occlusion included
  double edgelets = 0;       // projected inside the image (estimated full count)
  double considered = 0;     // left after filtering (estimated full count)
  double similarity = 0;     // 0..1
  bool inspectable = false;  // considered >= min_considered
};

struct ViewScore {
  double f_visibility = 0, f_parasite = 0, f_shape = 0, f_score = 0;
};

// The largest raw figures over an element's candidates.
struct ScoreNormaliser {
  double visibility_px = 0, considered = 0, similarity = 0;
  void Add(const ViewFigures& figures);
  ViewScore Score(const ViewFigures& figures, const ViewScoreOptions& options) const;  // clamped to 0..1
};

class ViewEvaluator {
 public:
  // Builds the edgelet models of every part (shared between parts with one mesh).
  ViewEvaluator(const Assembly& assembly, const Raycaster& raycaster, const ViewScoreOptions& options);

  ViewFigures Evaluate(int element, const Camera& camera, const Rigid3& cam_from_world) const;

  const ViewScoreOptions& options() const { return options_; }

 private:
  const Assembly& assembly_;
  const Raycaster& raycaster_;
  ViewScoreOptions options_;
  std::vector<std::shared_ptr<const EdgeletModel>> models_;
};

}  // namespace cadinspect
