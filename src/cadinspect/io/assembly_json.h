// assembly.json (FORMATS.md, "cadinspect.assembly/1"): reading, validation, writing.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kAssemblyFormat = "cadinspect.assembly/1";

// One entry of "parts", validated but with the mesh not yet loaded.
struct PartEntry {
  std::string name;
  std::string mesh;  // as written: relative to the file's folder
  Rigid3 world_from_part;
  bool inspect = false;
  double tolerance_mm = -1;   // optional; negative: absent
  double tolerance_deg = -1;
  Material material;
};

struct AssemblyFile {
  std::string name;
  std::string units = "mm";
  std::vector<PartEntry> parts;
};

// Validates the document: format, units, unique valid names, safe mesh paths,
// orthonormal transforms, types. InputError naming the file and key otherwise.
AssemblyFile ParseAssemblyFile(const JsonNode& root);

// Reads assembly.json and the meshes it names (each mesh file once; parts naming the
// same file share one Mesh). A mesh that cannot be read is an InputError naming the
// part, the key and the mesh file.
Assembly ReadAssemblyJson(const std::filesystem::path& path, const MeshReadOptions& options = {});

// Reads an assembly from assembly.json, a dataset folder holding one, a STEP file, or a
// single mesh file (one inspected part named after the file).
Assembly ReadAnyAssembly(const std::filesystem::path& path, const MeshReadOptions& options = {});

// The JSON of an assembly whose part i uses mesh_paths[i] (relative paths).
Json AssemblyToJson(const Assembly& assembly, const std::vector<std::string>& mesh_paths);

// Writes folder/assembly.json and the meshes as binary STL under folder/meshes/, one file
// per distinct Mesh (shared meshes are written once). Returns the mesh path of each part.
std::vector<std::string> WriteAssemblyFolder(const Assembly& assembly,
                                             const std::filesystem::path& folder);

}  // namespace cadinspect
