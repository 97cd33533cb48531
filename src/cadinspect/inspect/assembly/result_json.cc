#include "cadinspect/inspect/assembly/result_json.h"

#include <cmath>

namespace cadinspect {
namespace {

double Round(double value, double digits = 1e4) { return std::round(value * digits) / digits; }

}  // namespace

Json ResultToJson(const AssemblyInspectionResult& result, const AssemblyInspectionOptions& options) {
  Json parts = Json::object();
  for (const ElementResult& element : result.elements) {
    Json views = Json::object();
    for (const ElementView& view : element.views) {
      views[view.view] = {{"decision", ToString(view.decision)},
                          {"edgelets", view.edgelets},
                          {"hidden", view.hidden},
                          {"parasitic", view.parasitic},
                          {"low_contrast", view.low_contrast},
                          {"considered", view.considered},
                          {"matched", view.matched},
                          {"matched_ratio", Round(view.matched_ratio)},
                          {"similarity", Round(view.similarity)}};
    }
    parts[element.name] = {{"decision", ToString(element.decision)},
                           {"matched_ratio", Round(element.matched_ratio)},
                           {"similarity", Round(element.similarity)},
                           {"inspectable_views", element.inspectable_views},
                           {"views", views}};
  }
  Json view_info = Json::object();
  for (const ViewInspection& view : result.views) {
    view_info[view.id] = {{"pose_refined", view.refinement.refined},
                          {"pose_refinement", view.refinement.stop_reason},
                          {"refinement_edgelets", view.refinement.edgelets},
                          {"refinement_used_all_parts", view.refinement.used_all_parts},
                          {"median_edge_distance_before_px", Round(view.refinement.initial_median_px, 1e3)},
                          {"median_edge_distance_after_px", Round(view.refinement.final_median_px, 1e3)}};
  }
  return {{"format", kResultFormat},
          {"dataset", result.dataset},
          {"parts", parts},
          {"views", view_info},
          {"thresholds", {{"matched_th", options.matched_th}, {"similarity_th", options.similarity_th},
                          {"min_considered", options.min_considered}}}};
}

std::map<std::string, Decision> ReadResultDecisions(const std::filesystem::path& path) {
  const JsonNode root = JsonNode::Load(path);
  if (root["format"].AsString() != kResultFormat)
    root["format"].Fail(std::string("expected \"") + kResultFormat + "\"");
  std::map<std::string, Decision> decisions;
  const JsonNode parts = root["parts"];
  for (const std::string& name : parts.Keys()) {
    const std::string decision = parts[name]["decision"].AsString();
    if (decision == "ok") decisions[name] = Decision::kOk;
    else if (decision == "nok") decisions[name] = Decision::kNok;
    else if (decision == "uninspectable") decisions[name] = Decision::kUninspectable;
    else parts[name]["decision"].Fail("expected ok, nok or uninspectable");
  }
  return decisions;
}

}  // namespace cadinspect
