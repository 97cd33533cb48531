#include <iostream>
#include <sstream>

#include "commands.h"
#include "scene_options.h"
#include "cadinspect/camera/camera_calibration.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/sim/board_images.h"
#include "cadinspect/util/json.h"
#include "cadinspect/sim/sequence_sim.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"
#include "cadinspect/util/error.h"

namespace cadinspect::app {

Action RegisterSimulate(CLI::App& app) {
  struct Options {
    SceneOptions scene;
    std::string out;
    std::vector<std::string> defects;
    int random_missing = 0, random_misplaced = 0, random_wrong = 0;
    std::uint64_t seed = 1;
    bool robot = false, robot_tracked = false;
    double tracking_error_px = 1.5;
    double noise = 0.01, blur = 0.6, vignetting = 0.15;
    bool overwrite = false;
    int sequence = 0;
    HandheldPathOptions path;
    std::vector<std::string> occluded;
    int boards = 0;
    std::string board = "9x6:25mm";
  };
  auto o = std::make_shared<Options>();
  o->scene.Add(app, false);
  app.add_option("--out", o->out, "dataset folder to write")->required();
  app.add_option("--defect", o->defects,
                 "a defect of the true scene: NAME:missing, NAME:moved:DX,DY,DZ (mm, part frame), "
                 "NAME:turned:DEG (about the part's z), NAME:wrong");
  app.add_option("--random-missing", o->random_missing, "random missing parts")->capture_default_str();
  app.add_option("--random-misplaced", o->random_misplaced, "random misplaced parts")->capture_default_str();
  app.add_option("--random-wrong", o->random_wrong, "random wrong parts")->capture_default_str();
  app.add_option("--seed", o->seed, "seed of random defects, tracking errors and noise")->capture_default_str();
  app.add_flag("--robot", o->robot, "poses are commanded to the simulated robot (its error model) instead of tracked");
  app.add_flag("--robot-tracked", o->robot_tracked,
               "poses are commanded to the simulated robot, and the believed pose is the tracked real one");
  app.add_option("--tracking-error", o->tracking_error_px, "RMS reprojection error of believed poses, px")->capture_default_str();
  app.add_option("--noise", o->noise, "sensor noise sigma, grey 0..1")->capture_default_str();
  app.add_option("--blur", o->blur, "optical blur sigma, px")->capture_default_str();
  app.add_option("--vignetting", o->vignetting, "darkening at the corners, 0..1")->capture_default_str();
  app.add_flag("--overwrite", o->overwrite, "replace an existing dataset folder");
  app.add_option("--sequence", o->sequence,
                 "write a hand-held sequence folder of this many frames instead of a dataset (the views' first camera)");
  app.add_option("--speed", o->path.speed_deg_s, "sequence: azimuth swept around the assembly, degrees a second")
      ->capture_default_str();
  app.add_option("--shake-mm", o->path.shake_mm, "sequence: hand tremor, RMS mm per axis")->capture_default_str();
  app.add_option("--shake-deg", o->path.shake_deg, "sequence: hand tremor, RMS degrees per axis")->capture_default_str();
  app.add_option("--exposure", o->path.exposure, "sequence: exposure as a share of the frame interval (motion blur)")
      ->capture_default_str();
  app.add_option("--jerk", o->path.jerk_frames, "sequence: a frame taken during a fast jerk (heavy motion blur)");
  app.add_option("--occlude", o->occluded, "sequence: FIRST:LAST frames with a hand over most of the view");
  app.add_option("--boards", o->boards,
                 "instead of a dataset: this many chessboard images for `cadinspect calibrate` (OUT/boards/*.png, "
                 "OUT/camera_truth.json; the sample's inspection camera with radial distortion)");
  app.add_option("--board", o->board, "with --boards: inner corners and square size")->capture_default_str();
  return [o]() {
    if (o->boards > 0) {
      const ChessboardSpec board = ChessboardSpec::Parse(o->board);
      const std::filesystem::path out(o->out);
      if (std::filesystem::exists(out) && !std::filesystem::is_empty(out) && !o->overwrite)
        throw InputError(o->out, "", "output folder is not empty (use --overwrite to replace it)");
      const Camera camera = Camera::Pinhole(1280, 960, 1790, 1795, 645.2, 483.9, {-0.1, 0.04, 0, 0, 0});
      BoardImageOptions options;
      options.seed = o->seed;
      options.noise_sigma = 255 * o->noise / 2;  // --noise is for views, of 0..1 grey
      const std::vector<Rigid3> poses = BoardCalibrationPoses(camera, board, o->boards, 35, o->seed);
      std::filesystem::create_directories(out / "boards");
      for (std::size_t k = 0; k < poses.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof(name), "board_%02zu.png", k);
        WriteImage(out / "boards" / name, RenderBoardImage(camera, poses[k], board, options, static_cast<int>(k)));
      }
      WriteJsonFile(out / "camera_truth.json", Json{{"format", kCameraCalibrationFormat},
                                                    {"camera", CameraToJson(camera)},
                                                    {"noise_sigma_grey", options.noise_sigma}});
      std::cout << "wrote " << poses.size() << " board images to " << (out / "boards").string() << "\n";
      return 0;
    }
    const Assembly nominal = o->scene.LoadAssembly();
    const ViewSet planned = o->scene.LoadViews(nominal);
    std::vector<PartDefect> defects = ParseDefectList(o->defects, nominal);
    if (o->random_missing + o->random_misplaced + o->random_wrong > 0) {
      RandomDefectOptions random;
      random.seed = o->seed;
      random.missing = o->random_missing;
      random.misplaced = o->random_misplaced;
      random.wrong_part = o->random_wrong;
      for (auto& d : MakeRandomDefects(nominal, random)) defects.push_back(d);
    }
    const TrueScene scene = MakeTrueScene(nominal, defects);
    StationOptions station;
    station.seed = o->seed;
    station.camera.seed = o->seed;
    station.camera.noise_sigma = o->noise;
    station.camera.blur_sigma_px = o->blur;
    station.camera.vignetting = o->vignetting;
    station.tracking_error_px = o->tracking_error_px;
    if (o->robot && o->robot_tracked) throw InputError("<options>", "--robot/--robot-tracked", "expected at most one");
    station.pose_source = o->robot ? PoseSource::kRobot : o->robot_tracked ? PoseSource::kRobotTracked : PoseSource::kTracking;
    if (o->sequence > 0) {
      o->path.frames = o->sequence;
      o->path.seed = o->seed;
      for (const std::string& range : o->occluded) {
        int first = 0, last = 0;
        char colon = 0;
        std::istringstream in(range);
        if (!(in >> first >> colon >> last) || colon != ':' || !in.eof())
          throw InputError("<options>", "--occlude", "expected FIRST:LAST frame numbers, got \"" + range + "\"");
        o->path.occluded.push_back({first, last});
      }
      const Camera& camera = planned.cameras.begin()->second;
      const SimulatedSequence sequence = SimulateSequence(nominal, scene, camera, o->path, station.camera);
      const Rigid3 believed =
          PerturbToReprojectionError(nominal, camera, sequence.cam_from_world.front(), o->tracking_error_px, o->seed);
      WriteSequenceFolder(o->out, nominal.name, nominal, scene, sequence, o->path.fps, believed, o->overwrite);
      std::cout << "wrote " << o->out << ": a hand-held sequence of " << sequence.frames.size() << " frames of "
                << nominal.name << ", " << defects.size() << " defect(s); the first pose believed "
                << o->tracking_error_px << " px off\n";
      for (const auto& d : defects) std::cout << "  " << d.part << ": " << ToString(d.state) << " (" << d.note << ")\n";
      return 0;
    }
    const SimulatedViews simulated = SimulateViews(nominal, scene, planned, station);
    WriteDataset(o->out, nominal, simulated.views, simulated.images, simulated.truth, o->overwrite);
    std::cout << "wrote " << o->out << ": " << simulated.views.views.size() << " views of " << nominal.name
              << ", " << defects.size() << " defect(s)\n";
    for (const auto& d : defects) std::cout << "  " << d.part << ": " << ToString(d.state) << " (" << d.note << ")\n";
    for (const auto& [id, error] : simulated.truth.reprojection_error_px)
      std::cout << "  " << id << ": believed pose off by " << error << " px RMS\n";
    return 0;
  };
}

}  // namespace cadinspect::app
