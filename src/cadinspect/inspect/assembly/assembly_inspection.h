// Assembly conformity (paper 000 §4): is every element present and correctly mounted?
//
// Per view: the believed pose is refined on the context's edges (localize/); for each
// element its edgelets (static + silhouette) are projected and filtered (hidden,
// parasitic: compare/). Two decision rules (docs/INSPECTION.md):
//
// The paper's rule (`DecisionRule::kPaper`): edgelets are matched to Canny edges along
// their normals; the element's view figures are the weighted matched ratio (sum of
// match weights over considered edgelets) and the Shape Context similarity between the
// considered edgelets and the matched edges. Per view: uninspectable when fewer than
// min_considered edgelets are considered; ok when matched_ratio >= matched_th and
// similarity >= similarity_th; nok otherwise. Fusion: the views where the element is
// inspectable are pooled (sum of match weights over the sum of considered edgelets;
// similarity weighted by considered edgelets) and the same thresholds applied.
//
// The a contrario rule (`DecisionRule::kAContrario`, the default): an edgelet is
// supported where the image's gradient orientation agrees with its projected normal and
// the gradient stands above the image's own noise level (compare/gradient_evidence);
// the count of supported edgelets is judged against the local chance level (the same
// edgelets displaced in the same image) as a number of false alarms. Context edges that
// the element hides at its nominal pose, seen nevertheless, are evidence of absence.
// The element's own pose is measured on its edgelets over all its views
// (localize/element_pose) and compared with its tolerance. The decision then has a
// reason: ok, nok (missing, misplaced, wrong_shape) or uninspectable with a sentence.
#pragma once

#include <array>
#include <opencv2/core.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/gradient_evidence.h"
#include "cadinspect/compare/image_edges.h"
#include "cadinspect/compare/shape_context.h"
#include "cadinspect/compare/view_edgelets.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/edgelets.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/localize/edge_pose_refinement.h"
#include "cadinspect/localize/element_pose.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

enum class Decision { kOk, kNok, kUninspectable };
std::string ToString(Decision decision);  // "ok", "nok", "uninspectable"

enum class DecisionRule { kPaper, kAContrario };
std::string ToString(DecisionRule rule);  // "paper", "acontrario"
// InputError naming `key` unless text is "paper" or "acontrario".
DecisionRule DecisionRuleFromString(const std::string& text, const std::string& key);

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
  DecisionRule decision = DecisionRule::kAContrario;  // which rule decides (the paper's is the baseline)
  // Bracketed views (one pose taken at several exposures, ids "<view>_e1", "<view>_e2",
  // ...: `cadinspect capture --bracket`; paper 000 §6.1): each element keeps, per pose,
  // only the exposure whose grey levels around its projected edges spread widest (the
  // 5th to 95th percentile, less the share of clipped pixels); its other exposures do not
  // count for it. False: every exposure counts as a view of its own.
  bool choose_exposure = true;
  EvidenceOptions evidence;           // a contrario: contrast-invariant support and its chance level
  ElementPoseOptions element_pose;    // a contrario: the element's own pose over its views
  double log10_nfa = 0.0;             // a contrario: support is significant below this log10 of false alarms (0: NFA < 1)
  double min_support_share = 0.3;     // a contrario: share of the outline that must be supported beyond chance for a conform shape
  double min_absence_share = 0.4;     // a contrario: share of the hidden context edges seen beyond chance that shows absence
  double search_below_share = 0.6;    // a contrario: the bounded pose search runs when the share at tolerance is below this
  double tolerance_mm = 2.0;          // default per-part tolerances (assembly.json may give its own)
  double tolerance_deg = 5.0;
  double symmetric_tolerance_mm = 0.6;  // a measured pose whose edges lie this close to the nominal ones (mean) is the same placement (symmetry)
  double min_misplaced_share = 0.5;   // a contrario: misplaced only where the outline is supported like a conform element's (share beyond chance)
  double min_share_gain = 0.1;        // a fit beyond tolerance wins when its share beats the best within tolerance by this (negative: may fall short by that much)
  double max_residual_ratio = 0.6;    // a contrario: a fit beyond tolerance that is supported about as well wins when the best fit within tolerance misses its edges by this many times more (median residual) ...
  double min_residual_gain_px = 0.5;  // ... and by at least this many pixels more
  double max_share_loss = 0.05;       // ... where the fit beyond tolerance is supported no less than this below the one within
  bool shape_test = true;             // a contrario: an octant supported much less than the whole is looked for beside (wrong_shape)
  double shape_cell_ratio = 0.8;      // ... when its share beyond chance is below this fraction of the whole's
  double shape_max_fraction = 0.5;    // ... moved on its own along a box axis up to this fraction of the box's extent
  double shape_min_effect = 0.2;      // ... and the moved half is supported this much more (share beyond chance) than in place
  int shape_candidates = 5;           // ... at the most voted shifts (each counted)
  double shape_min_tested_ratio = 0.7;  // ... where the moved half is tested at least this fraction as much as in place
  double shape_min_fraction = 0.1;    // ... a half holding at least this fraction of the tested edgelets
  double min_contrast_effect = 0.3;   // a pose beyond tolerance wins when its own edgelets are supported this much more (beyond chance) than the judged pose's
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
  // The a contrario rule's evidence at the nominal placement (0 under the paper's rule).
  SupportCount support;             // element edgelets: tested, supported, chance level
  std::array<SupportCount, 8> octants{};  // the same tests per octant of the element's box (the shape test)
  double log10_nfa = 0;             // of that support, with this view alone
  SupportCount absence;             // context edgelets the element hides, seen nevertheless
  double absence_log10_nfa = 0;
  // Bracketed views (choose_exposure): the spread of the grey levels around the element's
  // edgelets in this exposure (-1: not bracketed), and whether another exposure of the same
  // pose was chosen for the element (then this view does not count for it).
  double exposure_spread = -1;
  bool other_exposure_chosen = false;
  // For drawing: every in-image edgelet's pixel and state (0 not considered, 1
  // considered and unmatched, 2 matched / supported).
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
  // The a contrario rule.
  std::string reason;               // nok: missing, misplaced, wrong_shape; uninspectable: a sentence
  std::string explanation;          // one sentence with the figures behind the decision
  SupportCount support;             // pooled over the inspectable views, at the nominal placement
  double log10_nfa = 0;
  SupportCount absence;             // pooled hidden-context evidence
  double absence_log10_nfa = 0;
  double support_share = 0;         // share of the outline supported beyond chance at the placement judged
  ElementPoseResult pose;           // the measured placement reported (pose.measured)
  ElementPoseResult local_pose;     // the fit from the nominal placement
  ElementPoseResult global_pose;    // the bounded search (when it ran: global_pose.starts > 1)
  PlacementContrast contrast;       // the edgelets telling the found placement (a) from the judged one (b) apart
  double contrast_log10_nfa = 0;    // of the found placement's own edgelets against the judged one's rate
  HalfShift shape;                  // the shape test's most telling half (shape.measured() when one was tried)
  double shape_log10_nfa = 0;       // of its moved outline against its rate in place
  double tolerance_mm = 0, tolerance_deg = 0;  // the tolerances applied
};

struct ViewInspection {
  std::string id;
  PoseRefinementResult refinement;
  double seconds = 0;  // inspection time of the view, image decoding excluded
  double noise = 0;    // a contrario: median gradient noise level of the image
};

// What the element-level steps need of a view once it has been inspected.
struct ViewState {
  std::string id;
  Camera camera;
  Rigid3 cam_from_world;  // refined
  std::shared_ptr<const GradientEvidence> evidence;  // a contrario only
  // Per part index (null for the parts not inspected), a contrario only: what the
  // element's context shows at the pixels cast so far, kept for the element's pose fits.
  std::vector<std::shared_ptr<const ContextSampler>> contexts;
};

// An edgelet of one part hidden by another, with its visibility ray and limit.
struct HiddenEdgelet {
  ProjectedEdgelet edgelet;
  Ray3 ray;
  float limit = 0;
};

// One image to inspect.
struct ViewInput {
  std::string id;
  cv::Mat grey;
  Camera camera;
  Rigid3 believed_cam_from_world;
};

struct AssemblyInspectionResult {
  std::string dataset;
  std::vector<ElementResult> elements;  // one per inspected part, in assembly order
  std::vector<ViewInspection> views;
};

// The exposure choice of bracketed views (AssemblyInspectionOptions::choose_exposure),
// on the element views of every input (result->elements[e].views[v] of inputs[v]).
void ChooseExposures(const std::vector<ViewInput>& inputs, AssemblyInspectionResult* result);

class AssemblyInspector {
 public:
  AssemblyInspector(const Assembly& nominal, const AssemblyInspectionOptions& options = {});

  // One view: returns the element views (one per inspected part, assembly order).
  std::vector<ElementView> InspectView(const std::string& view_id, const cv::Mat& grey, const Camera& camera,
                                       const Rigid3& believed_cam_from_world, ViewInspection* view,
                                       ViewState* state = nullptr) const;

  // After every view: each element's decision (the paper's fusion, or the a contrario
  // rule with the element poses measured over the views in `states`).
  void DecideElements(AssemblyInspectionResult* result, const std::vector<ViewState>& states) const;

  // Every image, then the decisions. progress(done, total) after each view.
  AssemblyInspectionResult InspectImages(const std::string& dataset_name, const std::vector<ViewInput>& views,
                                         const std::function<void(int, int)>& progress = {}) const;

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
  ElementView InspectElementAContrario(int part, const std::string& view_id, const GradientEvidence& evidence,
                                       const std::vector<std::vector<Edgelet>>& part_edgelets,
                                       const std::vector<HiddenEdgelet>& hidden, const Camera& camera,
                                       const Rigid3& cam_from_world, const ContextSampler& context) const;
  void DecideAContrario(ElementResult* element, const std::vector<ViewState>& states) const;

  Assembly assembly_;
  AssemblyInspectionOptions options_;
  std::unique_ptr<Raycaster> raycaster_;
  std::vector<std::shared_ptr<const EdgeletModel>> models_;
};

// The paper's fusion rule above, for one element's views.
void FuseElementViews(ElementResult* element, const AssemblyInspectionOptions& options);

// The a contrario rule: the log10 NFA an outline of `tested` edgelets at this chance level
// would reach if it were supported at min_support_share beyond chance (a conform
// element's least). Below options.log10_nfa, an outline at chance level is evidence of
// absence.
double ConformLog10Nfa(double tested, double chance, double units_per_edgelet, double tests,
                       const AssemblyInspectionOptions& options);

// The a contrario rule on an element's views pooled at the nominal placement alone,
// without the pose fits (the hand-held mode's live state, issue 18): nok "missing" when
// the context edges it should hide are seen beyond chance; nok "not at its place" when
// its outline is at chance level where a conform one would have been significant; ok
// when its outline is supported significantly and at least max(min_support_share,
// search_below_share) beyond chance (where the full rule would not look for it
// elsewhere); kUninspectable (not decided) otherwise. `inspected_parts` x the views
// counted are the tests.
struct NominalReading {
  Decision decision = Decision::kUninspectable;
  std::string reason;
  double support_share = 0;  // pooled, beyond chance
  int views = 0;             // views where the element was inspectable
};
NominalReading ReadNominalEvidence(const std::vector<ElementView>& views, int inspected_parts,
                                   const AssemblyInspectionOptions& options);

}  // namespace cadinspect
