// The true scene of the simulated station: the nominal CAD with what went wrong on the
// shop floor (parts missing, moved, replaced). The simulator renders the true scene;
// inspection sees only the nominal CAD. Keeping them in separate types keeps the roles
// apart.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/io/truth_json.h"

namespace cadinspect {

struct PartDefect {
  std::string part;                   // name of an inspected part
  PartState state = PartState::kMissing;
  Rigid3 part_from_moved;             // misplaced: applied in the part's own frame
  std::shared_ptr<const Mesh> replacement;  // wrong_part: the mesh actually mounted
  std::string note;
};

// What the camera sees. Not an Assembly on purpose: it must not be handed to inspection.
struct TrueScene {
  Assembly assembly;                  // as built (missing parts removed)
  std::vector<PartDefect> defects;
  // The truth.json parts entry for every inspected part of the nominal assembly.
  Truth PartsTruth(const Assembly& nominal) const;
};

// Applies defects to the nominal assembly. InputError("<defects>", part, ...) for a part
// that does not exist or a defect without what it needs.
TrueScene MakeTrueScene(const Assembly& nominal, const std::vector<PartDefect>& defects);

struct RandomDefectOptions {
  std::uint64_t seed = 1;
  int missing = 1;
  int misplaced = 1;
  int wrong_part = 1;
  double min_shift_mm = 3;   // misplaced: translation in the plate plane, or
  double max_shift_mm = 10;
  double min_turn_deg = 10;  // rotation about the part's z axis (chosen at random)
  double max_turn_deg = 90;
};

// Picks distinct inspected parts of a sample assembly and gives them defects. Wrong
// parts use the sample's variant mesh of the same kind (MakeElementMesh variant 1), or
// the part's mesh scaled by 0.7 in z for other assemblies.
std::vector<PartDefect> MakeRandomDefects(const Assembly& nominal, const RandomDefectOptions& options);

// Parses "name:missing", "name:moved:DX,DY,DZ", "name:turned:DEG", "name:wrong" items.
std::vector<PartDefect> ParseDefectList(const std::vector<std::string>& items,
                                        const Assembly& nominal);

}  // namespace cadinspect
