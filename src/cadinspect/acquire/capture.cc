#include "cadinspect/acquire/capture.h"

#include <chrono>
#include <cmath>

#include "cadinspect/io/dataset.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

PoseStream::PoseStream(std::istream& in, std::string name) : in_(in), name_(std::move(name)) {}

Rigid3 PoseStream::Next() {
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = name_ + ":" + std::to_string(line_);
    const JsonNode node = JsonNode::Parse(text, where);
    return ParsePose(node.IsObject() ? node["cam_from_world"] : node);
  }
  throw InputError(name_, "line " + std::to_string(line_ + 1),
                   "expected one more pose (a JSON line per capture), got the end of the stream");
}

void CaptureOptions::Check() const {
  for (double e : bracket_us) {
    if (!(e > 0 && e <= 1e8)) throw InputError("<options>", "bracket_us", "expected exposures in microseconds, > 0");
  }
  if (settle_frames < 0 || settle_frames > 100) throw InputError("<options>", "settle_frames", "expected 0..100");
}

CaptureResult CaptureDataset(FrameSource& source, const std::function<void(double)>& set_exposure,
                             const Assembly& assembly, const Camera& camera, const std::string& intrinsics_file,
                             const std::vector<std::string>& view_ids, const std::function<Rigid3(int)>& pose_of,
                             const std::filesystem::path& out, const CaptureOptions& options,
                             const std::function<void(int, int)>& progress) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  if (!options.bracket_us.empty() && !set_exposure) {
    throw InputError("<options>", "bracket_us", "expected a camera whose exposure can be set");
  }
  // Refuse an existing folder before the camera works, not after.
  if (std::filesystem::exists(out) && !std::filesystem::is_empty(out) && !options.overwrite) {
    throw InputError(out.string(), "", "output folder is not empty (use --overwrite to replace it)");
  }
  const int exposures = std::max<int>(1, static_cast<int>(options.bracket_us.size()));
  ViewSet views;
  views.cameras["camera"] = camera;
  std::vector<cv::Mat> images;
  AcquiredFrame frame;
  for (std::size_t v = 0; v < view_ids.size(); ++v) {
    const Rigid3 cam_from_world = pose_of(static_cast<int>(v));
    for (int e = 0; e < exposures; ++e) {
      if (!options.bracket_us.empty()) {
        set_exposure(options.bracket_us[static_cast<std::size_t>(e)]);
        // Frames already in the camera's pipeline may have been exposed before the change.
        for (int k = 0; k < options.settle_frames && source.Next(&frame); ++k) {
        }
      }
      if (!source.Next(&frame)) {
        throw RuntimeError("camera " + source.camera_id() + ": no more frames after " + std::to_string(images.size()));
      }
      if (frame.image.cols != camera.width() || frame.image.rows != camera.height()) {
        throw InputError(intrinsics_file, "width",
                         "expected the camera's image size " + std::to_string(frame.image.cols) + " x " +
                             std::to_string(frame.image.rows) + ", got " + std::to_string(camera.width()) + " x " +
                             std::to_string(camera.height()));
      }
      View view;
      view.id = BracketedViewId(view_ids[v], e, exposures);
      view.camera = "camera";
      view.image = "images/" + view.id + ".png";
      view.cam_from_world = cam_from_world;
      views.views.push_back(view);
      images.push_back(frame.image.clone());
    }
    if (progress) progress(static_cast<int>(v) + 1, static_cast<int>(view_ids.size()));
  }
  WriteDataset(out, assembly, views, images, std::nullopt, options.overwrite);
  CaptureResult result;
  result.views = static_cast<int>(views.views.size());
  result.lost_frames = source.lost_frames();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace cadinspect
