// Viewpoint planning for assembly inspection (paper 000 §5), offline from the CAD:
//
// 1. candidates on a sphere around each element (candidates.h), accessible or not;
// 2. each accessible candidate scored for its element (view_scoring.h);
// 3. a candidate is good for its element when it is inspectable and its f_score is at
//    least good_fraction of the element's best; each element offers its best good
//    candidates (at least min_separation_deg apart, seen from its centre) as views;
// 4. every offered view is scored for every other element it sees, with that
//    element's normalisation, so that one view can serve several elements;
// 5. a greedy weighted set multicover chooses views giving each inspectable element
//    k = views_per_element good views (fewer when fewer exist); on small instances the
//    ILP optimum (GLPK) is computed too and the gap reported;
// 6. the chosen views are ordered into a short path (path.h) with a cycle time.
// An element with no inspectable candidate is reported as not inspectable from any view.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/plan/candidates.h"
#include "cadinspect/plan/path.h"
#include "cadinspect/plan/set_cover.h"
#include "cadinspect/plan/view_scoring.h"

namespace cadinspect {

struct PlanOptions {
  CandidateOptions candidates;
  ViewScoreOptions scoring;
  int views_per_element = 2;        // k: good views wanted per element (for fusion)
  double good_fraction = 0.8;       // good: f_score >= this x the element's best
  int offers_per_element = 6;       // views each element offers to the cover
  double min_separation_deg = 30;   // between the views one element offers (diverse views for fusion)
  IlpOptions ilp;
  PathOptions path;

  void Check() const;
};

struct ScoredCandidate {
  Candidate candidate;
  ViewFigures figures;
  ViewScore score;
  bool good = false;
};

struct ElementPlan {
  int part = -1;
  std::string name;
  bool inspectable = false;
  std::string reason;  // why not inspectable
  double radius_mm = 0;
  std::vector<ScoredCandidate> candidates;
  int best_candidate = -1;
  int good_candidates = 0;
  int demand = 0;                // views wanted (k, or fewer when fewer good views exist)
  std::vector<int> views;        // indices into PlanResult::views that serve it
};

struct ServedElement {
  int element = -1;  // index into PlanResult::elements
  ViewFigures figures;
  ViewScore score;
};

struct PlannedView {
  std::string id;
  int element = -1;    // the element whose candidate it is (index into PlanResult::elements)
  int candidate = -1;  // index into that element's candidates
  Rigid3 cam_from_world;
  Eigen::Vector3d eye_in_world = Eigen::Vector3d::Zero();
  std::vector<ServedElement> serves;
};

struct PlanResult {
  std::string assembly;
  Camera camera;
  std::vector<ElementPlan> elements;  // the inspected parts, assembly order
  std::vector<PlannedView> views;     // chosen views, in path order
  PathResult path;                    // order is 0..n-1 after reordering views
  int offered_views = 0;
  int greedy_views = 0;
  std::optional<int> ilp_views;       // the optimum, when solved
  std::string ilp_status = "not run (instance larger than ilp.max_views)";
  bool complete = false;              // every inspectable element got its demand
  double seconds = 0;                 // planning wall time

  int candidate_count() const;
  ViewSet ToViewSet() const;  // camera "inspection", images/<id>.png
};

PlanResult PlanInspection(const Assembly& assembly, const Camera& camera, const PlanOptions& options = {});

}  // namespace cadinspect
