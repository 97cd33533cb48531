// cadinspect locate: locating parts with a 3D then a 2D camera (paper 001).
//   --cloud F | --depth F --intrinsics F, with --model F ...: the 3D stage on a recorded
//     scene (recorded_scene.h) -> result.json with each object's model and pose;
//   --simulate 1|2|3: the paper's experiments on the simulated cell;
//   --write-sample: one simulated scene written as a recording, to try the first.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <optional>
#include <set>

#include "commands.h"
#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/locate/experiments.h"
#include "cadinspect/locate/locate_scoring.h"
#include "cadinspect/locate/recorded_scene.h"
#include "cadinspect/report/locate_report.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {
namespace {

namespace fs = std::filesystem;

struct Options {
  int simulate = 0, runs = 10, assemblies = 10;
  std::uint64_t seed = 1;
  std::string cloud, depth, intrinsics, sensor_pose, database, truth, units = "mm";
  std::vector<std::string> models;
  double max_range_mm = 3000, height_mm = 300;
  bool write_sample = false;
  double fallen_share = 0;
  std::string out;
  bool overwrite = false;
};

Json PointJson(const Eigen::Vector3d& p) { return Json::array({p.x(), p.y(), p.z()}); }

int RunSimulate(const Options& o);

int RunRecorded(const Options& o) {
  if (o.models.empty()) throw InputError("<option>", "--model", "expected at least one CAD model (STL, OBJ, PLY or STEP)");
  double millimetres_per_unit = 1;
  if (o.units == "m") millimetres_per_unit = 1000;
  else if (o.units != "mm") throw InputError("<option>", "--units", "expected mm or m, got '" + o.units + "'");
  RecordedLocateOptions options;
  options.table.max_range_mm = o.max_range_mm;
  options.table.above_mm = o.height_mm;
  options.Check();
  // Inputs first: every error before any work.
  std::vector<NamedMesh> meshes;
  std::set<std::string> names;
  for (const std::string& file : o.models) {
    const std::string name = fs::path(file).stem().string();
    if (!names.insert(name).second)
      throw InputError(file, "", "expected a model name (the file's stem) not given twice: '" + name + "'");
    meshes.push_back({name, ReadMesh(file)});
  }
  PointCloud cloud;
  std::optional<Rigid3> world_from_sensor;
  std::optional<Camera> depth_camera;  // with --depth: for the report's depth image
  cv::Mat depth_mm;
  Json input = {{"models", o.models}};
  if (!o.cloud.empty()) {
    if (!o.intrinsics.empty()) throw InputError("<option>", "--intrinsics", "expected only with --depth");
    cloud = ReadSceneCloud(o.cloud, millimetres_per_unit);
    input["cloud"] = o.cloud;
    input["units"] = o.units;
  } else {
    if (o.intrinsics.empty()) throw InputError("<option>", "--intrinsics", "expected the depth camera's JSON with --depth");
    if (o.units != "mm") throw InputError("<option>", "--units", "expected only with --cloud (a depth PNG's unit is depth_unit_mm)");
    const DepthCameraFile sensor = ReadDepthCameraJson(o.intrinsics);
    depth_mm = ReadDepthImageMm(o.depth, sensor);
    cloud = DepthImageToCloud(depth_mm, sensor, o.depth);
    depth_camera = sensor.camera;
    world_from_sensor = sensor.world_from_sensor;
    input["depth"] = o.depth;
    input["intrinsics"] = o.intrinsics;
  }
  if (!o.sensor_pose.empty()) {
    if (world_from_sensor) throw InputError(o.sensor_pose, "", "expected one sensor pose: " + o.intrinsics + " has world_from_sensor already");
    world_from_sensor = ParsePose(JsonNode::Load(o.sensor_pose)["world_from_sensor"]);
    input["sensor_pose"] = o.sensor_pose;
  }
  std::vector<LocateTruthObject> truth;
  if (!o.truth.empty()) {
    truth = ReadLocateTruth(o.truth);
    for (const LocateTruthObject& t : truth)
      if (!names.count(TruthModelName(t.model)))
        throw InputError(o.truth, "objects.model", "expected one of the --model files, got '" + t.model + "'");
    input["truth"] = o.truth;
  }
  ModelDatabase database;
  if (!o.database.empty() && fs::exists(o.database)) {
    database = ReadModelDatabase(o.database);
    CheckModels(database, meshes, o.database);
    input["database"] = o.database;
  }
  PrepareOutputFolder(o.out, o.overwrite);

  const auto start = std::chrono::steady_clock::now();
  const auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  if (database.models.empty()) {
    database = BuildModelDatabase(meshes);
    if (!o.database.empty()) {
      WriteModelDatabase(database, o.database);
      input["database_written"] = o.database;
    }
  }
  const double database_s = seconds();
  const RecordedLocateResult r = LocateInRecordedScene(cloud, world_from_sensor, database, meshes, options);

  Json objects = Json::array();
  int recognised = 0;
  for (std::size_t i = 0; i < r.detection.objects.size(); ++i) {
    const DetectedObject& d = r.detection.objects[i];
    recognised += d.recognised;
    // A recognised object names its model; any other cluster is "unknown", with the
    // reason (its outcome and message) and, when a model was fitted, that model's best
    // pose and figures.
    Json object = {{"model", d.recognised ? d.name : std::string("unknown")},
                   {"recognised", d.recognised},
                   {"outcome", d.outcome},
                   {"message", d.message},
                   {"cluster", d.cluster},
                   {"points", d.points},
                   {"centroid_in_world_mm", PointJson(r.table.world_from_table * d.centroid)}};
    if (d.model >= 0) {
      if (!d.recognised) object["best_model"] = d.name;
      object["world_from_object"] = PoseToJson(r.world_from_object[i]);
      object["sensor_from_object"] = PoseToJson(r.sensor_from_object[i]);
      object["rms_mm"] = d.rms_mm;
      object["scene_explained"] = d.scene_explained;
      object["model_explained"] = d.model_explained;
      object["fitness"] = std::min(d.scene_explained, d.model_explained);
    }
    objects.push_back(object);
  }
  Json table = {{"found", r.table.found}, {"message", r.table.message}, {"points_in_range", r.table.points_in_range},
                {"inliers", r.table.inliers}};
  if (r.table.found) {
    table["world_from_table"] = PoseToJson(r.table.world_from_table);
    table["crop_min_mm"] = PointJson(r.table.crop_in_table.min().cast<double>());
    table["crop_max_mm"] = PointJson(r.table.crop_in_table.max().cast<double>());
    table["noise_mm"] = r.detection.noise_mm;
  }
  std::map<std::string, double> stages = r.detection.seconds;
  stages["table frame"] = r.table_seconds;
  Json stage_seconds = Json::object();
  for (const auto& [stage, s] : stages) stage_seconds[stage] = s;
  const double total_s = seconds();
  // Against the truth (FORMATS.md's scoring), in the sensor's frame.
  Json scoring;
  LocateScore score;
  if (!o.truth.empty()) {
    std::vector<LocatedForScoring> located;
    std::vector<std::size_t> located_index;  // into the detection's objects
    for (std::size_t i = 0; i < r.detection.objects.size(); ++i)
      if (r.detection.objects[i].recognised) {
        located.push_back({r.detection.objects[i].name, r.sensor_from_object[i]});
        located_index.push_back(i);
      }
    score = ScoreLocate(truth, located, meshes);
    Json scored = Json::array();
    for (const ScoredObject& t : score.objects) {
      Json j = {{"model", t.model}, {"found", t.found}, {"diameter_mm", t.diameter_mm}};
      if (t.located >= 0) {
        j["add_s_mm"] = t.add_s_mm;
        j["object"] = static_cast<int>(located_index[static_cast<std::size_t>(t.located)]);
      }
      scored.push_back(j);
    }
    Json false_objects = Json::array();
    for (const int k : score.false_indices) false_objects.push_back(static_cast<int>(located_index[static_cast<std::size_t>(k)]));
    scoring = {{"truth", o.truth}, {"criterion", "ADD-S < 10 % of the model's diameter"}, {"objects", scored},
               {"found", score.found()}, {"false_recognitions", score.false_recognitions}, {"false_objects", false_objects}};
  }
  const Json summary = {{"table_found", r.table.found},
                        {"scene_points", static_cast<int>(cloud.size())},
                        {"clusters", r.detection.clusters},
                        {"objects", static_cast<int>(objects.size())},
                        {"recognised", recognised},
                        {"not_recognised", static_cast<int>(objects.size()) - recognised},
                        {"database_seconds", database_s},
                        {"seconds", total_s},
                        {"stage_seconds", stage_seconds}};
  const fs::path out(o.out);
  Json result = {{"format", "cadinspect.locate/1"},
                 {"input", input},
                 {"world_from_sensor", PoseToJson(r.world_from_sensor)},
                 {"table", table},
                 {"objects", objects},
                 {"summary", summary}};
  if (!o.truth.empty()) result["scoring"] = scoring;
  WriteJsonFile(out / "result.json", result);
  LocateReportInput report;
  report.title = "cadinspect locate: " + (o.depth.empty() ? o.cloud : o.depth);
  report.result = &r;
  report.meshes = &meshes;
  report.stage_seconds = stages;
  report.stage_seconds["model database"] = database_s;
  report.camera = depth_camera;
  report.depth_mm = depth_mm;
  WriteLocateReport(out / "report.html", report);
  if (!r.table.found) {
    std::cout << "locate: " << r.table.message << "; nothing located\n";
  } else {
    std::cout << "locate: " << r.table.message << "\n";
    for (std::size_t i = 0; i < r.detection.objects.size(); ++i) {
      const DetectedObject& d = r.detection.objects[i];
      // At its pose when a model was fitted, else at its points' centroid.
      const Eigen::Vector3d t =
          d.model >= 0 ? r.world_from_object[i].translation() : r.table.world_from_table * d.centroid;
      std::cout << std::fixed << std::setprecision(1) << "  object " << i << ": " << (d.recognised ? d.name : "unknown")
                << " at (" << t.x() << ", " << t.y() << ", " << t.z() << ") mm; " << d.message << "\n";
    }
    std::cout << "locate: " << recognised << " of " << objects.size() << " objects recognised, " << r.detection.clusters
              << " clusters";
  }
  std::cout << std::fixed << std::setprecision(1) << " (" << total_s << " s)\n";
  if (!o.truth.empty()) {
    std::cout << "truth: " << score.found() << " of " << score.objects.size() << " found (ADD-S < 10 % of the diameter), "
              << score.false_recognitions << " false recognitions\n";
    for (const ScoredObject& t : score.objects) {
      std::cout << "  " << t.model << ": ";
      if (t.located < 0)
        std::cout << "not recognised";
      else
        std::cout << (t.found ? "found" : "missed") << ", ADD-S " << std::setprecision(1) << t.add_s_mm << " mm ("
                  << std::setprecision(1) << 100 * t.add_s_mm / t.diameter_mm << " % of " << std::setprecision(0)
                  << t.diameter_mm << " mm)";
      std::cout << "\n";
    }
  }
  std::cout << "wrote " << (out / "result.json").string() << ", report.html\n";
  return 0;
}

}  // namespace

Action RegisterLocate(CLI::App& app) {
  auto o = std::make_shared<Options>();
  app.add_option("--cloud", o->cloud, "a recorded scene: point cloud (PCD or PLY, x y z) from the depth camera")
      ->check(CLI::ExistingFile);
  app.add_option("--units", o->units, "--cloud's unit: mm or m (PCL's clouds are in metres)")->capture_default_str();
  app.add_option("--depth", o->depth, "a recorded scene: 16-bit depth PNG (0 = no depth), with --intrinsics")
      ->check(CLI::ExistingFile);
  app.add_option("--intrinsics", o->intrinsics, "the depth camera's JSON (cadinspect.depth_camera/1, docs/LOCATING.md)");
  app.add_option("--model", o->models, "a CAD model to look for (STL, OBJ, PLY or STEP, mm); repeat for each");
  app.add_option("--sensor-pose", o->sensor_pose,
                 "JSON with world_from_sensor (16 numbers): report poses in that world (default: the sensor's frame)");
  app.add_option("--truth", o->truth,
                 "truth.json (cadinspect.locate_truth/1): score the objects found (ADD-S, false recognitions)")
      ->check(CLI::ExistingFile);
  app.add_option("--database", o->database, "model database file: read when it exists (models checked), else built and written");
  app.add_option("--max-range", o->max_range_mm, "ignore points farther from the sensor (mm; 0: none)")->capture_default_str();
  app.add_option("--height", o->height_mm, "look for parts up to this far above the table (mm)")->capture_default_str();
  app.add_option("--simulate", o->simulate,
                 "run the paper's experiment on the simulated cell: 1 (16 grid positions x runs), 2 (0 and 90 degree "
                 "stability), 3 (random assemblies)");
  app.add_flag("--write-sample", o->write_sample,
               "write one simulated scene as a recording (depth.png, depth_camera.json, cloud.pcd, models/, truth.json) to --out");
  app.add_option("--fallen-share", o->fallen_share, "--write-sample: share of parts lying on a side")->capture_default_str();
  app.add_option("--runs", o->runs, "experiment 1: runs per grid position; 2: data points per orientation")
      ->capture_default_str();
  app.add_option("--assemblies", o->assemblies, "experiment 3: assemblies")->capture_default_str();
  app.add_option("--seed", o->seed, "seed of the placements and the sensors' noise")->capture_default_str();
  app.add_option("--out", o->out, "output folder for result.json")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  return [o]() {
    const int modes = (o->simulate != 0) + !o->cloud.empty() + !o->depth.empty() + o->write_sample;
    if (modes != 1)
      throw InputError("<option>", "--cloud/--depth/--simulate/--write-sample",
                       "expected exactly one: a recorded scene (--cloud or --depth), --simulate N or --write-sample");
    if (o->write_sample) {
      WriteSimulatedRecording(o->out, o->seed, o->fallen_share, o->overwrite);
      std::cout << "wrote a simulated recording (seed " << o->seed << ") to " << o->out
                << ": try cadinspect locate --depth " << (fs::path(o->out) / "depth.png").string() << " --intrinsics "
                << (fs::path(o->out) / "depth_camera.json").string() << " --model "
                << (fs::path(o->out) / "models" / "part_a.stl").string() << " --model "
                << (fs::path(o->out) / "models" / "part_b.stl").string() << " --out DIR\n";
      return 0;
    }
    if (o->simulate == 0) return RunRecorded(*o);
    return RunSimulate(*o);
  };
}

namespace {

int RunSimulate(const Options& o) {
  ExperimentOptions options;
  options.experiment = o.simulate;
  options.runs = o.runs;
  options.assemblies = o.assemblies;
  options.seed = o.seed;
  options.Check();
  PrepareOutputFolder(o.out, o.overwrite);
  const ExperimentResult r = RunLocateExperiment(options);
  Json records = Json::array();
  for (const ExperimentRecord& rec : r.records)
    records.push_back({{"model", rec.model},
                       {"position", rec.position},
                       {"run", rec.run},
                       {"true_x_mm", rec.true_x_mm},
                       {"true_y_mm", rec.true_y_mm},
                       {"true_angle_deg", rec.true_angle_deg},
                       {"recognised", rec.recognised},
                       {"refined", rec.refined},
                       {"rough_dx_mm", rec.rough_dx_mm},
                       {"rough_dy_mm", rec.rough_dy_mm},
                       {"rough_error_mm", rec.rough_error_mm},
                       {"refined_error_mm", rec.refined_error_mm},
                       {"refined_error_deg", rec.refined_error_deg},
                       {"measured_angle_deg", std::isfinite(rec.measured_angle_deg) ? Json(rec.measured_angle_deg) : Json(nullptr)}});
  Json spread = Json::object();
  for (const auto& [name, value] : r.angle_spread_deg) spread[name] = std::isfinite(value) ? Json(value) : Json(nullptr);
  const Json summary = {{"experiment", r.experiment},
                        {"rough_max_error_mm", r.rough_max_error_mm},
                        {"refined_max_error_mm", r.refined_max_error_mm},
                        {"refined_max_error_deg", r.refined_max_error_deg},
                        {"missed", r.missed},
                        {"assemblies_succeeded", r.assemblies_succeeded},
                        {"assemblies_total", r.assemblies_total},
                        {"angle_spread_deg", spread},
                        {"seconds", r.seconds}};
  const std::filesystem::path out(o.out);
  WriteJsonFile(out / "result.json", {{"format", "cadinspect.locate/1"}, {"summary", summary}, {"records", records}});
  std::cout << std::fixed << std::setprecision(3) << "locate: experiment " << r.experiment << ", "
            << r.records.size() << " objects located (" << r.missed << " missed); rough max " << r.rough_max_error_mm
            << " mm; refined max " << r.refined_max_error_mm << " mm, " << r.refined_max_error_deg << " deg";
  if (r.experiment == 3) std::cout << "; assemblies " << r.assemblies_succeeded << " of " << r.assemblies_total;
  for (const auto& [name, value] : r.angle_spread_deg) std::cout << "; spread " << name << ": " << value << " deg";
  std::cout << std::setprecision(1) << " (" << r.seconds << " s)\nwrote " << (out / "result.json").string() << "\n";
  return 0;
}

}  // namespace

}  // namespace cadinspect::app
