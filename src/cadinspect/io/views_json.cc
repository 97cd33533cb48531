#include "cadinspect/io/views_json.h"

#include <cctype>

#include <set>

#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/files.h"

namespace cadinspect {

const Camera& ViewSet::CameraOf(const View& view) const {
  const auto it = cameras.find(view.camera);
  CADINSPECT_CHECK(it != cameras.end()) << "view " << view.id << " names unknown camera "
                                        << view.camera;
  return it->second;
}

int ViewSet::FindView(const std::string& id) const {
  for (std::size_t i = 0; i < views.size(); ++i)
    if (views[i].id == id) return static_cast<int>(i);
  return -1;
}

Camera ParseCamera(const JsonNode& node) {
  if (!node.IsObject()) node.Fail("expected a camera object");
  const std::string model = node["model"].AsString();
  const int width = node["width"].AsInt();
  const int height = node["height"].AsInt();
  if (width <= 0 || width > 100000) node["width"].Fail("expected a positive width in pixels");
  if (height <= 0 || height > 100000) node["height"].Fail("expected a positive height in pixels");
  const double fx = node["fx"].AsFiniteDouble();
  const double fy = node["fy"].AsFiniteDouble();
  if (fx <= 0) node["fx"].Fail("expected a positive number");
  if (fy <= 0) node["fy"].Fail("expected a positive number");
  const double cx = node["cx"].AsFiniteDouble();
  const double cy = node["cy"].AsFiniteDouble();
  Camera::Distortion distortion{};
  if (const auto d = node.Find("distortion")) {
    const auto values = d->AsDoubles(5);
    std::copy(values.begin(), values.end(), distortion.begin());
  }
  if (model == "pinhole") {
    if (!node.Has("distortion")) node.Fail("missing required key 'distortion' for a pinhole camera");
    return Camera::Pinhole(width, height, fx, fy, cx, cy, distortion);
  }
  if (model == "telecentric") {
    for (double v : distortion)
      if (v != 0.0) node["distortion"].Fail("expected no distortion for a telecentric camera");
    return Camera::Telecentric(width, height, fx, fy, cx, cy);
  }
  node["model"].Fail("expected \"pinhole\" or \"telecentric\", got \"" + model + "\"");
}

ViewSet ParseViews(const JsonNode& root) {
  root.ExpectFormat(kViewsFormat);
  ViewSet set;
  const JsonNode cameras = root["cameras"];
  if (!cameras.IsObject()) cameras.Fail("expected an object of cameras");
  for (const std::string& name : cameras.Keys()) set.cameras[name] = ParseCamera(cameras[name]);
  const JsonNode views = root["views"];
  if (!views.IsArray()) views.Fail("expected an array of views");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < views.Size(); ++i) {
    const JsonNode node = views.At(i);
    if (!node.IsObject()) node.Fail("expected a view object");
    View view;
    view.id = node["id"].AsString();
    if (view.id.empty()) node["id"].Fail("expected a non-empty id");
    if (!ids.insert(view.id).second) node["id"].Fail("duplicate view id \"" + view.id + "\"");
    view.camera = node["camera"].AsString();
    if (!set.cameras.count(view.camera))
      node["camera"].Fail("expected the name of a camera in 'cameras', got \"" + view.camera + "\"");
    view.image = node["image"].AsString();
    ResolveInside(".", view.image, root.file(), node["image"].key());
    view.cam_from_world = ParsePose(node["cam_from_world"]);
    set.views.push_back(std::move(view));
  }
  return set;
}

ViewSet ReadViewsJson(const std::filesystem::path& path) {
  return ParseViews(JsonNode::Load(path));
}

Json CameraToJson(const Camera& camera) {
  Json json = {{"model", ToString(camera.model())},
               {"width", camera.width()},
               {"height", camera.height()},
               {"fx", camera.fx()},
               {"fy", camera.fy()},
               {"cx", camera.cx()},
               {"cy", camera.cy()}};
  if (camera.model() == CameraModel::kPinhole) {
    json["distortion"] = Json::array();
    for (double d : camera.distortion()) json["distortion"].push_back(d);
  }
  return json;
}

Json ViewsToJson(const ViewSet& set) {
  Json cameras = Json::object();
  for (const auto& [name, camera] : set.cameras) cameras[name] = CameraToJson(camera);
  Json views = Json::array();
  for (const View& view : set.views) {
    views.push_back({{"id", view.id},
                     {"camera", view.camera},
                     {"image", view.image},
                     {"cam_from_world", PoseToJson(view.cam_from_world)}});
  }
  return {{"format", kViewsFormat}, {"cameras", cameras}, {"views", views}};
}

Camera ReadCameraFile(const std::filesystem::path& path, const std::string& id) {
  const JsonNode root = JsonNode::Load(path);
  if (!root.IsObject() || !root.Has("format")) return ParseCamera(root);
  if (root["format"].AsString() == kCameraCalibrationFormat) return ParseCamera(root["camera"]);
  const ViewSet views = ReadViewsJson(path);
  if (!id.empty()) {
    const auto it = views.cameras.find(id);
    if (it == views.cameras.end()) throw InputError(path.string(), "cameras." + id, "expected a camera of this id (--camera-id)");
    return it->second;
  }
  if (views.cameras.size() != 1)
    throw InputError(path.string(), "cameras", "expected exactly one camera, or --camera-id to choose one");
  return views.cameras.begin()->second;
}

std::string BracketedViewId(const std::string& id, int exposure, int exposures) {
  return exposures <= 1 ? id : id + "_e" + std::to_string(exposure + 1);
}

std::string BracketBase(const std::string& view_id) {
  const std::size_t at = view_id.rfind("_e");
  if (at == std::string::npos || at == 0 || at + 2 >= view_id.size()) return "";
  for (std::size_t i = at + 2; i < view_id.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(view_id[i]))) return "";
  return view_id.substr(0, at);
}

}  // namespace cadinspect
