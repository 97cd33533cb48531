// Segmentation of a mesh into regions of faces with similar normals (paper 003, RoboCam
// §4: "divide the object into several mesh screens; each mesh screen consists of
// multiple 3D faces with similar normal vector directions").
//
// Region growing over edge-adjacent triangles. Seeds are taken in order of decreasing
// triangle area (ties: lowest index), each seed an unassigned triangle; a region grows
// breadth-first (neighbours in triangle-index order) and takes in an unassigned
// edge-neighbour when the neighbour's normal is within `max_angle_deg` of the region's
// reference normal:
//  - kRunningMean (default): the region's area-weighted mean normal so far. A region
//    holds faces whose normals stay within the angle of their common mean: a flat
//    plate, or a curved strip bending by up to about twice the angle in all.
//  - kSeed: the seed's normal (every face within the angle of the seed's).
//  - kNeighbour: the normal of the triangle it is reached from (the dihedral angle at
//    the shared edge): smooth surfaces of any total bend stay one region and only
//    creases split (a whole cylinder's side is one region).
// Edges used by more than two triangles connect all of them. Growing is deterministic
// (no hashing; the result depends only on the mesh and the options).
//
// Regions with an area below `min_region_area_mm2` are then merged into the
// edge-adjacent region they share the longest boundary with (kMerge; smallest regions
// first, ties to the lower region id; a small region with no neighbour is dropped) or
// dropped (kDrop: their triangles get region -1). Ids are then renumbered 0..n-1 in seed
// order (the region of the largest seed triangle first).
#pragma once

#include <Eigen/Core>

#include <vector>

#include "cadinspect/geometry/mesh.h"

namespace cadinspect {

struct SegmentationOptions {
  enum class Reference { kRunningMean, kSeed, kNeighbour };
  enum class SmallRegions { kMerge, kDrop };

  // A neighbour joins when its normal is within this angle (degrees, 0..180) of the
  // reference normal.
  double max_angle_deg = 30.0;
  // What the neighbour's normal is compared with (see the file comment).
  Reference reference = Reference::kRunningMean;
  // Regions with less area (mm^2) are merged or dropped; 0 keeps every region.
  double min_region_area_mm2 = 0.0;
  // What happens to the small regions.
  SmallRegions small_regions = SmallRegions::kMerge;

  // InputError("<options>", field, ...) naming the bad field.
  void Check() const;
};

struct MeshRegion {
  std::vector<int> triangles;  // ascending triangle indices
  double area_mm2 = 0.0;
  // Area-weighted mean of the face normals, normalised (zero when they cancel, as for
  // a closed surface).
  Eigen::Vector3d mean_normal = Eigen::Vector3d::Zero();
  int seed = -1;  // the triangle the region grew from
};

struct SegmentationResult {
  // Per triangle: its region, -1 for triangles of dropped regions.
  std::vector<int> region_of_triangle;
  std::vector<MeshRegion> regions;
  int grown_regions = 0;    // regions before merging / dropping
  int merged_regions = 0;   // small regions merged into a neighbour
  int dropped_regions = 0;  // small regions dropped
  double dropped_area_mm2 = 0.0;
};

SegmentationResult SegmentMesh(const Mesh& mesh, const SegmentationOptions& options = {});

// The edge-adjacency of a mesh in CSR form: the neighbours of triangle t are
// neighbours[offsets[t] .. offsets[t + 1]), ascending, each with the length of the
// shared edge (mm). Non-manifold edges connect every pair of their triangles.
struct TriangleAdjacency {
  std::vector<int> offsets;
  std::vector<int> neighbours;
  std::vector<float> shared_edge_mm;
};
TriangleAdjacency BuildTriangleAdjacency(const Mesh& mesh);

}  // namespace cadinspect
