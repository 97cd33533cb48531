// plan.json ("cadinspect.plan/1", docs/PLANNING.md): the views of a plan with the
// elements each serves and their scores, the path and its time, and per element what
// the planner found. `cadinspect simulate --plan` and the demo read back its views.
#pragma once

#include <filesystem>

#include "cadinspect/io/views_json.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kPlanFormat = "cadinspect.plan/1";

Json PlanToJson(const PlanResult& plan, const PlanOptions& options);

// The planned views as a view set (camera "inspection", images/<id>.png). InputError
// naming the file and key for a wrong format, camera, view id or pose.
ViewSet ParsePlanViews(const JsonNode& root);
ViewSet ReadPlanViews(const std::filesystem::path& path);

// A planned view with the names of the elements it serves (views[].serves[].element).
struct PlanViewpoint {
  View view;
  std::vector<std::string> serves;
};
// The same checks as ParsePlanViews, and each serves[] entry must name an element.
std::vector<PlanViewpoint> ParsePlanViewpoints(const JsonNode& root);
std::vector<PlanViewpoint> ReadPlanViewpoints(const std::filesystem::path& path);

}  // namespace cadinspect
