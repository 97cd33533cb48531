// The three experiments of paper 001 §4 on the simulated cell (parts A and B, the
// Kinect-like depth camera behind the table, the eye-in-hand webcam):
//   1: each part at 16 grid positions (5 cm apart) x `runs`, at a random angle: the
//      rough (3D) and refined (2D) errors, as Tables 1-4;
//   2: each part at 0 and 90 degrees: `runs` data points, each the mean angle of 10
//      top-view measurements (new images), their min-max spread, as Tables 5-6;
//   3: `assemblies` random placements of both parts: an assembly succeeds when both
//      refined poses are within 1 mm and 1 degree.
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "cadinspect/locate/locate.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/table_scene.h"

namespace cadinspect {

// The simulated cell: a table scene, the Kinect-like depth camera behind the table
// (1.1 m from its centre, 40 degrees down) and its cloud, the eye-in-hand webcam
// (1920 x 1080, f = 1400 px).
Camera CellWebcam();
Rigid3 CellDepthCamFromWorld();
struct SimulatedCell {
  TableScene scene;
  cv::Mat depth;     // the depth camera's image (CV_32F mm, 0 = lost), pose CellDepthCamFromWorld
  PointCloud cloud;  // that image as a cloud, in the world
  std::unique_ptr<SimCamera> eye;
  std::uint64_t shots = 0;
  SimulatedCell(const std::vector<TableModel>& models, const std::vector<TablePlacement>& placements, std::uint64_t seed);
  LocateResult Locate(const PartLocator& locator);  // each capture a new noise shot
};
std::vector<LocateModel> ToLocateModels(const std::vector<TableModel>& models);

struct ExperimentOptions {
  int experiment = 3;
  int runs = 10;        // experiment 1: runs per grid position; 2: data points per orientation
  int assemblies = 10;  // experiment 3
  std::uint64_t seed = 1;
  LocateOptions locate;
  void Check() const;  // InputError("<options>", ...)
};

struct ExperimentRecord {
  std::string model;
  int position = -1, run = 0;  // grid position (1), orientation 0/90 (2), assembly (3)
  double true_x_mm = 0, true_y_mm = 0, true_angle_deg = 0;
  bool recognised = false, refined = false;
  double rough_dx_mm = 0, rough_dy_mm = 0, rough_error_mm = 0;
  double refined_error_mm = 0, refined_error_deg = 0;
  double measured_angle_deg = std::numeric_limits<double>::quiet_NaN();  // experiment 2 only
};

struct ExperimentResult {
  int experiment = 0;
  std::vector<ExperimentRecord> records;
  double rough_max_error_mm = 0, refined_max_error_mm = 0, refined_max_error_deg = 0;
  int missed = 0;  // objects not recognised or not refined
  int assemblies_succeeded = 0, assemblies_total = 0;
  std::vector<std::pair<std::string, double>> angle_spread_deg;  // experiment 2: "part_a 0" -> max - min
  double seconds = 0;
};

ExperimentResult RunLocateExperiment(const ExperimentOptions& options);

// A simulated cell's scene written as a recorded one (docs/LOCATING.md), to try and test
// `cadinspect locate --cloud / --depth`: depth.png + depth_camera.json (without the
// sensor's pose), cloud.pcd (the same in the sensor's frame, mm), models/<name>.stl and
// truth.json ("cadinspect.locate_truth/1": per object its model, sensor_from_object and
// world_from_object). Parts A and B at random places (RandomPlacements with the seed and
// fallen_share). The folder must be new or empty (PrepareOutputFolder).
void WriteSimulatedRecording(const std::filesystem::path& folder, std::uint64_t seed, double fallen_share = 0,
                             bool overwrite = false);

}  // namespace cadinspect
