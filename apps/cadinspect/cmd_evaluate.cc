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

namespace {

void PrintCounts(const char* label, const Confusion& c) {
  std::cout << std::fixed << std::setprecision(4) << "  " << std::left << std::setw(8) << label << " " << c.total()
            << " elements, TP " << c.tp << " FP " << c.fp << " TN " << c.tn << " FN " << c.fn << "  accuracy "
            << c.Accuracy() << "  sensitivity " << c.Sensitivity() << "  specificity " << c.Specificity()
            << "  precision " << c.Precision() << "  F-score " << c.FScore() << "\n";
}

std::string DatasetName(const std::string& folder) {
  namespace fs = std::filesystem;
  const fs::path p = fs::path(folder).lexically_normal();
  return p.filename().string().empty() ? p.parent_path().filename().string() : p.filename().string();
}

}  // namespace

Action RegisterEvaluate(CLI::App& app) {
  struct Options {
    std::vector<std::string> datasets;
    std::string results;
    std::string decision = "acontrario";
    bool json = false;
    AssemblyInspectionOptions inspection;
  };
  auto o = std::make_shared<Options>();
  app.add_option("datasets", o->datasets, "dataset folders with truth.json")->required();
  app.add_option("--results", o->results,
                 "folder holding <dataset name>/result.json for each dataset (default: inspect each dataset now)");
  app.add_option("--decision", o->decision,
                 "decision rule: acontrario, paper, or both (each scored on the same data, side by side)")
      ->check(CLI::IsMember({"acontrario", "paper", "both"}))
      ->capture_default_str();
  app.add_flag("--json", o->json, "print the metrics as one JSON object");
  AddInspectionOptions(app, &o->inspection, false);
  return [o]() {
    namespace fs = std::filesystem;
    if (o->decision == "both" && !o->results.empty())
      throw InputError("<options>", "--decision", "both needs the inspections run now, not --results");
    std::vector<DecisionRule> rules;
    if (o->decision == "both") rules = {DecisionRule::kPaper, DecisionRule::kAContrario};
    else rules = {DecisionRuleFromString(o->decision, "--decision")};
    // Read every dataset first: a bad folder is reported before any inspection runs.
    std::vector<Dataset> datasets;
    for (const std::string& folder : o->datasets) {
      DatasetReadOptions read;
      read.read_truth = true;
      read.check_images = o->results.empty();
      datasets.push_back(ReadDataset(folder, read));
      if (!datasets.back().truth)
        throw InputError((fs::path(folder) / "truth.json").string(), "", "missing: evaluation needs truth.json");
    }
    Json by_rule = Json::object();
    for (DecisionRule rule : rules) {
      AssemblyInspectionOptions options = o->inspection;
      options.decision = rule;
      Scores total;
      Json per_dataset = Json::object();
      if (!o->json) std::cout << "decision rule: " << ToString(rule) << "\n";
      for (std::size_t d = 0; d < datasets.size(); ++d) {
        const Dataset& dataset = datasets[d];
        const std::string name = DatasetName(o->datasets[d]);
        std::map<std::string, Decision> decisions;
        std::map<std::string, std::string> reasons;
        if (!o->results.empty()) {
          decisions = ReadResultDecisions(fs::path(o->results) / name / "result.json");
        } else {
          const AssemblyInspector inspector(dataset.assembly, options);
          for (const ElementResult& e : inspector.InspectDataset(dataset).elements) {
            decisions[e.name] = e.decision;
            reasons[e.name] = e.reason;
          }
        }
        Scores scores;
        Json wrong = Json::array(), unsure = Json::array();
        for (const auto& [part, truth] : dataset.truth->parts) {
          const auto it = decisions.find(part);
          if (it == decisions.end())
            throw InputError(name + "/result.json", "parts." + part, "missing: every inspected part needs a decision");
          const bool defective = IsDefective(truth.state);
          const bool uninspectable = it->second == Decision::kUninspectable;
          const bool nok = it->second == Decision::kNok;
          scores.Add(defective, nok, uninspectable);
          const std::string why = reasons[part].empty() ? "" : " (" + reasons[part] + ")";
          if (uninspectable) unsure.push_back(part + ": " + ToString(truth.state) + why);
          else if (defective != nok) wrong.push_back(part + ": " + ToString(truth.state) + " called " + ToString(it->second) + why);
        }
        Json entry = scores.ToJson();
        entry["wrong"] = wrong;
        entry["uninspectable_parts"] = unsure;
        per_dataset[name] = entry;
        total += scores;
        if (!o->json) {
          const Confusion& c = scores.decided;
          std::cout << "  " << std::left << std::setw(26) << name << " TP " << c.tp << "  FP " << c.fp << "  TN " << c.tn
                    << "  FN " << c.fn << "  uninspectable " << scores.uninspectable;
          for (const auto& w : wrong) std::cout << "  [" << w.get<std::string>() << "]";
          for (const auto& w : unsure) std::cout << "  [uninspectable " << w.get<std::string>() << "]";
          std::cout << "\n";
        }
      }
      Json out = total.strict.ToJson();  // the strict count at the top level, as before
      out["strict"] = total.strict.ToJson();
      out["decided"] = total.decided.ToJson();
      out["uninspectable_share"] = total.UninspectableShare();
      out["uninspectable_defective"] = total.uninspectable_defective;
      out["decision_rule"] = ToString(rule);
      out["datasets"] = per_dataset;
      by_rule[ToString(rule)] = out;
      if (!o->json) {
        std::cout << "total (" << ToString(rule) << "):\n";
        PrintCounts("strict", total.strict);
        PrintCounts("decided", total.decided);
        std::cout << std::setprecision(3) << "  uninspectable " << total.uninspectable << " of " << total.total() << " ("
                  << 100 * total.UninspectableShare() << " %), of them defective " << total.uninspectable_defective
                  << "\n";
      }
    }
    if (o->json) {
      if (rules.size() == 1) {
        std::cout << by_rule[ToString(rules[0])].dump(1) << "\n";
      } else {
        Json out = by_rule[ToString(DecisionRule::kAContrario)];
        out["rules"] = by_rule;
        std::cout << out.dump(1) << "\n";
      }
    }
    return 0;
  };
}

}  // namespace cadinspect::app
