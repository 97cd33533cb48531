// Assembly conformity (paper 000 §4): is every element present and correctly mounted?
//
// Per view: the believed pose is refined on the context's edges (localize/); for each
// element its edgelets (static + silhouette) are projected, filtered (hidden, parasitic:
// compare/), matched to Canny edges along their normals; the element's view figures are
// the weighted matched ratio (sum of match weights over considered edgelets) and the
// Shape Context similarity between the considered edgelets and the matched edges.
//
// Decision per view: uninspectable when fewer than min_considered edgelets are
// considered; ok when matched_ratio >= matched_th and similarity >= similarity_th; nok
// otherwise.
//
// Multi-view fusion (always, not only handheld as in the paper): the views where the
// element is inspectable are pooled: the fused matched ratio is the sum of all their
// match weights over the sum of their considered edgelets, and the fused similarity is
// the mean of the views' similarities weighted by their considered edgelets. The fused
// decision applies the same thresholds; with no inspectable view it is uninspectable.
// Pooling lets a view that sees much of the element count for more than one that barely
// sees it, and a single bad view cannot veto several good ones nor the reverse.
#pragma once

#include <opencv2/core.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/image_edges.h"
#include "cadinspect/compare/shape_context.h"
#include "cadinspect/compare/view_edgelets.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/localize/edge_pose_refinement.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

enum class Decision { kOk, kNok, kUninspectable };
std::string ToString(Decision decision);  // "ok", "nok", "uninspectable"

struct AssemblyInspectionOptions {
  EdgeletOptions edgelets;            // crease angle and sampling along the CAD's edges
  double edgelet_spacing_px = 2.0;    // thin edgelets per view to about this image spacing (0: keep all)
  bool silhouettes = true;            // view-dependent silhouette edgelets of curved surfaces
  CannyOptions canny;                 // t_l, t_h (30, 90)
  MatchOptions match;                 // search half length, θ_th (20°), weight sigma
  FilterOptions filter;               // hidden and parasitic edgelets
  ShapeContextOptions shape;          // Shape Context histograms
  PoseRefinementOptions refine;       // pose refinement on the context's edges (on by default)
  double matched_th = 0.4;            // weighted matched ratio needed for ok
  double similarity_th = 0.7;         // Shape Context similarity (0..1) needed for ok
  int min_considered = 20;            // fewer considered edgelets in a view: uninspectable there
  bool expected_contrast = false;     // consider only edgelets that show an edge in the CAD rendered at the pose
  double expected_contrast_search_px = 2.0;  // how near that rendered edge must be

  ViewEdgeletOptions ViewEdgelets() const { return {edgelet_spacing_px, silhouettes}; }

  void Check() const;
};

// An element as seen in one view.
struct ElementView {
  std::string view;
  Decision decision = Decision::kUninspectable;
  int edgelets = 0;     // projected inside the image
  int hidden = 0;
  int parasitic = 0;
  int low_contrast = 0;  // visible, not parasitic, but no edge in the rendered CAD
  int considered = 0;
  int matched = 0;
  double weight_sum = 0;     // sum of match weights
  double matched_ratio = 0;  // weight_sum / considered
  double similarity = 0;
  // For drawing: every in-image edgelet's pixel and state (0 not considered, 1
  // considered and unmatched, 2 matched).
  std::vector<Eigen::Vector2f> pixels;
  std::vector<std::uint8_t> states;
};

struct ElementResult {
  std::string name;
  int part = -1;
  Decision decision = Decision::kUninspectable;
  double matched_ratio = 0;
  double similarity = 0;
  int inspectable_views = 0;
  std::vector<ElementView> views;
};

struct ViewInspection {
  std::string id;
  PoseRefinementResult refinement;
  double seconds = 0;  // inspection time of the view, image decoding excluded
};

struct AssemblyInspectionResult {
  std::string dataset;
  std::vector<ElementResult> elements;  // one per inspected part, in assembly order
  std::vector<ViewInspection> views;
};

class AssemblyInspector {
 public:
  AssemblyInspector(const Assembly& nominal, const AssemblyInspectionOptions& options = {});

  // One view: returns the element views (one per inspected part, assembly order).
  std::vector<ElementView> InspectView(const std::string& view_id, const cv::Mat& grey, const Camera& camera,
                                       const Rigid3& believed_cam_from_world, ViewInspection* view) const;

  // Every view of a dataset, fused. progress(done, total) after each view.
  AssemblyInspectionResult InspectDataset(const Dataset& dataset,
                                          const std::function<void(int, int)>& progress = {}) const;

  const Assembly& assembly() const { return assembly_; }
  const AssemblyInspectionOptions& options() const { return options_; }
  const Raycaster& raycaster() const { return *raycaster_; }
  // The static edgelets of part i (part frame), shared between parts with one mesh.
  const EdgeletModel& model(int part) const { return *models_[static_cast<std::size_t>(part)]; }

  // Static + silhouette edgelets of a part for a view, thinned to the target spacing.
  std::vector<Edgelet> ViewEdgelets(int part, const Camera& camera, const Rigid3& cam_from_world) const;

 private:
  ElementView InspectElement(int part, const std::string& view_id, const ImageEdges& edges,
                             const ImageEdges* expected, const std::vector<Edgelet>& edgelets, const Camera& camera,
                             const Rigid3& cam_from_world) const;

  Assembly assembly_;
  AssemblyInspectionOptions options_;
  std::unique_ptr<Raycaster> raycaster_;
  std::vector<std::shared_ptr<const EdgeletModel>> models_;
};

// The fusion rule above, for one element's views.
void FuseElementViews(ElementResult* element, const AssemblyInspectionOptions& options);

}  // namespace cadinspect
