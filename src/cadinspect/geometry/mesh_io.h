// Reading meshes from files (STL, OBJ, PLY through Assimp; STEP through OpenCASCADE)
// and writing binary STL. Coordinates are taken as millimetres: STL, OBJ and PLY carry
// no unit and are not rescaled; STEP is converted to millimetres by OpenCASCADE.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "cadinspect/geometry/mesh.h"

namespace cadinspect {

struct MeshReadOptions {
  // Welding and degenerate-triangle handling of the mesh built from the file (STEP
  // welds at least with StepReadOptions' default, which joins the faces' edges).
  MeshBuildOptions build;
  // STEP only: maximum distance (mm) between the tessellation and the exact surface.
  double step_chordal_tolerance_mm = 0.05;
  // STEP only: maximum angle (degrees) between the normals of neighbouring facets.
  double step_angular_tolerance_deg = 10;

  // InternalError naming the bad field.
  void Check() const;
};

// Reads a mesh, choosing the reader by the file's extension (case-insensitive): .stl
// (binary or ASCII), .obj, .ply, .step/.stp (all shapes merged into one mesh in the
// file's frame). All meshes of a scene are merged with their node transforms applied.
// InputError naming the file for an unknown extension, a missing or unreadable file, or
// a mesh with no triangle left after dropping degenerate ones.
std::shared_ptr<const Mesh> ReadMesh(const std::filesystem::path& path,
                                     const MeshReadOptions& options = {});

// Reads an STL, OBJ or PLY mesh held in memory. `extension` names the format ("stl",
// ".STL", "obj", "ply"); `source_name` is what errors name as the file. InputError as
// for ReadMesh.
std::shared_ptr<const Mesh> ReadMeshFromMemory(std::string_view bytes,
                                               const std::string& extension,
                                               const std::string& source_name,
                                               const MeshReadOptions& options = {});

// The mesh as a binary STL (little-endian, one facet per triangle with its normal).
std::string StlBinaryBytes(const Mesh& mesh);
// Writes StlBinaryBytes(mesh) atomically. RuntimeError naming the file on failure.
void WriteStlBinary(const Mesh& mesh, const std::filesystem::path& path);

}  // namespace cadinspect
