// cadinspect calibrate: a pinhole camera's intrinsics from chessboard images, from a
// folder or taken live from an Aravis camera (issue 22); written as FORMATS.md's camera
// block inside camera.json, with the RMS reprojection error and each image's.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <thread>

#include "commands.h"
#include "cadinspect/acquire/aravis_camera.h"
#include "cadinspect/camera/camera_calibration.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterCalibrate(CLI::App& app) {
  struct Options {
    std::string images, camera, board, out;
    int count = 20;
    double interval_s = 1.0;
    bool overwrite = false;
    CameraCalibrationOptions calibration;
    AravisOptions aravis;
  };
  auto o = std::make_shared<Options>();
  app.add_option("--images", o->images, "a folder of board images (PNG or JPEG, one size)");
  app.add_option("--camera", o->camera, "or take them live: aravis or aravis:ID");
  app.add_option("--count", o->count, "with --camera: images to take")->capture_default_str();
  app.add_option("--interval", o->interval_s, "with --camera: seconds between them (move the board)")->capture_default_str();
  app.add_option("--board", o->board, "inner corners and square size, e.g. 9x6:25mm")->required();
  app.add_flag("--fix-k3", o->calibration.fix_k3, "k3 stays 0 (the default)")->capture_default_str();
  app.add_flag("!--free-k3", o->calibration.fix_k3, "estimate k3 too");
  app.add_flag("--zero-tangential", o->calibration.zero_tangential, "p1 = p2 = 0");
  app.add_option("--out", o->out, "camera.json to write")->required();
  app.add_flag("--overwrite", o->overwrite, "replace an existing camera.json");
  return [o]() {
    if (o->images.empty() == o->camera.empty()) throw InputError("<option>", "--images", "expected either --images DIR or --camera");
    const ChessboardSpec board = ChessboardSpec::Parse(o->board);
    o->calibration.Check();
    if (std::filesystem::exists(o->out) && !o->overwrite)
      throw InputError(o->out, "", "exists (use --overwrite to replace it)");
    std::vector<cv::Mat> images;
    std::vector<std::string> names;
    if (!o->images.empty()) {
      if (!std::filesystem::is_directory(o->images)) throw InputError(o->images, "", "expected a folder of board images");
      std::vector<std::filesystem::path> files;
      for (const auto& entry : std::filesystem::directory_iterator(o->images)) {
        std::string ext = entry.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
        if (entry.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg")) files.push_back(entry.path());
      }
      std::sort(files.begin(), files.end());
      if (files.empty()) throw InputError(o->images, "", "expected PNG or JPEG board images in it, found none");
      for (const auto& file : files) {
        images.push_back(ReadGreyImage(file, images.empty() ? 0 : images.front().cols, images.empty() ? 0 : images.front().rows,
                                       file.string(), "size"));
        names.push_back(file.filename().string());
      }
    } else {
      if (o->count < 1) throw InputError("<option>", "--count", "expected >= 1");
      o->aravis.id = AravisIdFromOption(o->camera);
      AravisCamera camera(o->aravis);
      AcquiredFrame frame;
      for (int k = 0; k < o->count; ++k) {
        if (k > 0) std::this_thread::sleep_for(std::chrono::duration<double>(o->interval_s));
        camera.Next(&frame);
        images.push_back(frame.image);
        names.push_back(camera.camera_id() + "#" + std::to_string(k));
        if (isatty(STDERR_FILENO)) ShowProgress("taking board images", k + 1, o->count);
      }
      if (isatty(STDERR_FILENO)) std::cerr << "\n";
    }
    const CameraCalibrationResult result = CalibrateCamera(images, names, board, o->calibration);
    if (!result.ok) {
      std::cerr << "cadinspect: calibration failed: " << result.message << "\n";
      return 1;
    }
    Json per_image = Json::array();
    for (const CalibrationImage& image : result.images) {
      Json entry = {{"image", image.name}, {"found", image.found}};
      if (image.found) entry["rms_px"] = image.rms_px;
      per_image.push_back(entry);
    }
    const Json json = {{"format", kCameraCalibrationFormat},
                       {"camera", CameraToJson(result.camera)},
                       {"rms_px", result.rms_px},
                       {"board", {{"inner_x", board.inner_x}, {"inner_y", board.inner_y}, {"square_mm", board.square_mm}}},
                       {"images_used", result.used},
                       {"images", per_image}};
    WriteJsonFile(o->out, json);
    const Camera& c = result.camera;
    std::cout << "wrote " << o->out << ": fx " << c.fx() << " fy " << c.fy() << " cx " << c.cx() << " cy " << c.cy()
              << ", RMS " << result.rms_px << " px over " << result.used << " of " << result.images.size() << " images\n";
    return 0;
  };
}

}  // namespace cadinspect::app
