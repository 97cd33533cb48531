// Scoring a located scene against its truth (../shared/FORMATS.md, "Recorded locating
// scene"): an object is found when a recognised object of its model lies within ADD-S
// of less than `max_add_s_share` (10 %) of the model's diameter of the true pose (the
// BOP benchmark's symmetric-aware criterion: the mean distance from each model point at
// the found pose to the nearest model point at the true pose); a recognised object that
// matches no true object is a false recognition.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/localize/model_database.h"

namespace cadinspect {

inline constexpr const char* kLocateTruthFormat = "cadinspect.locate_truth/1";

struct LocateTruthObject {
  std::string model;          // as truth.json names it: a file name ("cube.stl") or a model name
  Rigid3 sensor_from_object;  // "cam_from_object" (or the simulator's "sensor_from_object")
};
// truth.json; InputError naming the file and the key.
std::vector<LocateTruthObject> ReadLocateTruth(const std::filesystem::path& path);

// The model a truth entry names: "cube.stl", "models/cube.stl" and "cube" all name "cube".
std::string TruthModelName(const std::string& model);

struct LocatedForScoring {
  std::string model;          // the recognised model's name
  Rigid3 sensor_from_object;
};

struct ScoredObject {
  std::string model;
  bool found = false;
  double add_s_mm = 0;        // of the nearest recognised object of its model (infinity: none)
  double diameter_mm = 0;
  int located = -1;           // index into the located objects of that nearest one
};

struct LocateScore {
  std::vector<ScoredObject> objects;  // one per true object, in truth order
  int false_recognitions = 0;         // recognised objects that are no true object
  std::vector<int> false_indices;     // their indices into the located objects
  int found() const;
};

struct LocateScoreOptions {
  double max_add_s_share = 0.1;  // of the model's diameter
  double sample_mm = 2.0;        // the model's surface points for ADD-S, this far apart
};

// The model's diameter: the largest distance between two of its vertices.
double ModelDiameterMm(const Mesh& mesh);

// ADD-S (mm) of `found` against `truth` over `points` (the model's, in its own frame).
double AddSDistanceMm(const std::vector<Eigen::Vector3f>& points, const Rigid3& found, const Rigid3& truth);

// `meshes` by model name (every true object's model must be there: InputError otherwise).
LocateScore ScoreLocate(const std::vector<LocateTruthObject>& truth, const std::vector<LocatedForScoring>& located,
                        const std::vector<NamedMesh>& meshes, const LocateScoreOptions& options = {});

}  // namespace cadinspect
