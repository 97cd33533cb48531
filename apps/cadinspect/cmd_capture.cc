// cadinspect capture: a dataset folder from a live GenICam camera (Aravis), with the
// believed pose of each view from a plan or a robot's pose stream (issue 22).
#include <unistd.h>

#include <fstream>
#include <iostream>

#include "commands.h"
#include "cadinspect/acquire/aravis_camera.h"
#include "cadinspect/acquire/capture.h"
#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/plan/plan_json.h"
#include "cadinspect/util/error.h"

namespace cadinspect::app {

std::string AravisIdFromOption(const std::string& camera) {
  if (camera == "aravis") return "";
  if (camera.rfind("aravis:", 0) == 0 && camera.size() > 7) return camera.substr(7);
  throw InputError("<option>", "--camera", "expected aravis or aravis:ID (a device id, serial number or address), got '" + camera + "'");
}

// "auto" (0), a number of microseconds, or "" (as set: -1).
double ExposureFromOption(const std::string& exposure) {
  if (exposure.empty()) return -1;
  if (exposure == "auto") return 0;
  std::size_t used = 0;
  double us = -1;
  try {
    us = std::stod(exposure, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != exposure.size() || !(us > 0)) {
    throw InputError("<option>", "--exposure", "expected auto or microseconds > 0, got '" + exposure + "'");
  }
  return us;
}

Action RegisterCapture(CLI::App& app) {
  struct Options {
    std::string camera, plan, assembly, intrinsics, exposure, pose_from, out;
    int count = 0;
    double gain = -1;
    std::vector<double> bracket;
    AravisOptions aravis;
    CaptureOptions capture;
  };
  auto o = std::make_shared<Options>();
  app.add_option("--camera", o->camera, "aravis or aravis:ID (device id, serial number or IP address)")->required();
  app.add_option("--plan", o->plan, "plan.json: one view per planned viewpoint, at its pose unless --pose-from");
  app.add_option("--count", o->count, "or this many views (their poses from --pose-from)");
  app.add_option("--assembly", o->assembly, "the assembly the views show (assembly.json, STEP or mesh)")->required();
  app.add_option("--intrinsics", o->intrinsics, "the camera's calibration (camera.json from cadinspect calibrate, or a camera block)")
      ->required();
  app.add_option("--exposure", o->exposure, "auto or microseconds (default: as the camera is set)");
  app.add_option("--gain", o->gain, "gain, dB (default: as set)");
  app.add_option("--bracket", o->bracket, "exposures taken at every view, microseconds (views v03_e1, v03_e2, ...)")
      ->delimiter(',');
  app.add_option("--pose-from", o->pose_from, "the robot's pose per capture, one JSON line each: a file, or - for stdin");
  app.add_option("--timeout-ms", o->aravis.timeout_ms, "a frame not arriving within this is a failure")->capture_default_str();
  app.add_option("--max-failures", o->aravis.max_failures, "failed frames in a row that end acquisition")->capture_default_str();
  app.add_option("--out", o->out, "the dataset folder to write")->required();
  app.add_flag("--overwrite", o->capture.overwrite, "replace an existing dataset folder");
  return [o]() {
    if ((o->count > 0) == !o->plan.empty()) throw InputError("<option>", "--count", "expected either --plan or --count N > 0");
    o->aravis.id = AravisIdFromOption(o->camera);
    o->aravis.exposure_us = ExposureFromOption(o->exposure);
    o->aravis.gain_db = o->gain;
    o->capture.bracket_us = o->bracket;
    o->aravis.Check();
    o->capture.Check();
    const Camera camera = ReadCameraFile(o->intrinsics);
    const Assembly assembly = ReadAnyAssembly(o->assembly);
    std::vector<std::string> ids;
    std::vector<Rigid3> planned;
    if (!o->plan.empty()) {
      for (const PlanViewpoint& viewpoint : ReadPlanViewpoints(o->plan)) {
        ids.push_back(viewpoint.view.id);
        planned.push_back(viewpoint.view.cam_from_world);
      }
    } else {
      if (o->pose_from.empty()) {
        throw InputError("<option>", "--pose-from", "expected with --count: each view needs its believed pose");
      }
      for (int i = 0; i < o->count; ++i) ids.push_back((i < 10 ? "v0" : "v") + std::to_string(i));
    }
    std::ifstream file;
    std::unique_ptr<PoseStream> poses;
    if (!o->pose_from.empty()) {
      if (o->pose_from != "-") {
        file.open(o->pose_from);
        if (!file) throw InputError(o->pose_from, "", "cannot open the pose stream");
      }
      poses = std::make_unique<PoseStream>(o->pose_from == "-" ? std::cin : file, o->pose_from == "-" ? "<stdin>" : o->pose_from);
    }
    AravisCamera source(o->aravis);
    const auto pose_of = [&](int i) { return poses ? poses->Next() : planned[static_cast<std::size_t>(i)]; };
    const auto set_exposure = [&](double us) { source.SetExposure(us, 0); };  // CaptureDataset drops the settling frames
    const bool terminal = isatty(STDERR_FILENO);
    const CaptureResult result =
        CaptureDataset(source, set_exposure, assembly, camera, o->intrinsics, ids, pose_of, o->out, o->capture,
                       [terminal](int done, int total) {
                         if (terminal) ShowProgress("capturing", done, total);
                       });
    if (terminal) std::cerr << "\n";
    std::cout << "wrote " << o->out << ": " << result.views << " views from camera " << source.camera_id() << " ("
              << result.lost_frames << " incomplete frames skipped) in " << result.seconds << " s\n";
    return 0;
  };
}

}  // namespace cadinspect::app
