#include <unistd.h>

#include <iostream>

#include "commands.h"
#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/inspect/assembly/result_json.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/report/overlay.h"
#include "cadinspect/util/files.h"

namespace cadinspect::app {

void AddInspectionOptions(CLI::App& app, AssemblyInspectionOptions* o) {
  app.add_option("--matched-th", o->matched_th, "weighted matched ratio needed for ok")->capture_default_str();
  app.add_option("--similarity-th", o->similarity_th, "shape similarity (0..1) needed for ok")->capture_default_str();
  app.add_option("--min-considered", o->min_considered, "considered edgelets needed to inspect in a view")->capture_default_str();
  app.add_option("--canny-low", o->canny.low_threshold, "Canny t_l")->capture_default_str();
  app.add_option("--canny-high", o->canny.high_threshold, "Canny t_h")->capture_default_str();
  app.add_option("--search", o->match.search_half_length_px, "search line half length, px")->capture_default_str();
  app.add_option("--theta", o->match.max_orientation_deg, "θ_th: largest gradient orientation difference, degrees")->capture_default_str();
  app.add_option("--crease", o->edgelets.crease_angle_deg, "dihedral angle of a CAD crease, degrees")->capture_default_str();
  app.add_option("--spacing-px", o->edgelet_spacing_px, "edgelet spacing in the image, px (0: every 'spacing' mm)")->capture_default_str();
  app.add_flag("!--no-refine", o->refine.enabled, "do not refine the believed poses on the context's edges");
  app.add_flag("--refine-all-parts", o->refine.all_parts, "refine the pose on every part's edges, not only the context's");
  app.add_flag("!--no-silhouettes", o->silhouettes, "no silhouette edgelets");
}

Action RegisterInspect(CLI::App& app) {
  struct Options {
    std::string dataset, out;
    bool overwrite = false;
    AssemblyInspectionOptions inspection;
  };
  auto o = std::make_shared<Options>();
  app.add_option("dataset", o->dataset, "dataset folder (FORMATS.md)")->required();
  app.add_option("--out", o->out, "output folder for result.json")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  AddInspectionOptions(app, &o->inspection);
  return [o]() {
    const Dataset dataset = ReadDataset(o->dataset);
    PrepareOutputFolder(o->out, o->overwrite);
    const AssemblyInspector inspector(dataset.assembly, o->inspection);
    const bool terminal = isatty(STDERR_FILENO);
    const AssemblyInspectionResult result = inspector.InspectDataset(dataset, [&](int done, int total) {
      if (!terminal || total < 2) return;
      const int width = 30, filled = width * done / total;
      std::cerr << "\rinspecting [" << std::string(static_cast<std::size_t>(filled), '#')
                << std::string(static_cast<std::size_t>(width - filled), ' ') << "] " << done << "/" << total << std::flush;
      if (done == total) std::cerr << "\n";
    });
    WriteJsonFile(std::filesystem::path(o->out) / "result.json", ResultToJson(result, o->inspection));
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
      std::cout << "  " << e.name << ": " << ToString(e.decision) << " (matched " << e.matched_ratio << ", similarity "
                << e.similarity << ", " << e.inspectable_views << " view(s))\n";
    }
    std::cout << result.elements.size() << " elements: " << nok << " nok, " << uninspectable
              << " uninspectable; wrote " << o->out << "/result.json\n";
    return 0;
  };
}

}  // namespace cadinspect::app
