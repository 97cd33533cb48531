// cadinspect turntable: surface inspection on a rotating table under a telecentric
// camera (paper 002): simulated parts (written as sequence folders first) or recorded
// sequences, each calibrated, located, tracked and judged; result.json and report.html.
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/report/turntable_report.h"
#include "cadinspect/turntable/simulate.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterTurntable(CLI::App& app) {
  struct Options {
    std::vector<std::string> parts, sequences;
    std::string out;
    bool simulate = false, overwrite = false, write_transitions = false;
    double alpha = 1.0, calibration_step = 10.0, noise = 1.5, blur = 0, shininess_variation = 0, edge_radius = 0;
    int pixel_samples = 1;
    std::uint64_t seed = 1;
    TurntableInspectionOptions inspection;
  };
  auto o = std::make_shared<Options>();
  app.add_flag("--simulate", o->simulate,
               "simulate the issue's parts on the turntable station (written to OUT/sequences/), then inspect them");
  app.add_option("--parts", o->parts, "with --simulate: which parts (scratches, dent, clean); default all three")
      ->delimiter(',');
  app.add_option("--sequence", o->sequences, "a recorded sequence folder (turntable.json, docs/TURNTABLE.md); repeatable");
  app.add_option("--alpha", o->alpha, "with --simulate: table step between part images, degrees")->capture_default_str();
  app.add_option("--calibration-step", o->calibration_step, "with --simulate: table step between board images, degrees")
      ->capture_default_str();
  app.add_option("--noise", o->noise, "with --simulate: sensor noise, grey levels")->capture_default_str();
  app.add_option("--pixel-samples", o->pixel_samples,
                 "with --simulate: n x n light samples averaged per pixel (1: the pixel centre), so faces mix at edges")
      ->capture_default_str();
  app.add_option("--blur", o->blur, "with --simulate: optical blur, Gaussian sigma in pixels")->capture_default_str();
  app.add_option("--shininess-variation", o->shininess_variation,
                 "with --simulate: relative amplitude of the roughness's smooth change over the part (specular exponent)")
      ->capture_default_str();
  app.add_option("--edge-radius", o->edge_radius,
                 "with --simulate: convex edges shaded as rounded with this radius, mm (0: sharp)")
      ->capture_default_str();
  app.add_option("--border-px", o->inspection.tracking.border_px,
                 "a grid point's cell takes only pixels this far inside its own surface in the rendered part (0: the "
                 "paper's whole cell)")
      ->capture_default_str();
  app.add_option("--seed", o->seed, "with --simulate: placement, colour pattern and noise")->capture_default_str();
  app.add_option("--lambda", o->inspection.discrimination.lambda,
                 "a fixed threshold on the distance to the centroid (eq. 5 units); 0: set from each surface's spread")
      ->capture_default_str();
  app.add_option("--lambda-mads", o->inspection.discrimination.lambda_mads,
                 "with --lambda 0: lambda = median + this * 1.4826 MAD of the surface's distances")
      ->capture_default_str();
  app.add_option("--sigma", o->inspection.discrimination.sigma_frames, "Gaussian smoothing along the turn, frames (eq. 4)")
      ->capture_default_str();
  app.add_option("--spacing", o->inspection.grid.spacing_mm, "grid point spacing on the surfaces, mm")->capture_default_str();
  app.add_option("--edge-break", o->inspection.edge_break_mm,
                 "the part's edges are rounded or chamfered this far into each face (the drawing's edge break), mm; "
                 "grid points keep this much further from the edges (0: the CAD's sharp edges)")
      ->capture_default_str();
  app.add_option("--min-defect-points", o->inspection.min_defect_points, "smaller clusters of abnormal points are no defect")
      ->capture_default_str();
  app.add_option("--defect-peak-lambdas", o->inspection.defect_peak_lambdas,
                 "a cluster of abnormal points is a defect only when one of its points lies this many lambdas out; "
                 "its other points join it above lambda (1: the paper's rule, every cluster)")
      ->capture_default_str();
  app.add_option("--out", o->out, "output folder for result.json and report.html")->required();
  app.add_flag("--write-transitions", o->write_transitions,
               "also write OUT/<sequence>_transitions.csv: per grid point its surface, lattice place, position, "
               "status, distance, lambda and grey value in every frame (empty: not seen)");
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  return [o]() {
    if (o->simulate == !o->sequences.empty()) {
      throw InputError("<options>", "--simulate", "expected either --simulate or --sequence");
    }
    if (!o->simulate && !o->parts.empty()) throw InputError("<options>", "--parts", "expected with --simulate");
    o->inspection.grid.edge_margin_mm = o->inspection.grid.spacing_mm;
    o->inspection.Check();
    TurntableSimulationOptions simulation;
    simulation.station.angle_step_deg = o->alpha;
    simulation.station.noise_sigma = o->noise;
    simulation.station.pixel_samples = o->pixel_samples;
    simulation.station.blur_sigma_px = o->blur;
    simulation.station.shininess_variation = o->shininess_variation;
    simulation.station.edge_radius_mm = o->edge_radius;
    simulation.calibration_step_deg = o->calibration_step;
    simulation.seed = o->seed;
    simulation.Check();
    if (o->simulate && o->parts.empty()) o->parts = {"scratches", "dent", "clean"};
    for (const std::string& part : o->parts) {  // names checked before anything is written
      try {
        TurntableSampleDefects(part);
      } catch (const InputError& e) {
        throw InputError("<options>", "--parts", e.expected());
      }
    }
    // Read recorded sequences before writing anything.
    std::vector<TurntableSequence> sequences;
    for (const std::string& folder : o->sequences) sequences.push_back(ReadTurntableSequence(folder));
    const std::filesystem::path out(o->out);
    PrepareOutputFolder(out, o->overwrite);
    for (std::size_t i = 0; i < o->parts.size(); ++i) {
      TurntableSimulationOptions per_part = simulation;
      per_part.seed = simulation.seed + i;
      std::cout << "simulating " << o->parts[i] << " (" << std::lround(360 / o->alpha) << " images)\n" << std::flush;
      SimulateTurntableSequence(out / "sequences" / o->parts[i], o->parts[i], per_part);
      sequences.push_back(ReadTurntableSequence(out / "sequences" / o->parts[i]));
    }
    std::vector<TurntableRun> runs;
    bool all_ok = true;
    for (TurntableSequence& sequence : sequences) {
      TurntableRun run;
      run.result = InspectTurntable(sequence, o->inspection);
      run.truth = ReadTurntableTruth(sequence.folder);
      if (run.truth && run.result.ok) run.evaluation = EvaluateTurntable(run.result, sequence, *run.truth, o->inspection);
      run.sequence = std::move(sequence);
      const TurntableInspectionResult& r = run.result;
      std::cout << std::fixed << std::setprecision(3) << run.sequence.name << ": ";
      if (!r.ok) {
        std::cout << r.message << "\n";
        all_ok = false;
      } else {
        std::cout << r.defects.size() << " defect(s), " << r.abnormal << " abnormal of " << r.inspected
                  << " inspected points (" << r.uninspected << " not inspected); " << r.seconds.total << " s\n";
        if (run.evaluation) {
          const TurntableEvaluation& e = *run.evaluation;
          for (const TurntableDefectScore& d : e.defects) {
            std::cout << "  " << d.name << ": recall " << d.recall << " (" << d.found_points << " of " << d.truth_points
                      << " points); single shot " << d.baseline_recall << "\n";
          }
          std::cout << "  false defects " << e.false_defects << " (single shot " << e.baseline_false_defects
                    << "); calibration: magnification " << 100 * e.magnification_error << " %, axis "
                    << e.axis_error_deg << " deg, centre " << e.centre_error_px << " px; pose "
                    << e.pose_position_error_mm << " mm, " << e.pose_angle_error_deg << " deg\n";
        }
      }
      if (o->write_transitions && run.result.ok)
        WriteFileAtomically(out / (run.sequence.name + "_transitions.csv"), TransitionsCsv(run.result));
      runs.push_back(std::move(run));
    }
    WriteJsonFile(out / "result.json", TurntableRunsToJson(runs));
    WriteTurntableReport(out / "report.html", runs, "Turntable surface inspection");
    std::cout << "wrote " << (out / "result.json").string() << " and " << (out / "report.html").string() << "\n";
    return all_ok ? 0 : 1;
  };
}

}  // namespace cadinspect::app
