// cadinspect lens: headlamp lens inspection (paper 004): plans the sensor poses on the
// lens CAD (constraints, quality matrix, genetic algorithm beside greedy and ILP),
// simulates the station's uniform and stripe images (or reads recorded lens datasets),
// builds the aspect images, segments and judges each lens by its guideline; result.json
// and report.html.
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/inspect/lens/fuzzy_resolution.h"
#include "cadinspect/lens/lens_dataset.h"
#include "cadinspect/lens/simulate.h"
#include "cadinspect/report/lens_report.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterLens(CLI::App& app) {
  struct Options {
    bool simulate = false, overwrite = false, no_ilp = false;
    int write_dataset = -1;
    std::vector<std::string> datasets;
    std::string out;
    std::string guideline = std::string(CADINSPECT_DATA_DIR) + "/lens/guideline.json";
    std::string rules = std::string(CADINSPECT_DATA_DIR) + "/lens/resolution_rules.json";
    LensSetupOptions setup;
    LensSimulationOptions simulation;
  };
  auto o = std::make_shared<Options>();
  app.add_flag("--simulate", o->simulate, "plan the procedural lens, simulate lenses on the station and inspect them");
  app.add_option("--dataset", o->datasets, "a recorded lens folder (lens.json, docs/LENS.md); repeatable");
  app.add_option("--lenses", o->simulation.lenses, "with --simulate: lenses (clean, below the limits, above, in turn)")
      ->capture_default_str();
  app.add_option("--seed", o->simulation.seed, "with --simulate: the defects' seed")->capture_default_str();
  app.add_option("--noise", o->simulation.station.noise_sigma, "with --simulate: sensor noise, grey levels")
      ->capture_default_str();
  app.add_option("--write-dataset", o->write_dataset,
                 "with --simulate: also write lens number LENS (0 = the first) as a dataset folder, OUT/dataset/lens_LENS");
  app.add_option("--guideline", o->guideline, "the inspection guideline (cadinspect.lens_guideline/1)")->capture_default_str();
  app.add_option("--rules", o->rules, "the fuzzy rules turning the guideline into resolution (cadinspect.lens_rules/1)")
      ->capture_default_str();
  app.add_option("--length", o->setup.lens.length_mm, "lens length, mm")->capture_default_str();
  app.add_option("--width", o->setup.lens.width_mm, "lens width, mm")->capture_default_str();
  app.add_option("--element", o->setup.lens.element_mm, "planning element size, mm")->capture_default_str();
  app.add_option("--max-view-angle", o->setup.constraints.max_view_angle_deg,
                 "viewing angle constraint: line of sight to surface normal, degrees")
      ->capture_default_str();
  app.add_option("--population", o->setup.plan.genetic.population, "genetic algorithm: population")->capture_default_str();
  app.add_option("--generations", o->setup.plan.genetic.generations, "genetic algorithm: generations")
      ->capture_default_str();
  app.add_option("--w1", o->setup.plan.genetic.w1, "fitness weight of the number of views (eq. 6)")->capture_default_str();
  app.add_option("--w2", o->setup.plan.genetic.w2, "fitness weight of the uncovered area (eq. 6)")->capture_default_str();
  app.add_option("--plan-seed", o->setup.plan.genetic.seed, "genetic algorithm seed")->capture_default_str();
  app.add_flag("--no-ilp", o->no_ilp, "do not solve the ILP bound (GLPK)");
  app.add_option("--min-contrast", o->simulation.inspection.segmentation.min_contrast,
                 "segmentation: least grey-level distance of the threshold from the background peak")
      ->capture_default_str();
  app.add_option("--out", o->out, "output folder for result.json and report.html")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  return [o]() {
    if (o->simulate == !o->datasets.empty()) {
      throw InputError("<options>", "--simulate", "expected either --simulate or --dataset");
    }
    if (!o->simulate && o->write_dataset >= 0) throw InputError("<options>", "--write-dataset", "expected with --simulate");
    if (o->write_dataset >= o->simulation.lenses) {
      throw InputError("<options>", "--write-dataset", "expected a lens number below --lenses");
    }
    o->setup.plan.run_ilp = !o->no_ilp;
    o->setup.Check();
    o->simulation.Check();
    const LensGuideline guideline = ReadLensGuideline(o->guideline);
    const FuzzyResolutionSystem rules = ReadFuzzyRules(o->rules);
    std::vector<LensDataset> datasets;  // read before anything is written
    for (const std::string& folder : o->datasets) datasets.push_back(ReadLensDataset(folder));
    const std::filesystem::path out(o->out);
    PrepareOutputFolder(out, o->overwrite);
    std::vector<LensRun> runs;
    std::cout << std::fixed << std::setprecision(3);
    if (o->simulate) {
      std::cout << "planning the lens (" << o->setup.lens.length_mm << " x " << o->setup.lens.width_mm << " mm)\n"
                << std::flush;
      const LensSetup setup = PlanLens(o->setup, guideline, rules);
      const LensPlan& plan = setup.plan;
      std::cout << "plan: " << plan.views.size() << " views (genetic algorithm, N = " << plan.genetic.control_genes
                << "), greedy " << plan.greedy_views << ", ILP bound "
                << (plan.ilp_views >= 0 ? std::to_string(plan.ilp_views) : "-") << " (" << plan.ilp_status << "); "
                << plan.uncovered.size() << " of " << setup.lens.elements.size() << " elements uncovered; "
                << setup.seconds << " s\n"
                << std::flush;
      const std::vector<SimulatedLens> lenses =
          SimulateLenses(setup, guideline, o->simulation, [](const SimulatedLens& lens) {
            const LensEvaluation& e = lens.evaluation;
            std::cout << lens.name << " (" << ToString(lens.kind) << "): "
                      << (lens.result.decision.accepted ? "accept" : "reject") << ", " << lens.result.defects.size()
                      << " defect(s) found, " << e.defects_found << " of " << e.defects_total << " true"
                      << (e.false_reject ? ", FALSE REJECT" : "") << (e.false_accept ? ", FALSE ACCEPT" : "") << "\n"
                      << std::flush;
          });
      for (const SimulatedLens& lens : lenses) {
        runs.push_back({lens.name, ToString(lens.kind), lens.result, lens.truth, lens.evaluation});
      }
      if (o->write_dataset >= 0) {
        // The lens's own noise, as SimulateLenses gave it (simulate.h).
        const SimulatedLens& lens = lenses[o->write_dataset];
        LensStationOptions station_options = o->simulation.station;
        station_options.seed = LensNoiseSeed(o->simulation.station.seed, o->write_dataset);
        LensStation station(setup.lens, setup.sensor, station_options);
        const std::vector<LensPoseGeometry> geometry = PrepareLensPoses(station, setup);
        std::vector<LensPoseImages> images;
        for (std::size_t p = 0; p < geometry.size(); ++p) {
          images.push_back(station.Acquire(geometry[p], lens.truth, static_cast<int>(p)));
        }
        WriteLensDataset(out / "dataset" / lens.name, setup.sensor, o->simulation.station.stripes,
                         MakeLensPoseSetups(setup, geometry), images, &lens.truth);
        std::cout << "wrote " << (out / "dataset" / lens.name).string() << "\n";
      }
      WriteJsonFile(out / "result.json", LensRunsToJson(&setup, plan.views, setup.sensor, guideline, runs));
      WriteLensReport(out / "report.html", &setup, plan.views, guideline, runs, "Headlamp lens inspection");
    } else {
      std::vector<ViewPose> poses;
      for (const LensDataset& dataset : datasets) {
        LensRun run;
        run.name = dataset.name;
        run.kind = "recorded";
        run.result = InspectLensDataset(dataset, guideline, o->simulation.inspection);
        if (dataset.truth) {
          run.truth = dataset.truth;
          run.evaluation = EvaluateLens(run.result, *dataset.truth, guideline);
        }
        std::cout << run.name << ": " << (run.result.decision.accepted ? "accept" : "reject") << ", "
                  << run.result.defects.size() << " defect(s) found";
        if (run.evaluation) std::cout << ", " << run.evaluation->defects_found << " of " << run.evaluation->defects_total << " true";
        std::cout << "\n";
        runs.push_back(std::move(run));
      }
      for (const LensPoseSetup& pose : datasets[0].poses) poses.push_back(pose.view);
      WriteJsonFile(out / "result.json", LensRunsToJson(nullptr, poses, datasets[0].sensor, guideline, runs));
      WriteLensReport(out / "report.html", nullptr, poses, guideline, runs, "Headlamp lens inspection");
    }
    std::cout << "wrote " << (out / "result.json").string() << " and " << (out / "report.html").string() << "\n";
    return 0;
  };
}

}  // namespace cadinspect::app
