#include "cadinspect/inspect/assembly/result_json.h"

#include <cmath>

#include "cadinspect/io/json_pose.h"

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
      if (view.exposure_spread >= 0) {  // a bracketed view (choose_exposure)
        views[view.view]["exposure_spread"] = Round(view.exposure_spread);
        views[view.view]["exposure_chosen"] = !view.other_exposure_chosen;
      }
      if (options.decision == DecisionRule::kAContrario) {
        Json& v = views[view.view];
        v["supported"] = view.support.supported;
        v["chance"] = Round(view.support.chance);
        v["log10_nfa"] = Round(view.log10_nfa, 1e2);
        v["absence_tested"] = view.absence.tested;
        v["absence_supported"] = view.absence.supported;
        v["absence_log10_nfa"] = Round(view.absence_log10_nfa, 1e2);
      }
    }
    Json part = {{"decision", ToString(element.decision)},
                 {"matched_ratio", Round(element.matched_ratio)},
                 {"similarity", Round(element.similarity)},
                 {"inspectable_views", element.inspectable_views},
                 {"views", views}};
    if (options.decision == DecisionRule::kAContrario) {
      if (!element.reason.empty()) part["reason"] = element.reason;
      if (!element.explanation.empty()) part["explanation"] = element.explanation;
      part["support"] = {{"tested", element.support.tested},
                         {"supported", element.support.supported},
                         {"chance", Round(element.support.chance)},
                         {"share_beyond_chance", Round(element.support_share)},
                         {"log10_nfa", Round(element.log10_nfa, 1e2)}};
      part["absence"] = {{"tested", element.absence.tested},
                         {"supported", element.absence.supported},
                         {"chance", Round(element.absence.chance)},
                         {"log10_nfa", Round(element.absence_log10_nfa, 1e2)}};
      part["tolerance_mm"] = element.tolerance_mm;
      part["tolerance_deg"] = element.tolerance_deg;
      auto fit_json = [](const ElementPoseResult& fit) {
        return Json{{"offset_mm", Round(fit.offset_mm, 1e3)},
                    {"offset_deg", Round(fit.offset_deg, 1e3)},
                    {"symmetric_offset_mm", Round(fit.symmetric_offset_mm, 1e3)},
                    {"share_beyond_chance", Round(ShareBeyondChance(fit.best.tested, fit.best.supported, fit.best.chance))},
                    {"log10_nfa", Round(fit.best.log10_nfa, 1e2)},
                    {"starts", fit.starts},
                    {"best_start", fit.best_start}};
      };
      const PlacementSupport& nominal = element.local_pose.nominal;
      part["nominal"] = {{"share_beyond_chance", Round(ShareBeyondChance(nominal.tested, nominal.supported, nominal.chance))},
                         {"log10_nfa", Round(nominal.log10_nfa, 1e2)}};
      if (element.local_pose.measured) part["local_fit"] = fit_json(element.local_pose);
      if (element.global_pose.measured) {
        part["global_fit"] = fit_json(element.global_pose);
        part["global_fit"]["contrast"] = {{"found_tested", element.contrast.a_only.tested},
                                          {"found_supported", element.contrast.a_only.supported},
                                          {"found_chance", Round(element.contrast.a_only.chance)},
                                          {"here_tested", element.contrast.b_only.tested},
                                          {"here_supported", element.contrast.b_only.supported},
                                          {"log10_nfa", Round(element.contrast_log10_nfa, 1e2)}};
      }
      if (element.shape.measured()) {
        const HalfShift& h = element.shape;
        part["shape"] = {{"half", std::string(h.side ? "+" : "-") + "xyz"[h.axis]},
                         {"shift_mm", Round(h.shift_mm, 1e3)},
                         {"here_tested", h.here.tested},
                         {"here_supported", h.here.supported},
                         {"here_share_beyond_chance", Round(ShareBeyondChance(h.here))},
                         {"there_tested", h.there.tested},
                         {"there_supported", h.there.supported},
                         {"there_share_beyond_chance", Round(ShareBeyondChance(h.there))},
                         {"shifts_counted", h.candidates},
                         {"log10_nfa", Round(element.shape_log10_nfa, 1e2)}};
      }
      if (element.pose.measured) {
        part["offset_mm"] = Round(element.pose.offset_mm, 1e3);
        part["offset_deg"] = Round(element.pose.offset_deg, 1e3);
        part["offset_sigma_mm"] = Round(element.pose.sigma_mm, 1e3);
        part["offset_sigma_deg"] = Round(element.pose.sigma_deg, 1e3);
        part["symmetric_offset_mm"] = Round(element.pose.symmetric_offset_mm, 1e3);
        part["measured_world_from_part"] = PoseToJson(element.pose.world_from_part);
        part["pose_fit"] = element.pose.stop_reason;
      }
    }
    parts[element.name] = part;
  }
  Json view_info = Json::object();
  for (const ViewInspection& view : result.views) {
    view_info[view.id] = {{"pose_refined", view.refinement.refined},
                          {"pose_refinement", view.refinement.stop_reason},
                          {"refinement_edgelets", view.refinement.edgelets},
                          {"refinement_used_all_parts", view.refinement.used_all_parts},
                          {"median_edge_distance_before_px", Round(view.refinement.initial_median_px, 1e3)},
                          {"median_edge_distance_after_px", Round(view.refinement.final_median_px, 1e3)}};
    if (options.decision == DecisionRule::kAContrario) view_info[view.id]["gradient_noise"] = Round(view.noise, 1e3);
  }
  return {{"format", kResultFormat},
          {"dataset", result.dataset},
          {"parts", parts},
          {"views", view_info},
          {"decision_rule", ToString(options.decision)},
          {"thresholds", options.decision == DecisionRule::kPaper
                             ? Json{{"matched_th", options.matched_th}, {"similarity_th", options.similarity_th},
                                    {"min_considered", options.min_considered}}
                             : Json{{"log10_nfa", options.log10_nfa}, {"min_support_share", options.min_support_share},
                                    {"min_considered", options.min_considered},
                                    {"k_sigma", options.evidence.k_sigma}, {"search_px", options.evidence.search_px},
                                    {"orientation_tolerance_deg", options.evidence.orientation_tolerance_deg}}}};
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
