// Recorded scenes for the 3D stage (paper 001 §3.1, `cadinspect locate --cloud/--depth`):
// a depth camera's point cloud (PCD or PLY) or depth image (16-bit PNG + the camera's
// intrinsics, "cadinspect.depth_camera/1"), in the sensor's frame, or in a world frame
// when the sensor's pose there is known.
//
// The detection works in a table frame (z along the table's normal, towards the sensor;
// the table at z = 0), as the paper's robot cell is set up. A recorded cloud seldom comes
// in one, so FindTableFrame makes it: of the few largest planes (sequential RANSAC), the
// one nearest the sensor (a floor or wall behind the table may be larger), its normal,
// turned towards the sensor, as z, the sensor's x axis projected on it as x, the origin at the centre of its
// inliers; the crop box of §3.1.2 is the table's own extent (robust 1-99 % bounds of the
// inliers, less a margin) and a height band above it. Poses come back in the world
// frame (the sensor's, when no pose was given) and in the sensor's.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cadinspect/camera/camera.h"
#include "cadinspect/localize/detect_parts.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kDepthCameraFormat = "cadinspect.depth_camera/1";

// A depth camera's file (docs/LOCATING.md):
//   {"format": "cadinspect.depth_camera/1",
//    "camera": {views.json camera object, pinhole},
//    "depth_unit_mm": 1.0,              // one count of the PNG, optional (default 1)
//    "world_from_sensor": [16 numbers]} // optional
struct DepthCameraFile {
  Camera camera;
  double depth_unit_mm = 1.0;
  std::optional<Rigid3> world_from_sensor;
};
DepthCameraFile ParseDepthCamera(const JsonNode& root);  // InputError naming the file and key
DepthCameraFile ReadDepthCameraJson(const std::filesystem::path& path);
Json DepthCameraToJson(const DepthCameraFile& file);

// A depth PNG (one channel, 16 bits, the camera's size, 0 = no measurement) as a cloud in
// the sensor's frame, in millimetres. InputError naming the file otherwise.
PointCloud ReadDepthPng(const std::filesystem::path& path, const DepthCameraFile& sensor);
// Its two steps: the PNG as depth in millimetres (CV_32F, 0 = none; the same errors), and
// that depth as the cloud (InputError naming `path` when no pixel has a depth).
cv::Mat ReadDepthImageMm(const std::filesystem::path& path, const DepthCameraFile& sensor);
PointCloud DepthImageToCloud(const cv::Mat& depth_mm, const DepthCameraFile& sensor, const std::filesystem::path& path);
// Writes a depth image in millimetres (CV_32F, 0 = none) as such a PNG, atomically;
// InputError when a depth does not fit 16 bits at depth_unit_mm.
void WriteDepthPng(const cv::Mat& depth_mm, double depth_unit_mm, const std::filesystem::path& path);

// A point cloud file (ReadPointCloud: PCD or PLY, x y z) scaled to millimetres.
PointCloud ReadSceneCloud(const std::filesystem::path& path, double millimetres_per_unit);

struct TableFrameOptions {
  PlaneOptions plane;            // RANSAC on the scene
  double voxel_mm = 3.0;         // on a copy downsampled to this
  double max_range_mm = 3000;    // points farther from the sensor are ignored (walls, floor)
  double margin_mm = 10;         // the crop box stays this far inside the table's edges
  double below_mm = 60;          // and reaches this far below the table ...
  double above_mm = 300;         // ... and this far above it
  double min_inlier_share = 0.1; // a table holds at least this share of the points in range
  int max_planes = 3;            // the table is the nearest of this many largest planes
  void Check() const;            // InputError("<options>", field, ...)
};

struct TableFrame {
  bool found = false;
  std::string message;                 // why not, or the figures
  Rigid3 world_from_table;             // see the top of the file
  Eigen::AlignedBox3f crop_in_table;   // the table's extent and the height band
  int points_in_range = 0, inliers = 0;
};

// The table plane of `cloud_in_world`, facing `sensor_in_world`; `up` orients the RANSAC
// (FitPlaneRansac) and the table's x axis is `x_hint` projected on the plane.
TableFrame FindTableFrame(const PointCloud& cloud_in_world, const Eigen::Vector3d& sensor_in_world,
                          const Eigen::Vector3d& up, const Eigen::Vector3d& x_hint, const TableFrameOptions& options);

struct RecordedLocateOptions {
  TableFrameOptions table;
  DetectionOptions detection;  // its crop is replaced by the table's
  void Check() const;
};

struct RecordedLocateResult {
  Rigid3 world_from_sensor;  // identity when the cloud was in the sensor's frame
  TableFrame table;
  double table_seconds = 0;   // FindTableFrame's time (the detection's stages: detection.seconds)
  DetectionResult detection;  // in the table frame
  // Per detected object (same order): its pose in the world and in the sensor's frame.
  std::vector<Rigid3> world_from_object, sensor_from_object;
};

// The 3D stage on a recorded cloud, in the sensor's frame (as a depth camera gives it).
// With world_from_sensor the poses are also given in that world; without it the "world"
// is the sensor's frame. A scene with no table plane is a result
// with table.found = false and no objects (an expected failure, not an error).
RecordedLocateResult LocateInRecordedScene(const PointCloud& cloud, const std::optional<Rigid3>& world_from_sensor,
                                           const ModelDatabase& database, const std::vector<NamedMesh>& meshes,
                                           const RecordedLocateOptions& options = {});

}  // namespace cadinspect
