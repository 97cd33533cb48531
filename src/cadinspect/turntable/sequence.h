// A recorded turntable sequence on disk (docs/TURNTABLE.md, "Sequence folder"): the
// part's CAD, the calibration board's images over a turn, the part's images over a turn,
// and, for evaluation only, the truth. The simulated station writes the same folders,
// so a simulated run and a recorded one go through the same reader.
//
//   <sequence>/
//     turntable.json   what follows                                      (required)
//     part.stl         the CAD mesh (any mesh format ReadMesh takes)     (required)
//     calibration/     board images                                     (required)
//     frames/          part images                                      (required)
//     truth.json       the simulator's truth, never read by inspection    (optional)
#pragma once

#include <Eigen/Core>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/inspect/surface/turntable_calibration.h"
#include "cadinspect/sim/turntable.h"

namespace cadinspect {

struct TurntableImage {
  double angle_deg = 0;         // table angle, counter-clockwise seen from above
  std::filesystem::path image;  // absolute (resolved inside the folder)
};

struct TurntableSequence {
  std::filesystem::path folder;
  std::string name;
  std::filesystem::path mesh_path;
  std::shared_ptr<const Mesh> part;
  Rigid3 table_from_rest;  // how the part lies: its frame's z = 0 is on the table for identity
  // Where the robot put it (the pose search starts here): x, y (mm), theta (degrees).
  double guess_x_mm = 0, guess_y_mm = 0, guess_theta_deg = 0;
  int width = 0, height = 0;  // every image's size
  CheckerboardSpec board;
  std::vector<TurntableImage> calibration;
  std::vector<TurntableImage> frames;
};

// The simulator's truth (evaluation only).
struct TurntableTruth {
  double fx = 0;  // px/mm
  Rigid3 cam_from_table;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
  Rigid3 table_from_part;  // at table angle 0
  std::vector<TurntableDefect> defects;
};

// InputError naming turntable.json and the key (or the image/mesh file) for anything
// missing or malformed: a path leaving the folder, an image of the wrong size, angles
// that are not finite, fewer than 3 frames.
TurntableSequence ReadTurntableSequence(const std::filesystem::path& folder);
// truth.json of the folder, or nullopt when absent; InputError when malformed.
std::optional<TurntableTruth> ReadTurntableTruth(const std::filesystem::path& folder);

// Writes turntable.json (and the mesh as part.stl) for images already written under the
// folder; paths in `sequence` may be absolute inside the folder.
void WriteTurntableSequence(const TurntableSequence& sequence);
void WriteTurntableTruth(const std::filesystem::path& folder, const TurntableTruth& truth);

}  // namespace cadinspect
