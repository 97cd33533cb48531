// views.json (FORMATS.md, "cadinspect.views/1"): cameras, images and believed poses.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kViewsFormat = "cadinspect.views/1";

struct View {
  std::string id;
  std::string camera;  // key into ViewSet::cameras
  std::string image;   // relative to the dataset folder
  Rigid3 cam_from_world;  // believed pose (tracking or robot), may be a pixel or two off
};

struct ViewSet {
  std::map<std::string, Camera> cameras;
  std::vector<View> views;

  const Camera& CameraOf(const View& view) const;
  int FindView(const std::string& id) const;  // -1 if absent
};

// Validates format, camera models and intrinsics, unique view ids, camera references,
// safe image paths and poses. InputError naming the file and key otherwise.
ViewSet ParseViews(const JsonNode& root);
ViewSet ReadViewsJson(const std::filesystem::path& path);
Json ViewsToJson(const ViewSet& views);
Json CameraToJson(const Camera& camera);
// A camera object as in views.json's "cameras" values.
Camera ParseCamera(const JsonNode& node);
// A camera file (`--intrinsics camera.json`): a camera object as above, or an object
// with one under "camera" (what `cadinspect calibrate` writes). InputError naming the file.
Camera ReadCameraFile(const std::filesystem::path& path);

}  // namespace cadinspect
