#include <filesystem>
#include <iomanip>
#include <iostream>

#include "commands.h"
#include "cadinspect/eval/metrics.h"
#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/inspect/assembly/result_json.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/util/error.h"

namespace cadinspect::app {

void AddInspectionOptions(CLI::App& app, AssemblyInspectionOptions* o);

Action RegisterEvaluate(CLI::App& app) {
  struct Options {
    std::vector<std::string> datasets;
    std::string results;
    bool json = false;
    AssemblyInspectionOptions inspection;
  };
  auto o = std::make_shared<Options>();
  app.add_option("datasets", o->datasets, "dataset folders with truth.json")->required();
  app.add_option("--results", o->results,
                 "folder holding <dataset name>/result.json for each dataset (default: inspect each dataset now)");
  app.add_flag("--json", o->json, "print the metrics as one JSON object");
  AddInspectionOptions(app, &o->inspection);
  return [o]() {
    namespace fs = std::filesystem;
    Confusion total;
    Json per_dataset = Json::object();
    for (const std::string& folder : o->datasets) {
      DatasetReadOptions read;
      read.read_truth = true;
      read.check_images = o->results.empty();
      const Dataset dataset = ReadDataset(folder, read);
      if (!dataset.truth) throw InputError((fs::path(folder) / "truth.json").string(), "", "missing: evaluation needs truth.json");
      std::map<std::string, Decision> decisions;
      const std::string name = fs::path(folder).lexically_normal().filename().string().empty()
                                   ? fs::path(folder).parent_path().filename().string()
                                   : fs::path(folder).lexically_normal().filename().string();
      if (!o->results.empty()) {
        decisions = ReadResultDecisions(fs::path(o->results) / name / "result.json");
      } else {
        const AssemblyInspector inspector(dataset.assembly, o->inspection);
        for (const ElementResult& e : inspector.InspectDataset(dataset).elements) decisions[e.name] = e.decision;
      }
      Confusion confusion;
      Json wrong = Json::array();
      for (const auto& [part, truth] : dataset.truth->parts) {
        const auto it = decisions.find(part);
        if (it == decisions.end())
          throw InputError(name + "/result.json", "parts." + part, "missing: every inspected part needs a decision");
        const bool defective = IsDefective(truth.state);
        const bool nok = it->second != Decision::kOk;
        confusion.Add(defective, nok, it->second == Decision::kUninspectable);
        if (defective != nok) wrong.push_back(part + ": " + ToString(truth.state) + " called " + ToString(it->second));
      }
      Json entry = confusion.ToJson();
      entry["wrong"] = wrong;
      per_dataset[name] = entry;
      total += confusion;
      if (!o->json) {
        std::cout << std::left << std::setw(28) << name << " TP " << confusion.tp << "  FP " << confusion.fp << "  TN "
                  << confusion.tn << "  FN " << confusion.fn;
        for (const auto& w : wrong) std::cout << "  [" << w.get<std::string>() << "]";
        std::cout << "\n";
      }
    }
    if (o->json) {
      Json out = total.ToJson();
      out["datasets"] = per_dataset;
      std::cout << out.dump(1) << "\n";
    } else {
      std::cout << std::fixed << std::setprecision(4) << "total: " << total.total() << " elements, TP " << total.tp
                << " FP " << total.fp << " TN " << total.tn << " FN " << total.fn << " (uninspectable "
                << total.uninspectable << ")\n"
                << "accuracy " << total.Accuracy() << "  sensitivity " << total.Sensitivity() << "  specificity "
                << total.Specificity() << "  precision " << total.Precision() << "  recall " << total.Recall()
                << "  F-score " << total.FScore() << "\n";
    }
    return 0;
  };
}

}  // namespace cadinspect::app
