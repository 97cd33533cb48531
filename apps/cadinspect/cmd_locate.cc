// cadinspect locate: locating parts with a 3D then a 2D camera (paper 001). Today on the
// simulated cell only (--simulate 1|2|3: the paper's experiments); recorded scenes are
// not read yet (docs/LOCATING.md).
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/locate/experiments.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterLocate(CLI::App& app) {
  struct Options {
    int simulate = 0, runs = 10, assemblies = 10;
    std::uint64_t seed = 1;
    std::string out;
    bool overwrite = false;
  };
  auto o = std::make_shared<Options>();
  app.add_option("--simulate", o->simulate,
                 "run the paper's experiment on the simulated cell: 1 (16 grid positions x runs), 2 (0 and 90 degree "
                 "stability), 3 (random assemblies)")
      ->required();
  app.add_option("--runs", o->runs, "experiment 1: runs per grid position; 2: data points per orientation")
      ->capture_default_str();
  app.add_option("--assemblies", o->assemblies, "experiment 3: assemblies")->capture_default_str();
  app.add_option("--seed", o->seed, "seed of the placements and the sensors' noise")->capture_default_str();
  app.add_option("--out", o->out, "output folder for result.json")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  return [o]() {
    ExperimentOptions options;
    options.experiment = o->simulate;
    options.runs = o->runs;
    options.assemblies = o->assemblies;
    options.seed = o->seed;
    options.Check();
    PrepareOutputFolder(o->out, o->overwrite);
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
    const std::filesystem::path out(o->out);
    WriteJsonFile(out / "result.json", {{"format", "cadinspect.locate/1"}, {"summary", summary}, {"records", records}});
    std::cout << std::fixed << std::setprecision(3) << "locate: experiment " << r.experiment << ", "
              << r.records.size() << " objects located (" << r.missed << " missed); rough max " << r.rough_max_error_mm
              << " mm; refined max " << r.refined_max_error_mm << " mm, " << r.refined_max_error_deg << " deg";
    if (r.experiment == 3) std::cout << "; assemblies " << r.assemblies_succeeded << " of " << r.assemblies_total;
    for (const auto& [name, value] : r.angle_spread_deg) std::cout << "; spread " << name << ": " << value << " deg";
    std::cout << std::setprecision(1) << " (" << r.seconds << " s)\nwrote " << (out / "result.json").string() << "\n";
    return 0;
  };
}

}  // namespace cadinspect::app
