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
// A camera file (`--camera`, `--intrinsics`): a bare camera object as above, the
// calibration `cadinspect calibrate` writes ("cadinspect.camera_calibration/1", its
// "camera"), or a views.json (its one camera, or the one named `id`). InputError naming
// the file and key.
inline constexpr const char* kCameraCalibrationFormat = "cadinspect.camera_calibration/1";
Camera ReadCameraFile(const std::filesystem::path& path, const std::string& id = "");

// Bracketed views (one pose at several exposures, `cadinspect capture --bracket`): view
// `id`'s exposure e (0-based) of n is "id" when n is 1, else "id_e1", "id_e2", ...;
// BracketBase gives back "id" ("" for an id that is not an exposure's).
std::string BracketedViewId(const std::string& id, int exposure, int exposures);
std::string BracketBase(const std::string& view_id);

}  // namespace cadinspect
