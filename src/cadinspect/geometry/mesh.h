// Mesh: an indexed triangle mesh with welded vertices, in part coordinates (mm).
// Immutable once built; parts share meshes through std::shared_ptr<const Mesh>.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

using Triangle = std::array<std::uint32_t, 3>;

struct MeshBuildOptions {
  // Vertices closer than this (mm) are merged; 0 merges only bit-identical positions
  // (what STL exporters write for shared corners).
  double weld_tolerance_mm = 0.0;
  // Triangles with an area below this (mm^2) are dropped as degenerate and counted.
  double min_triangle_area_mm2 = 1e-12;
};

class Mesh {
 public:
  Mesh() = default;

  // From indexed data. Drops degenerate triangles (repeated index or area below the
  // option) and unreferenced vertices. InputError(source, "", ...) when indices are out of
  // range, coordinates are not finite, or no triangle is left ("empty or degenerate
  // mesh").
  static Mesh FromIndexed(std::vector<Eigen::Vector3f> vertices, std::vector<Triangle> triangles,
                          const std::string& source, const MeshBuildOptions& options = {});
  // From a triangle soup (3 corners per triangle), welding equal corners.
  static Mesh FromSoup(const std::vector<Eigen::Vector3f>& corners, const std::string& source,
                       const MeshBuildOptions& options = {});

  const std::vector<Eigen::Vector3f>& vertices() const { return vertices_; }
  const std::vector<Triangle>& triangles() const { return triangles_; }
  // Unit normals, right-hand rule on the corner order (outwards for a CCW-outside mesh).
  const std::vector<Eigen::Vector3f>& face_normals() const { return face_normals_; }
  const Eigen::AlignedBox3d& bounding_box() const { return bounding_box_; }
  double area() const { return area_; }
  std::size_t dropped_degenerate() const { return dropped_degenerate_; }
  std::size_t triangle_count() const { return triangles_.size(); }
  std::size_t vertex_count() const { return vertices_.size(); }
  bool empty() const { return triangles_.empty(); }
  // Number of edges used by exactly one triangle (0 for a closed surface).
  std::size_t CountBoundaryEdges() const;
  // Signed volume (positive for an outward-oriented closed surface).
  double SignedVolume() const;

  // Vertex coordinates mapped through `to_from_part`.
  Mesh Transformed(const Rigid3& to_from_part) const;

 private:
  void ComputeDerived();

  std::vector<Eigen::Vector3f> vertices_;
  std::vector<Triangle> triangles_;
  std::vector<Eigen::Vector3f> face_normals_;
  Eigen::AlignedBox3d bounding_box_;
  double area_ = 0.0;
  std::size_t dropped_degenerate_ = 0;
};

// Concatenates meshes, each placed by its transform, into one (no welding across them).
Mesh MergeMeshes(const std::vector<std::pair<const Mesh*, Rigid3>>& placed,
                 const std::string& source);

}  // namespace cadinspect
