// Procedural test assemblies: a base plate with inspectable elements (L- and
// U-brackets, bolts, clips, standoffs) and context parts (ribs, covers). Deterministic
// for a seed and fast (milliseconds), so tests and the demo build them instead of
// shipping files.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "cadinspect/geometry/assembly.h"

namespace cadinspect {

enum class ElementKind { kLBracket, kUBracket, kBolt, kClip, kStandoff };
std::string ToString(ElementKind kind);

struct SampleAssemblyOptions {
  std::uint64_t seed = 1;         // picks element kinds, slots, rotations
  int elements = 8;               // inspectable elements (at most slots_x * slots_y)
  int slots_x = 4;                // grid of element slots over the plate
  int slots_y = 3;
  double plate_length_mm = 240;   // along x
  double plate_width_mm = 180;    // along y
  double plate_thickness_mm = 8;
  int ribs = 2;                   // context ribs along the plate's long edges
  bool cover = true;              // a context cover block in one corner slot
  int curve_segments = 24;        // facets of round features (bolts, standoffs)

  void Check() const;
};

// The world frame: plate top face at z = 0, plate centred on the origin, +z up.
Assembly MakeSampleAssembly(const SampleAssemblyOptions& options = {});

// The mesh of one element kind in its own frame (standing on z = 0, centred in x-y).
// `variant` 0 is the nominal part; 1 is a plausible wrong part of the same kind (a
// shorter bolt, a thinner bracket...), for wrong_part defects.
std::shared_ptr<const Mesh> MakeElementMesh(ElementKind kind, int variant = 0,
                                            int curve_segments = 24);

// The element kind a sample part was made as, from its name ("bolt_2" -> kBolt).
bool ElementKindFromPartName(const std::string& name, ElementKind* kind);

}  // namespace cadinspect
