// The locate command's report.html (issue 19): one self-contained page.
//   - The scene as the sensor saw it: its depth image (near bright, far dark, no depth
//     black) with each cluster's points coloured by its outcome (recognised: green;
//     unknown before any matching, as cut by the work area, floating or too tall: red;
//     matched but unknown, as a poor fit or not resting: orange), each fitted model's
//     surface drawn at its pose (recognised: white, an unknown cluster's best model:
//     yellow), every cluster numbered as result.json's objects. Without a depth image
//     (a cloud), the same from above the table.
//   - The objects: model or "unknown", the outcome and its reason, the two fit figures,
//     the position; the table; the stage times.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/locate/recorded_scene.h"

namespace cadinspect {

struct LocateReportInput {
  std::string title;
  const RecordedLocateResult* result = nullptr;
  const std::vector<NamedMesh>* meshes = nullptr;  // by the database's model index
  std::optional<Camera> camera;                    // the depth camera, with depth_mm
  cv::Mat depth_mm;                                // CV_32F, 0 = no depth (the sensor's image)
  std::map<std::string, double> stage_seconds;
};

// The scene image described above (BGR).
cv::Mat DrawLocateScene(const LocateReportInput& input);
std::string LocateReportHtml(const LocateReportInput& input);
void WriteLocateReport(const std::filesystem::path& path, const LocateReportInput& input);  // atomically

}  // namespace cadinspect
