// Reading STEP assemblies through OpenCASCADE's XCAF: every leaf instance of the
// assembly tree becomes a Part, placed in the world (mm) by its accumulated location,
// with the tessellated mesh of its prototype shared between all its instances.
#pragma once

#include <filesystem>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/mesh.h"

namespace cadinspect {

struct StepReadOptions {
  // Maximum distance (mm) between the tessellation and the exact surface.
  double chordal_tolerance_mm = 0.05;
  // Maximum angle (degrees) between the normals of neighbouring facets.
  double angular_tolerance_deg = 10;
  // Value of Part::inspect for every part read.
  bool inspect_all = true;
  // Name parts after their instance (assembly usage) name instead of their product.
  bool use_instance_names = false;
  // Welding of the per-face triangulations into one mesh per prototype; faces are
  // triangulated separately, so a small tolerance joins their shared edges.
  MeshBuildOptions build{.weld_tolerance_mm = 1e-4, .min_triangle_area_mm2 = 1e-12};

  // InternalError naming the bad field.
  void Check() const;
};

// Reads the assembly tree of a STEP file. Part names are the sanitized product names
// (or instance names, see the options); a name used by several parts is numbered
// name_1, name_2, ... in the order of the tree. Part::tree_path holds the (sanitized)
// instance names of the enclosing sub-assemblies below the root, outermost first;
// Part::mesh_source is "<file>#<product name>". The assembly is named after the root
// product when the file has a single root, after the file's stem otherwise.
// InputError naming the file when it cannot be read, has no shape, a placement is not
// rigid, or a prototype has no triangle after tessellation.
Assembly ReadStepAssembly(const std::filesystem::path& path, const StepReadOptions& options = {});

}  // namespace cadinspect
