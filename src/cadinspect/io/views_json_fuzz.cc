// libFuzzer entry point: views.json parsing and validation (cameras, poses, paths).
#include <cstddef>
#include <cstdint>
#include <string>

#include "cadinspect/io/views_json.h"
#include "cadinspect/util/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const cadinspect::ViewSet views = cadinspect::ParseViews(cadinspect::JsonNode::Parse(text, "views.json"));
    // Exercise the cameras that passed validation.
    for (const auto& [name, camera] : views.cameras) {
      Eigen::Vector2d pixel;
      camera.Project(Eigen::Vector3d(1, 2, 100), &pixel);
      camera.Unproject(Eigen::Vector2d(camera.cx(), camera.cy()));
    }
  } catch (const cadinspect::InputError&) {
  }
  return 0;
}
