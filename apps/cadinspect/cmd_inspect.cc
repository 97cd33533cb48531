#include <unistd.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <iostream>

#include "commands.h"
#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/inspect/assembly/result_json.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/report/history.h"
#include "cadinspect/report/overlay.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect::app {
namespace {

// Local time as ISO 8601 with its UTC offset, e.g. 2026-12-12T13:50:00+0000.
std::string NowIso8601() {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  char buffer[64];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%S%z", &local);
  return buffer;
}

}  // namespace

void ShowProgress(const std::string& what, int done, int total) {
  if (total <= 0) {
    std::cerr << "\r" << what << " " << done << std::flush;
    return;
  }
  const int width = 30, filled = width * std::clamp(done, 0, total) / total;
  std::cerr << "\r" << what << " [" << std::string(static_cast<std::size_t>(filled), '#')
            << std::string(static_cast<std::size_t>(width - filled), ' ') << "] " << done << "/" << total << std::flush;
}

void AddInspectionOptions(CLI::App& app, AssemblyInspectionOptions* o, bool decision_option) {
  if (decision_option) {
    const std::map<std::string, DecisionRule> rules = {{"acontrario", DecisionRule::kAContrario},
                                                       {"paper", DecisionRule::kPaper}};
    app.add_option("--decision", o->decision, "decision rule: acontrario (default) or paper (the baseline)")
        ->transform(CLI::CheckedTransformer(rules))
        ->default_str("acontrario");
  }
  app.add_option("--nfa", o->log10_nfa, "a contrario: log10 of the number of false alarms below which support is significant")->capture_default_str();
  app.add_option("--min-share", o->min_support_share, "a contrario: share of the outline supported beyond chance for ok")->capture_default_str();
  app.add_option("--k-sigma", o->evidence.k_sigma, "a contrario: an edge's gradient above this many noise levels")->capture_default_str();
  app.add_option("--support-px", o->evidence.search_px, "a contrario: an edge this far along the normal supports an edgelet, px")->capture_default_str();
  app.add_option("--orientation-tol", o->evidence.orientation_tolerance_deg, "a contrario: gradient vs normal, degrees")->capture_default_str();
  app.add_option("--tolerance-mm", o->tolerance_mm, "default element position tolerance, mm (assembly.json may set its own)")->capture_default_str();
  app.add_option("--tolerance-deg", o->tolerance_deg, "default element angle tolerance, degrees")->capture_default_str();
  app.add_flag("!--no-element-pose", o->element_pose.enabled, "a contrario: do not measure the elements' own poses");
  app.add_flag("!--no-pose-search", o->element_pose.global_search, "a contrario: measure poses from the nominal start only");
  app.add_option("--matched-th", o->matched_th, "weighted matched ratio needed for ok")->capture_default_str();
  app.add_option("--similarity-th", o->similarity_th, "shape similarity (0..1) needed for ok")->capture_default_str();
  app.add_option("--min-considered", o->min_considered, "considered edgelets needed to inspect in a view")->capture_default_str();
  app.add_option("--canny-low", o->canny.low_threshold, "Canny t_l")->capture_default_str();
  app.add_option("--canny-high", o->canny.high_threshold, "Canny t_h")->capture_default_str();
  app.add_option("--search", o->match.search_half_length_px, "search line half length, px")->capture_default_str();
  app.add_option("--theta", o->match.max_orientation_deg, "θ_th: largest gradient orientation difference, degrees")->capture_default_str();
  app.add_option("--crease", o->edgelets.crease_angle_deg, "dihedral angle of a CAD crease, degrees")->capture_default_str();
  app.add_option("--spacing-px", o->edgelet_spacing_px, "edgelet spacing in the image, px (0: every 'spacing' mm)")->capture_default_str();
  app.add_option("--sigma", o->match.weight_sigma_px, "Gaussian weight of a match's distance, px")->capture_default_str();
  app.add_flag("--expected-contrast", o->expected_contrast,
               "consider only edgelets that show an edge in the CAD rendered at the refined pose");
  app.add_option("--refine-levels", o->refine.pyramid_levels,
                 "edge pyramid levels of the pose refinement (3-4 for a robot's centimetre errors)")->capture_default_str();
  app.add_option("--refine-max-mm", o->refine.max_translation_mm, "largest accepted pose correction, mm")->capture_default_str();
  app.add_option("--refine-max-deg", o->refine.max_rotation_deg, "largest accepted pose correction, degrees")->capture_default_str();
  app.add_flag("!--no-refine", o->refine.enabled, "do not refine the believed poses on the context's edges");
  app.add_flag("!--every-exposure", o->choose_exposure,
               "bracketed views (v03_e1, v03_e2, ...): count every exposure as a view, instead of choosing per "
               "element the one whose grey levels around its edges spread widest");
  app.add_flag("--refine-all-parts", o->refine.all_parts, "refine the pose on every part's edges, not only the context's");
  app.add_flag("!--no-silhouettes", o->silhouettes, "no silhouette edgelets");
}

Action RegisterInspect(CLI::App& app) {
  struct Options {
    std::string dataset, out, history, serial;
    bool overwrite = false;
    AssemblyInspectionOptions inspection;
  };
  auto o = std::make_shared<Options>();
  app.add_option("dataset", o->dataset, "dataset folder (FORMATS.md)")->required();
  app.add_option("--out", o->out, "output folder for result.json, report.html and edgelets_<view>.png")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  app.add_option("--history", o->history, "SQLite database to append the run to (created when absent)");
  app.add_option("--serial", o->serial, "serial number of the inspected assembly, stored with --history");
  AddInspectionOptions(app, &o->inspection, true);
  return [o]() {
    if (!o->serial.empty() && o->history.empty()) throw InputError("<options>", "--serial", "--history FILE to store it in");
    const Dataset dataset = ReadDataset(o->dataset);
    PrepareOutputFolder(o->out, o->overwrite);
    const AssemblyInspector inspector(dataset.assembly, o->inspection);
    const bool terminal = isatty(STDERR_FILENO);
    const AssemblyInspectionResult result = inspector.InspectDataset(dataset, [&](int done, int total) {
      if (!terminal || total < 2) return;
      ShowProgress("inspecting", done, total);
      if (done == total) std::cerr << "\n";
    });
    WriteJsonFile(std::filesystem::path(o->out) / "result.json", ResultToJson(result, o->inspection));
    const std::string timestamp = NowIso8601();
    ReportOptions report;
    report.timestamp = timestamp;
    WriteAssemblyReport(std::filesystem::path(o->out) / "report.html", result, dataset, o->inspection, report);
    if (!o->history.empty())
      AppendToHistory(o->history, result, std::filesystem::absolute(o->dataset).lexically_normal().string(), o->serial,
                      timestamp);
    for (std::size_t v = 0; v < dataset.views.views.size(); ++v) {
      std::vector<const ElementView*> views;
      for (const ElementResult& e : result.elements) views.push_back(&e.views[v]);
      const View& view = dataset.views.views[v];
      WriteImage(std::filesystem::path(o->out) / ("edgelets_" + view.id + ".png"), DrawEdgelets(dataset.LoadImage(view), views));
    }
    int nok = 0, uninspectable = 0;
    for (const ElementResult& e : result.elements) {
      nok += e.decision == Decision::kNok;
      uninspectable += e.decision == Decision::kUninspectable;
      std::cout << "  " << e.name << ": " << ToString(e.decision);
      if (o->inspection.decision == DecisionRule::kPaper)
        std::cout << " (matched " << e.matched_ratio << ", similarity " << e.similarity << ", " << e.inspectable_views
                  << " view(s))\n";
      else
        std::cout << (e.reason.empty() ? "" : " " + e.reason) << ": " << e.explanation << "\n";
    }
    std::cout << result.elements.size() << " elements: " << nok << " nok, " << uninspectable
              << " uninspectable; wrote " << o->out << "/result.json and " << o->out << "/report.html";
    if (!o->history.empty()) std::cout << "; appended the run to " << o->history;
    std::cout << "\n";
    return 0;
  };
}

}  // namespace cadinspect::app
