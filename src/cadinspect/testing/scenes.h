// Test scenes: assemblies made of placed meshes, one part each (part0, part1, ...).
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "cadinspect/geometry/assembly.h"

namespace cadinspect::testing {

struct PlacedMesh {
  Mesh mesh;
  Rigid3 world_from_part;
  Material material = {};
};

inline Assembly MakeScene(std::vector<PlacedMesh> placed) {
  Assembly assembly;
  assembly.name = "scene";
  for (std::size_t i = 0; i < placed.size(); ++i) {
    Part part;
    part.name = "part" + std::to_string(i);
    part.mesh = std::make_shared<const Mesh>(std::move(placed[i].mesh));
    part.world_from_part = placed[i].world_from_part;
    part.material = placed[i].material;
    assembly.AddPart(std::move(part));
  }
  return assembly;
}

}  // namespace cadinspect::testing
