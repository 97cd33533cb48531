// Turntable surface inspection outputs (issue 7): result.json and report.html.
//
// result.json ("cadinspect.turntable_result/1"): per sequence the calibration, the part
// pose, the surfaces (window, lambda, counts), the defects found (surface, centroid on
// the CAD in part coordinates, area, length, points) and every abnormal point's position
// on the CAD; with a truth, the evaluation (per defect recall of ours and of the
// single-shot baseline, false defects, calibration and pose errors, the lambda table);
// and a `summary` over all sequences: per defect recall and baseline_recall,
// false_defects and baseline false_defects, per-stage seconds.
// report.html: one self-contained page: the summary; per sequence the defect map (a
// frame with abnormal points red, the true defects' cells outlined), transition plots
// like the paper's figure 5 (abnormal points red, their neighbours grey) and the
// precision/recall-versus-lambda table like its table 1.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/turntable/turntable_inspection.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kTurntableResultFormat = "cadinspect.turntable_result/1";

struct TurntableRun {
  TurntableSequence sequence;
  TurntableInspectionResult result;
  std::optional<TurntableTruth> truth;
  std::optional<TurntableEvaluation> evaluation;
};

Json TurntableRunsToJson(const std::vector<TurntableRun>& runs);

// The page; reads one frame per sequence for its defect map. InputError for an image
// that cannot be read.
std::string TurntableReportHtml(const std::vector<TurntableRun>& runs, const std::string& title);
// Writes the page atomically.
void WriteTurntableReport(const std::filesystem::path& path, const std::vector<TurntableRun>& runs,
                          const std::string& title);

}  // namespace cadinspect
