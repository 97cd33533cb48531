// Assembly: named parts placed in the world, sharing meshes. The elements under
// inspection have inspect = true; the rest is the context.
#pragma once

#include <Eigen/Geometry>

#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

// Surface appearance used by the renderer's shading (not part of FORMATS.md; stored as
// an optional "material" object in assembly.json, which other readers ignore).
struct Material {
  double albedo = 0.7;      // diffuse reflectance, 0..1
  double specular = 0.25;   // Blinn-Phong specular weight, 0..1
  double shininess = 40.0;  // Blinn-Phong exponent
};

struct Part {
  std::string name;
  std::shared_ptr<const Mesh> mesh;
  // Where the mesh came from: the path as written in assembly.json (relative to its
  // folder), or "<step file>#<product>" for a part read from STEP.
  std::string mesh_source;
  Rigid3 world_from_part;
  bool inspect = false;
  // How far the element may sit from world_from_part and still be conform (assembly.json
  // `tolerance_mm`, `tolerance_deg`); negative: the inspection's defaults (2 mm, 5 deg).
  double tolerance_mm = -1;
  double tolerance_deg = -1;
  Material material;
  // Names of the enclosing sub-assemblies, outermost first (from STEP; may be empty).
  std::vector<std::string> tree_path;
};

class Assembly {
 public:
  std::string name;
  std::vector<Part> parts;

  // Index of the part with this name, or -1.
  int FindPart(const std::string& part_name) const;
  // Checked: a caller's bug if absent.
  const Part& GetPart(const std::string& part_name) const;
  // Appends a part; InternalError for a duplicate or invalid name or a null mesh.
  void AddPart(Part part);

  Eigen::AlignedBox3d WorldBoundingBox() const;
  std::size_t TriangleCount() const;
  std::vector<int> InspectedPartIndices() const;
};

// FORMATS.md: letters, digits, '_', '-', '.'; non-empty.
bool IsValidPartName(const std::string& name);
// Replaces characters outside the allowed set with '_' (for names coming from STEP).
std::string SanitizePartName(const std::string& name);

}  // namespace cadinspect
