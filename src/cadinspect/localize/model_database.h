// The model database of paper 001 §3.1.1: every CAD model seen from the vertices of a
// tessellated sphere (an icosphere) by a virtual depth camera; per view the partial point
// cloud from the renderer's depth, its FPFH (local) and VFH (global) descriptors. Built
// once offline and kept in a file, so detection only loads it.
//
// File format (little-endian binary, written atomically): "CIMODELDB" magic, format
// version, the build options, per model its name, a hash of its mesh and a dense surface
// sample (points and normals, for ICP), per view its model, pose, cloud, normals, FPFH
// and VFH; an FNV-1a checksum of everything before it. Reading checks every size and the
// checksum (InputError naming the file and what is wrong), and CheckModels refuses a
// database built from other meshes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/mesh.h"
#include "cadinspect/localize/point_cloud.h"

namespace cadinspect {

struct ModelDatabaseOptions {
  int icosphere_subdivisions = 1;  // 42 views (2: 162)
  double distance_mm = 900;        // virtual camera to the model's centre
  double voxel_mm = 3.0;           // view clouds are downsampled to this
  double normal_radius_mm = 9.0;
  double fpfh_radius_mm = 20.0;
  double surface_spacing_mm = 1.5; // the dense surface sample for ICP
  int min_view_points = 40;        // views with fewer points are dropped
  void Check() const;
};

struct DatabaseModel {
  std::string name;
  std::uint64_t mesh_hash = 0;
  PointCloud surface;  // model frame, with normals
  double radius_mm = 0;  // of the bounding sphere about the origin
};

struct ModelView {
  int model = 0;
  Rigid3 cam_from_model;  // the virtual camera
  PointCloud cloud;       // model frame, with normals (towards the camera)
  std::vector<Fpfh> fpfh;
  Vfh vfh{};
};

struct ModelDatabase {
  ModelDatabaseOptions options;
  std::vector<DatabaseModel> models;
  std::vector<ModelView> views;
};

struct NamedMesh {
  std::string name;
  std::shared_ptr<const Mesh> mesh;
};

// The virtual depth camera of the views (the Kinect One's intrinsics).
Camera DatabaseCamera();
std::uint64_t HashMesh(const Mesh& mesh);
// Area-weighted points every ~spacing_mm over the surface with face normals; deterministic.
PointCloud SampleSurface(const Mesh& mesh, double spacing_mm);

ModelDatabase BuildModelDatabase(const std::vector<NamedMesh>& models, const ModelDatabaseOptions& options = {});
void WriteModelDatabase(const ModelDatabase& database, const std::filesystem::path& path);
ModelDatabase ReadModelDatabase(const std::filesystem::path& path);
// InputError(path, "models", ...) unless the database holds exactly these models (names
// and meshes) in this order.
void CheckModels(const ModelDatabase& database, const std::vector<NamedMesh>& models, const std::filesystem::path& path);

}  // namespace cadinspect
