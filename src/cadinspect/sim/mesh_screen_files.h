// Mesh screens on disk: one binary STL per screen and a pore list, pores.json
// ("cadinspect.pore-list/1"):
//   {"format": "cadinspect.pore-list/1",
//    "screens": [{"name": "top", "mesh": "top.stl"}, ...],        // mesh paths relative to the file
//    "pores": [{"id": 0, "screen": "top", "centre": [x, y, z], "axis": [x, y, z], "area_mm2": 0.283}, ...],
//    "clogged": [ids]}                                             // optional: the print's truth
// Pore ids must be 0..n-1 in order; axes point to the side the camera inspects.
//
// Read back, the pore of each triangle is found from the geometry: the nearest pore
// centre of its screen (within 0.75 of the median spacing between pores), and the top
// face is the assigned triangles facing along their pore's axis on its positive side.
#pragma once

#include <filesystem>
#include <set>

#include "cadinspect/sim/mesh_screens.h"

namespace cadinspect {

inline constexpr const char* kPoreListFormat = "cadinspect.pore-list/1";

// Writes <folder>/<screen>.stl and <folder>/pores.json (atomically); `clogged` is stored
// when not empty.
void WriteMeshScreenFiles(const MeshScreenModel& model, const std::filesystem::path& folder,
                          const std::set<int>& clogged = {});

struct MeshScreenFiles {
  MeshScreenModel model;
  std::set<int> clogged;  // the file's "clogged", empty when absent
};
// InputError naming the file and key for a bad format, a mesh that cannot be read, a
// pore with a bad id, screen, axis or area.
MeshScreenFiles ReadMeshScreenFiles(const std::filesystem::path& pores_json);

}  // namespace cadinspect
