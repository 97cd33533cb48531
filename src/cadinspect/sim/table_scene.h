// Table scenes for locating parts (paper 001): CAD parts lying on a table at random
// positions and orientations, upright as in the paper, and beyond it fallen over onto a
// side or touching each other. The world frame is the table's: z up, the table top at
// z = 0, the origin at its centre.
//
// Also the paper's two automotive parts (its figure 9), made procedurally: part B is a
// housing with a pocket, part A an insert that fits into it. Both are asymmetric, so
// every orientation is distinct, and their tops carry bosses and ribs for the eye-in-hand
// camera's features.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"

namespace cadinspect {

Mesh MakeLocatePartA();  // the insert: an L-shaped block 80 x 50 x 25 mm with bosses and a rib
Mesh MakeLocatePartB();  // the housing: 134 x 74 x 40 mm, a pocket for A, a notch and an ear

struct TableModel {
  std::string name;
  std::shared_ptr<const Mesh> mesh;  // bottom at z = 0 in its own frame when upright
  Material material;
};

// Parts A and B with their materials.
std::vector<TableModel> LocateSampleModels();

enum class Resting { kUpright, kFallen };

struct TablePlacement {
  int model = 0;            // index into the models
  double x_mm = 0, y_mm = 0;  // where its origin's vertical projection lands on the table
  double angle_rad = 0;     // rotation about the table's z
  Resting resting = Resting::kUpright;
  int side = 0;             // kFallen: which side lies on the table, 0..3 (+x, -x, +y, -y of the part)
};

struct TableOptions {
  double width_mm = 700;      // along x
  double depth_mm = 500;      // along y
  double thickness_mm = 30;
  Material material = {0.5, 0.05, 10};  // matte grey top

  void Check() const;
};

struct TableScene {
  Assembly assembly;                    // part 0 is the table, then one part per placement
  std::vector<int> model_of_object;     // per placement: its model
  std::vector<Rigid3> world_from_object;  // per placement: the exact pose
  TableOptions table;
};

// The pose of a model resting on the table: turned onto its side when fallen, the lowest
// point on z = 0, turned by angle_rad about z, its origin over (x, y).
Rigid3 RestingPose(const Mesh& mesh, const TablePlacement& placement);

// InputError("<scene>", ...) for a model index out of range.
TableScene MakeTableScene(const std::vector<TableModel>& models, const std::vector<TablePlacement>& placements,
                          const TableOptions& table = {});

struct RandomTableOptions {
  std::uint64_t seed = 1;
  std::vector<int> models;    // one object per entry (a model index); empty: one of each model
  double fallen_share = 0.0;  // probability that an object lies on a side
  bool touching = false;      // the second object is pushed against the first (gap touch_gap_mm)
  double touch_gap_mm = 0.5;
  double min_gap_mm = 30;     // otherwise objects' footprints keep at least this apart
  double margin_mm = 60;      // from the table's edge
  double region_x_mm = 300;   // objects land within this centred region of the table
  double region_y_mm = 250;

  void Check() const;
};

// Random, non-overlapping placements (InputError when they cannot be found).
std::vector<TablePlacement> RandomPlacements(const std::vector<TableModel>& models, const RandomTableOptions& options,
                                             const TableOptions& table = {});

}  // namespace cadinspect
