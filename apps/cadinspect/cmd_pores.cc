// cadinspect pores: the RoboCam loop (paper 003) on a generated mold in the simulated
// station: plan, move with the arm's error, rectify, render, inspect, aggregate.
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/inspect/pores/robocam.h"
#include "cadinspect/report/pore_report.h"
#include "cadinspect/sim/mesh_screen_files.h"
#include "cadinspect/sim/pore_station.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterPores(CLI::App& app) {
  struct Options {
    std::string sample = "b", shape, loop = "robocam", out, pore_list, printed, export_folder, pnp_method = "keyframe";
    double width = 40, height = 40, radius = 60, focal = 3000;
    std::vector<double> translation_error = {9, 22}, rotation_error = {0.2, 1.0};
    std::uint64_t seed = 1;
    CloggingOptions clogging;
    PoreStationOptions station;
    bool overwrite = false;
  };
  auto o = std::make_shared<Options>();
  app.add_option("--sample", o->sample, "a: the five-screen mold (~13,000 pores); b: the flat screen (~5,800)")
      ->capture_default_str();
  app.add_option("--shape", o->shape, "instead of a sample, one screen: flat, cylinder or saddle");
  app.add_option("--width", o->width, "with --shape: width, mm")->capture_default_str();
  app.add_option("--height", o->height, "with --shape: height, mm")->capture_default_str();
  app.add_option("--radius", o->radius, "with --shape cylinder or saddle: radius, mm")->capture_default_str();
  app.add_option("--pore-list", o->pore_list,
                 "instead of a generated mold, screens from files: a pores.json (docs/PORES.md) with its STL meshes");
  app.add_option("--printed", o->printed,
                 "with --pore-list: the pores.json of the mold as printed (its meshes are imaged; its \"clogged\" "
                 "is the truth); default: the --pore-list mold, unclogged");
  app.add_option("--export", o->export_folder,
                 "write the generated mold as files: DIR/nominal/ and DIR/printed/ (pores.json + STL), then inspect");
  app.add_option("--loop", o->loop, "robocam, digital_only, exhaustive_grid or offline_blocks")->capture_default_str();
  app.add_option("--pnp-method", o->pnp_method,
                 "model-based PnP: keyframe (keyframes kept per pose, patch alignment) or render_rounds (the paper's "
                 "render and AKAZE match per round)")
      ->capture_default_str();
  app.add_option("--singles", o->clogging.singles, "isolated clogged pores")->capture_default_str();
  app.add_option("--clusters", o->clogging.clusters, "clusters of clogged pores")->capture_default_str();
  app.add_option("--cluster-size", o->clogging.cluster_size, "pores per cluster")->capture_default_str();
  app.add_option("--focal", o->focal, "focal length of the 2104 x 1560 camera, px (3000: a 140 x 104 mm view at 200 mm)")
      ->capture_default_str();
  app.add_option("--translation-error", o->translation_error,
                 "the arm's position error over the workspace: smallest and largest, mm (the paper's profile: 9 22)")
      ->expected(2)
      ->capture_default_str();
  app.add_option("--rotation-error", o->rotation_error,
                 "the arm's orientation error over the workspace: smallest and largest, degrees")
      ->expected(2)
      ->capture_default_str();
  app.add_option("--seed", o->seed, "seed of the mold, the clogging and the noise")->capture_default_str();
  app.add_option("--out", o->out, "output folder for result.json and report.html")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  return [o]() {
    if (!(o->focal >= 500 && o->focal <= 50000)) throw InputError("<options>", "--focal", "expected 500..50000 px");
    if (!(o->translation_error[0] >= 0 && o->translation_error[1] >= o->translation_error[0] && o->translation_error[1] <= 200))
      throw InputError("<options>", "--translation-error", "expected 0 <= smallest <= largest <= 200 mm");
    if (!(o->rotation_error[0] >= 0 && o->rotation_error[1] >= o->rotation_error[0] && o->rotation_error[1] < 30))
      throw InputError("<options>", "--rotation-error", "expected 0 <= smallest <= largest < 30 degrees");
    o->station.positioner.min_translation_error_mm = o->translation_error[0];
    o->station.positioner.max_translation_error_mm = o->translation_error[1];
    o->station.positioner.min_rotation_error_deg = o->rotation_error[0];
    o->station.positioner.max_rotation_error_deg = o->rotation_error[1];
    o->station.Check();
    RoboCamOptions options;
    options.loop = ParsePoreLoop(o->loop);
    options.pnp.method = ParseModelPnpMethod(o->pnp_method);
    if (o->pore_list.empty() && !o->printed.empty())
      throw InputError("<options>", "--printed", "expected with --pore-list");
    if (!o->pore_list.empty() && (!o->shape.empty() || !o->export_folder.empty()))
      throw InputError("<options>", "--pore-list", "expected without --shape and --export");
    std::vector<ScreenOptions> screens;
    if (!o->shape.empty()) {
      ScreenOptions s;
      if (o->shape == "flat") s.shape = ScreenShape::kFlat;
      else if (o->shape == "cylinder") s.shape = ScreenShape::kCylinder;
      else if (o->shape == "saddle") s.shape = ScreenShape::kSaddle;
      else throw InputError("<options>", "--shape", "expected flat, cylinder or saddle");
      s.name = o->shape;
      s.width_mm = o->width;
      s.height_mm = o->height;
      s.radius_mm = o->radius;
      s.seed = o->seed;
      screens.push_back(s);
    } else if (o->sample == "a" || o->sample == "A") {
      screens = SampleAScreens(o->seed);
    } else if (o->sample == "b" || o->sample == "B") {
      screens = SampleBScreens(o->seed);
    } else {
      throw InputError("<options>", "--sample", "expected a or b");
    }
    o->clogging.seed = o->seed;
    o->station.seed = o->seed;
    MeshScreenModel nominal, printed;
    std::set<int> clogged;
    if (!o->pore_list.empty()) {
      // Read both before writing anything.
      MeshScreenFiles read = ReadMeshScreenFiles(o->pore_list);
      if (!o->printed.empty()) {
        MeshScreenFiles truth = ReadMeshScreenFiles(o->printed);
        if (truth.model.pores.size() != read.model.pores.size())
          throw InputError(o->printed, "pores", "expected the same pores as --pore-list");
        printed = std::move(truth.model);
        clogged = std::move(truth.clogged);
      } else {
        printed = read.model;
      }
      nominal = std::move(read.model);
      PrepareOutputFolder(o->out, o->overwrite);
    } else {
      PrepareOutputFolder(o->out, o->overwrite);
      nominal = MakeMeshScreenModel(screens);
      clogged = ChooseCloggedPores(nominal, o->clogging);
      printed = MakeMeshScreenModel(screens, clogged);
      if (!o->export_folder.empty()) {
        CheckOutputFolder(o->export_folder, o->overwrite);
        WriteMeshScreenFiles(nominal, std::filesystem::path(o->export_folder) / "nominal");
        WriteMeshScreenFiles(printed, std::filesystem::path(o->export_folder) / "printed", clogged);
      }
    }
    std::cout << "pores: " << nominal.assembly.parts.size() << " screen(s), " << nominal.pores.size() << " pores, "
              << nominal.TriangleCount() << " triangles; " << clogged.size() << " clogged in the simulated print\n";
    const Camera default_camera = RoboCamCamera();
    const Camera camera = Camera::Pinhole(default_camera.width(), default_camera.height(), o->focal, o->focal,
                                          default_camera.cx(), default_camera.cy());
    const PoreStation station(printed, camera, o->station);
    const RoboCamResult result =
        RunRoboCam(nominal, camera, [&](const Rigid3& pose) { return station.Capture(pose).image; }, options);
    const std::filesystem::path out(o->out);
    WriteJsonFile(out / "result.json", PoreResultToJson(result, nominal, clogged));
    WritePoreReport(out / "report.html", result, nominal, clogged, "Pore inspection: " + nominal.assembly.name);
    const PoreScore score = ScoreAgainstTruth(result.pores, clogged);
    std::cout << std::fixed << std::setprecision(4) << "  " << ToString(result.loop) << ": " << result.iterations
              << " poses, " << result.captures << " images; coverage " << result.coverage << " (pores "
              << result.pore_coverage << "); recall " << score.recall << ", precision " << score.precision << " (TP "
              << score.tp << ", FP " << score.fp << ", FN " << score.fn << ")\n";
    {
      double overlap = 0, distance = 0;
      int poses = 0, located = 0;
      for (const CoveragePlan& plan : result.screens)
        for (const CoveragePose& pose : plan.poses) overlap += pose.window_overlap, ++poses;
      for (const RoboCamImage& image : result.images)
        if (image.pnp_ok) distance += PlannedToEstimatedMm(image), ++located;
      std::cout << std::setprecision(3) << "  mean overlap with the planned window " << (poses ? overlap / poses : 0)
                << "; mean distance planned to estimated pose " << (located ? distance / located : 0) << " mm\n";
    }
    for (const auto& [stage, seconds] : result.seconds)
      std::cout << std::setprecision(2) << "  " << stage << " " << seconds << " s\n";
    std::cout << "wrote " << (out / "result.json").string() << " and " << (out / "report.html").string() << "\n";
    return 0;
  };
}

}  // namespace cadinspect::app
