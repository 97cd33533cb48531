#include "cadinspect/plan/plan_json.h"

#include <set>

#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

}  // namespace

Json PlanToJson(const PlanResult& plan, const PlanOptions& options) {
  Json views = Json::array();
  for (const PlannedView& v : plan.views) {
    Json serves = Json::array();
    for (const ServedElement& s : v.serves)
      serves.push_back({{"element", plan.elements[static_cast<std::size_t>(s.element)].name},
                        {"f_score", s.score.f_score},
                        {"f_visibility", s.score.f_visibility},
                        {"f_parasite", s.score.f_parasite},
                        {"f_shape", s.score.f_shape},
                        {"visibility_px", s.figures.visibility_px},
                        {"considered_edgelets", s.figures.considered},
                        {"similarity", s.figures.similarity}});
    const Candidate& c = plan.elements[static_cast<std::size_t>(v.element)].candidates[static_cast<std::size_t>(v.candidate)].candidate;
    views.push_back({{"id", v.id},
                     {"target", plan.elements[static_cast<std::size_t>(v.element)].name},
                     {"longitude_deg", c.longitude_deg},
                     {"colatitude_deg", c.colatitude_deg},
                     {"eye_in_world", VectorToJson(v.eye_in_world)},
                     {"cam_from_world", PoseToJson(v.cam_from_world)},
                     {"serves", serves}});
  }
  Json elements = Json::object();
  for (const ElementPlan& e : plan.elements) {
    int accessible = 0;
    for (const auto& s : e.candidates) accessible += s.candidate.accessible;
    Json j = {{"inspectable", e.inspectable},
              {"radius_mm", e.radius_mm},
              {"candidates", e.candidates.size()},
              {"accessible_candidates", accessible},
              {"good_candidates", e.good_candidates},
              {"demand", e.demand}};
    if (!e.inspectable) j["reason"] = e.reason;
    if (e.best_candidate >= 0) {
      const ScoredCandidate& b = e.candidates[static_cast<std::size_t>(e.best_candidate)];
      j["best"] = {{"longitude_deg", b.candidate.longitude_deg},
                   {"colatitude_deg", b.candidate.colatitude_deg},
                   {"f_score", b.score.f_score}};
    }
    Json ids = Json::array();
    for (int v : e.views) ids.push_back(plan.views[static_cast<std::size_t>(v)].id);
    j["views"] = ids;
    elements[e.name] = j;
  }
  Json order = Json::array();
  for (int k : plan.path.order) order.push_back(plan.views[static_cast<std::size_t>(k)].id);
  return {{"format", kPlanFormat},
          {"assembly", plan.assembly},
          {"camera", CameraToJson(plan.camera)},
          {"options",
           {{"views_per_element", options.views_per_element},
            {"good_fraction", options.good_fraction},
            {"w_visibility", options.scoring.w_visibility},
            {"w_parasite", options.scoring.w_parasite},
            {"w_shape", options.scoring.w_shape},
            {"min_considered", options.scoring.min_considered},
            {"radius_mm", options.candidates.radius_mm},
            {"longitude_deg", {options.candidates.longitude_min_deg, options.candidates.longitude_max_deg, options.candidates.longitude_step_deg}},
            {"colatitude_deg", {options.candidates.colatitude_min_deg, options.candidates.colatitude_max_deg, options.candidates.colatitude_step_deg}}}},
          {"summary",
           {{"candidates", plan.candidate_count()},
            {"offered_views", plan.offered_views},
            {"views", plan.views.size()},
            {"greedy_views", plan.greedy_views},
            {"ilp_views", plan.ilp_views ? Json(*plan.ilp_views) : Json(nullptr)},
            {"ilp_status", plan.ilp_status},
            {"greedy_gap", plan.ilp_views ? Json(plan.greedy_views - *plan.ilp_views) : Json(nullptr)},
            {"complete", plan.complete},
            {"seconds", plan.seconds}}},
          {"path",
           {{"order", order},
            {"closed", options.path.closed},
            {"length_mm", plan.path.length_mm},
            {"nearest_neighbour_length_mm", plan.path.nearest_neighbour_length_mm},
            {"speed_mm_s", options.path.speed_mm_s},
            {"dwell_s", options.path.dwell_s},
            {"cycle_time_s", plan.path.cycle_time_s}}},
          {"views", views},
          {"elements", elements}};
}

ViewSet ParsePlanViews(const JsonNode& root) {
  root.ExpectFormat(kPlanFormat);
  ViewSet set;
  set.cameras["inspection"] = ParseCamera(root["camera"]);
  const JsonNode views = root["views"];
  if (!views.IsArray()) throw InputError(views.file(), views.key(), "expected an array of views");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < views.Size(); ++i) {
    const JsonNode v = views.At(i);
    View view;
    view.id = v["id"].AsString();
    if (view.id.empty() || view.id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-") !=
                               std::string::npos)
      throw InputError(v.file(), v["id"].key(), "expected a view id of letters, digits, '_' and '-'");
    if (!ids.insert(view.id).second) throw InputError(v.file(), v["id"].key(), "expected unique view ids");
    view.camera = "inspection";
    view.image = "images/" + view.id + ".png";
    view.cam_from_world = ParsePose(v["cam_from_world"]);
    set.views.push_back(view);
  }
  return set;
}

ViewSet ReadPlanViews(const std::filesystem::path& path) { return ParsePlanViews(JsonNode::Load(path)); }

std::vector<PlanViewpoint> ParsePlanViewpoints(const JsonNode& root) {
  const ViewSet set = ParsePlanViews(root);
  std::vector<PlanViewpoint> viewpoints;
  const JsonNode views = root["views"];
  for (std::size_t i = 0; i < set.views.size(); ++i) {
    PlanViewpoint viewpoint;
    viewpoint.view = set.views[i];
    const JsonNode serves = views.At(i)["serves"];
    if (!serves.IsArray()) throw InputError(serves.file(), serves.key(), "expected an array of served elements");
    for (std::size_t k = 0; k < serves.Size(); ++k) viewpoint.serves.push_back(serves.At(k)["element"].AsString());
    viewpoints.push_back(std::move(viewpoint));
  }
  return viewpoints;
}

std::vector<PlanViewpoint> ReadPlanViewpoints(const std::filesystem::path& path) {
  return ParsePlanViewpoints(JsonNode::Load(path));
}

}  // namespace cadinspect
