// libFuzzer entry point: plan.json parsing and validation (camera, view ids, poses).
#include <cstddef>
#include <cstdint>
#include <string>

#include "cadinspect/plan/plan_json.h"
#include "cadinspect/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cadinspect::ViewSet views = cadinspect::ParsePlanViews(cadinspect::JsonNode::Parse(text, "plan.json"));
    for (const auto& view : views.views) (void)(views.CameraOf(view).width() + view.cam_from_world.translation().norm());
  } catch (const cadinspect::InputError&) {
  }
  return 0;
}
