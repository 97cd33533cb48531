// Lens inspection outputs (issue 8): result.json and report.html.
//
// result.json ("cadinspect.lens_result/1"):
//   "guideline": the zones' limits; "zone_resolution": per zone the fuzzy system's
//   required mm/px and the rules that fired (simulated runs, where the CAD is known);
//   "plan": the views (viewpoint x, y, z, theta_z; cam_from_lens; aim; distance; mm/px;
//   elements covered and owned), N, fitness and objectives of the GA, the greedy and
//   ILP view counts and timings (recorded datasets: their poses only);
//   "lenses": per lens its decision ("accept" / "reject") and the guideline's
//   violations, per pose the thresholds and the defects it owns, every defect (pose,
//   lighting, zone, kind, area, major axis, centre on the CAD, ok) and, with a truth,
//   the truth and its score; "decision" when there is one lens;
//   "summary": views, ilp_bound, greedy_views, lenses, accepted, rejected and with a
//   truth defects_found, defects_total, above_limit_found, above_limit_total,
//   false_rejects, false_accepts, false_defects; seconds.
// report.html: one self-contained page: the summary; the plan on the lens (a top view of
// the elements coloured by zone, outlined by the view that owns them, each view's aim
// numbered); per lens its decision and defects; the aspect (or uniform) images of the
// poses where defects were found with each region boxed and labelled OK or KO, as the
// paper's figures 16-17, and a crop of every defect.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/lens/lens_inspection.h"
#include "cadinspect/lens/lens_setup.h"
#include "cadinspect/lens/station.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kLensResultFormat = "cadinspect.lens_result/1";

struct LensRun {
  std::string name;
  std::string kind;  // "clean", "below", "above" (simulated) or "recorded"
  LensInspectionResult result;
  std::optional<std::vector<SimulatedLensDefect>> truth;
  std::optional<LensEvaluation> evaluation;
};

// setup: the plan and CAD when known (simulated runs); poses: the poses inspected.
Json LensRunsToJson(const LensSetup* setup, const std::vector<ViewPose>& poses,
                    const LensSensor& sensor, const LensGuideline& guideline,
                    const std::vector<LensRun>& runs);
std::string LensReportHtml(const LensSetup* setup, const std::vector<ViewPose>& poses,
                           const LensGuideline& guideline, const std::vector<LensRun>& runs,
                           const std::string& title);
void WriteLensReport(const std::filesystem::path& path, const LensSetup* setup,
                     const std::vector<ViewPose>& poses, const LensGuideline& guideline,
                     const std::vector<LensRun>& runs, const std::string& title);

}  // namespace cadinspect
