// Pore inspection (RoboCam) outputs: result.json and report.html.
//
// result.json ("cadinspect.pores/1"): per pore its id, screen, position, whether it was
// inspected, the decision (clogged), votes and measured area; a `summary` object with
// recall, precision, coverage (plane-C pixels), pore_coverage, iterations, captures and
// per-stage seconds, and the Union and distance-based joining scored beside the by-id
// vote; per screen the coverage after each iteration; per image the poses and figures.
// report.html: one self-contained page: the summary, coverage after each iteration,
// the detections on a map of the screens (true positive, false positive, missed, open,
// not inspected), the precision/recall of the three joining rules, and the timings.
#pragma once

#include <filesystem>
#include <optional>
#include <set>
#include <string>

#include "cadinspect/inspect/pores/robocam.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kPoresResultFormat = "cadinspect.pores/1";

// truth: the clogged pore ids when known (simulation), for the scores.
Json PoreResultToJson(const RoboCamResult& result, const MeshScreenModel& nominal,
                      const std::optional<std::set<int>>& truth);

// The map of the screens seen from above (world x right, y up), one dot per pore.
cv::Mat DrawPoreMap(const RoboCamResult& result, const MeshScreenModel& nominal,
                    const std::optional<std::set<int>>& truth, int size_px = 900);

void WritePoreReport(const std::filesystem::path& html, const RoboCamResult& result, const MeshScreenModel& nominal,
                     const std::optional<std::set<int>>& truth, const std::string& title);

}  // namespace cadinspect
