// Edgelets (paper 000 §4.1): short oriented pieces of the CAD's visible edges, each a
// 3D point and a unit direction in the part frame. Static edgelets lie on creases
// (edges whose dihedral angle exceeds a threshold) and open boundaries and are computed
// once per mesh. Silhouette ("dynamic") edgelets of smooth curved surfaces depend on
// the view: they lie on the smooth edges between a face turned to the camera and one
// turned away, found per view by one dot product per smooth edge.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/mesh.h"

namespace cadinspect {

struct EdgeletOptions {
  double crease_angle_deg = 40.0;  // dihedral angle (between face normals) above which an edge is a crease
  double spacing_mm = 0.5;         // distance between edgelets along an edge
  bool boundaries = true;          // edgelets on open boundaries (edges of one face)
  double min_edge_length_mm = 0.0; // edges shorter than this get no edgelet of their own
  // A crease or silhouette must continue over at least this length (mm) to be an edge an
  // image can show: chains of edges that share vertices (creases turning by at most
  // feature_turn_deg there) shorter than this are tessellation or scan noise (0: keep all).
  double min_feature_length_mm = 4.0;
  double feature_turn_deg = 45.0;

  void Check() const;  // InputError("<options>", field, ...)
};

struct Edgelet {
  Eigen::Vector3f point;      // part frame, mm
  Eigen::Vector3f direction;  // unit, along the edge
  std::uint32_t edge = 0;     // index of the mesh edge it lies on (EdgeletModel::edges)
};

// An edge of the welded mesh with the normals of the faces that share it.
struct MeshEdge {
  std::uint32_t a = 0, b = 0;        // vertex indices
  Eigen::Vector3f normal_1, normal_2;  // face normals (normal_2 == normal_1 for a boundary)
  bool boundary = false;
  bool crease = false;
};

// Static edgelets lie only on crease chains of at least min_feature_length_mm (creases
// continue through a vertex when they turn by at most feature_turn_deg there); silhouette
// edgelets only on silhouette chains of that length (any turn). A dense or scanned mesh
// has many short creases and small silhouette loops from its noise, which no image shows.
//
// Everything about a mesh's edges that does not depend on the view.
struct EdgeletModel {
  std::vector<MeshEdge> edges;
  std::vector<Edgelet> static_edgelets;      // on creases and boundaries, in edge order
  std::vector<std::uint32_t> smooth_edges;   // indices of edges that can be silhouettes
  int short_creases = 0;                     // creases left out as shorter than a feature
  EdgeletOptions options;
};

EdgeletModel ComputeEdgeletModel(const Mesh& mesh, const EdgeletOptions& options = {});

// One model per part of an assembly, computed once per distinct mesh (parts that share
// a mesh share its model).
std::vector<std::shared_ptr<const EdgeletModel>> ComputeEdgeletModels(const Assembly& assembly,
                                                                      const EdgeletOptions& options = {});

// Silhouette edgelets for a viewer: `eye_in_part` is the camera centre (pinhole) in the
// part frame; for a telecentric camera pass `direction_in_part` (the viewing direction)
// and orthographic = true. A smooth edge is on the silhouette when one of its faces
// faces the viewer and the other does not.
std::vector<Edgelet> SilhouetteEdgelets(const EdgeletModel& model, const Mesh& mesh,
                                        const Eigen::Vector3d& eye_or_direction_in_part,
                                        bool orthographic = false);

}  // namespace cadinspect
