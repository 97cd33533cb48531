#include "cadinspect/locate/recorded_scene.h"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

DepthCameraFile ParseDepthCamera(const JsonNode& root) {
  root.ExpectFormat(kDepthCameraFormat);
  DepthCameraFile out;
  out.camera = ParseCamera(root["camera"]);
  if (out.camera.model() != CameraModel::kPinhole) root["camera"]["model"].Fail("expected \"pinhole\" for a depth camera");
  if (const auto unit = root.Find("depth_unit_mm")) {
    out.depth_unit_mm = unit->AsFiniteDouble();
    if (!(out.depth_unit_mm > 0 && out.depth_unit_mm <= 1000)) unit->Fail("expected millimetres per depth count, > 0 and <= 1000");
  }
  if (const auto pose = root.Find("world_from_sensor")) out.world_from_sensor = ParsePose(*pose);
  return out;
}

DepthCameraFile ReadDepthCameraJson(const std::filesystem::path& path) { return ParseDepthCamera(JsonNode::Load(path)); }

Json DepthCameraToJson(const DepthCameraFile& file) {
  Json j = {{"format", kDepthCameraFormat}, {"camera", CameraToJson(file.camera)}, {"depth_unit_mm", file.depth_unit_mm}};
  if (file.world_from_sensor) j["world_from_sensor"] = PoseToJson(*file.world_from_sensor);
  return j;
}

cv::Mat ReadDepthImageMm(const std::filesystem::path& path, const DepthCameraFile& sensor) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path.string(), "", "expected a 16-bit depth PNG");
  const cv::Mat raw = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw InputError(path.string(), "", "expected a readable 16-bit depth PNG");
  if (raw.type() != CV_16UC1)
    throw InputError(path.string(), "", "expected one 16-bit channel of depth counts (got " + std::to_string(raw.channels()) +
                                            " channel(s) of " + (raw.depth() == CV_8U ? "8" : "other") + " bits)");
  if (raw.cols != sensor.camera.width() || raw.rows != sensor.camera.height())
    throw InputError(path.string(), "", "expected " + std::to_string(sensor.camera.width()) + " x " +
                                            std::to_string(sensor.camera.height()) + " pixels (the depth camera's size), got " +
                                            std::to_string(raw.cols) + " x " + std::to_string(raw.rows));
  cv::Mat depth_mm;
  raw.convertTo(depth_mm, CV_32F, sensor.depth_unit_mm);
  return depth_mm;
}

PointCloud DepthImageToCloud(const cv::Mat& depth_mm, const DepthCameraFile& sensor, const std::filesystem::path& path) {
  PointCloud cloud = DepthToCloud(depth_mm, sensor.camera, Rigid3::Identity());
  if (cloud.empty()) throw InputError(path.string(), "", "expected at least one pixel with a depth (all are 0)");
  return cloud;
}

PointCloud ReadDepthPng(const std::filesystem::path& path, const DepthCameraFile& sensor) {
  return DepthImageToCloud(ReadDepthImageMm(path, sensor), sensor, path);
}

void WriteDepthPng(const cv::Mat& depth_mm, double depth_unit_mm, const std::filesystem::path& path) {
  CADINSPECT_CHECK(depth_mm.type() == CV_32F) << "depth must be CV_32F millimetres";
  if (!(depth_unit_mm > 0)) throw InputError("<options>", "depth_unit_mm", "expected > 0");
  cv::Mat counts(depth_mm.size(), CV_16U, cv::Scalar(0));
  for (int y = 0; y < depth_mm.rows; ++y)
    for (int x = 0; x < depth_mm.cols; ++x) {
      const float z = depth_mm.at<float>(y, x);
      if (!(z > 0) || !std::isfinite(z)) continue;
      const double c = std::round(z / depth_unit_mm);
      if (c > 65535) throw InputError(path.string(), "", "a depth of " + std::to_string(z) + " mm does not fit 16 bits at " +
                                                             std::to_string(depth_unit_mm) + " mm per count");
      counts.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(std::max(1.0, c));
    }
  WriteImage(path, counts);
}

PointCloud ReadSceneCloud(const std::filesystem::path& path, double millimetres_per_unit) {
  if (!(millimetres_per_unit > 0)) throw InputError("<option>", "--units", "expected a positive scale to millimetres");
  PointCloud cloud = ReadPointCloud(path);
  if (millimetres_per_unit != 1.0)
    for (Eigen::Vector3f& p : cloud.points) p *= static_cast<float>(millimetres_per_unit);
  return cloud;
}

void TableFrameOptions::Check() const {
  plane.Check();
  if (!(voxel_mm > 0)) throw InputError("<options>", "table.voxel_mm", "expected > 0");
  if (!(max_range_mm >= 0)) throw InputError("<options>", "table.max_range_mm", "expected >= 0 (0: no limit)");
  if (!(margin_mm >= 0)) throw InputError("<options>", "table.margin_mm", "expected >= 0");
  if (!(below_mm >= 0)) throw InputError("<options>", "table.below_mm", "expected >= 0");
  if (!(above_mm > 0)) throw InputError("<options>", "table.above_mm", "expected > 0");
  if (!(min_inlier_share > 0 && min_inlier_share <= 1)) throw InputError("<options>", "table.min_inlier_share", "expected 0..1");
  if (max_planes < 1) throw InputError("<options>", "table.max_planes", "expected >= 1");
}

namespace {

// The q-quantile (0..1) of values (copied).
float Quantile(std::vector<float> values, double q) {
  const std::size_t k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace

TableFrame FindTableFrame(const PointCloud& cloud, const Eigen::Vector3d& sensor, const Eigen::Vector3d& up,
                          const Eigen::Vector3d& x_hint, const TableFrameOptions& options) {
  options.Check();
  TableFrame out;
  std::vector<int> near;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (options.max_range_mm == 0 || (cloud.points[i].cast<double>() - sensor).norm() <= options.max_range_mm)
      near.push_back(static_cast<int>(i));
  const PointCloud in_range = VoxelDownsample(cloud.Subset(near), options.voxel_mm);
  out.points_in_range = static_cast<int>(in_range.size());
  if (in_range.size() < 3) {
    out.message = "no table: " + std::to_string(near.size()) + " points within " + std::to_string(options.max_range_mm) +
                  " mm of the sensor";
    return out;
  }
  // The table: of the largest planes (sequential RANSAC, each holding at least
  // min_inlier_share of the points in range), the one nearest the sensor; a wall or the
  // floor behind the table may hold more points than the table does.
  PlaneFit plane;
  double plane_distance = std::numeric_limits<double>::infinity(), share = 0;
  std::vector<int> remaining(in_range.size());
  for (std::size_t i = 0; i < remaining.size(); ++i) remaining[i] = static_cast<int>(i);
  double largest_share = 0;
  for (int k = 0; k < options.max_planes && remaining.size() >= 3; ++k) {
    PlaneFit candidate = FitPlaneRansac(in_range.Subset(remaining), options.plane, up);
    const double candidate_share = static_cast<double>(candidate.inliers.size()) / static_cast<double>(in_range.size());
    if (k == 0) largest_share = candidate_share;
    if (!candidate.found || candidate_share < options.min_inlier_share) break;
    for (int& i : candidate.inliers) i = remaining[static_cast<std::size_t>(i)];  // indices into in_range
    // The sensor is above its table.
    if (candidate.normal.dot(sensor) + candidate.offset < 0) {
      candidate.normal = -candidate.normal;
      candidate.offset = -candidate.offset;
    }
    const double distance = candidate.normal.dot(sensor) + candidate.offset;
    std::vector<char> taken(in_range.size(), 0);
    for (int i : candidate.inliers) taken[static_cast<std::size_t>(i)] = 1;
    std::vector<int> rest;
    for (int i : remaining)
      if (!taken[static_cast<std::size_t>(i)]) rest.push_back(i);
    remaining.swap(rest);
    if (distance < plane_distance) {
      plane_distance = distance;
      share = candidate_share;
      plane = std::move(candidate);
    }
  }
  out.inliers = static_cast<int>(plane.inliers.size());
  if (!plane.found) {
    char text[200];
    std::snprintf(text, sizeof text, "no table: the largest plane holds %.0f %% of the points in range (at least %.0f %% expected)",
                  100 * largest_share, 100 * options.min_inlier_share);
    out.message = text;
    return out;
  }
  const Eigen::Vector3d z = plane.normal;
  Eigen::Vector3d x = x_hint - z * z.dot(x_hint);
  if (x.norm() < 1e-6) x = z.unitOrthogonal();  // looking straight along the hint
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i : plane.inliers) centre += in_range.points[static_cast<std::size_t>(i)].cast<double>();
  centre /= static_cast<double>(plane.inliers.size());
  centre -= z * (z.dot(centre) + plane.offset);  // on the plane
  Eigen::Matrix3d rotation;
  rotation << x, y, z;
  out.world_from_table = Rigid3(rotation, centre);
  // The table's extent: robust bounds of its inliers in the table frame.
  const Rigid3 table_from_world = out.world_from_table.Inverse();
  std::vector<float> xs, ys;
  for (int i : plane.inliers) {
    const Eigen::Vector3d p = table_from_world * in_range.points[static_cast<std::size_t>(i)].cast<double>();
    xs.push_back(static_cast<float>(p.x()));
    ys.push_back(static_cast<float>(p.y()));
  }
  const float m = static_cast<float>(options.margin_mm);
  const Eigen::Vector3f low(Quantile(xs, 0.01) + m, Quantile(ys, 0.01) + m, static_cast<float>(-options.below_mm));
  const Eigen::Vector3f high(Quantile(xs, 0.99) - m, Quantile(ys, 0.99) - m, static_cast<float>(options.above_mm));
  if (!(low.x() < high.x() && low.y() < high.y())) {
    out.message = "no table: the plane is smaller than twice the margin";
    return out;
  }
  out.crop_in_table = Eigen::AlignedBox3f(low, high);
  out.found = true;
  char text[240];
  std::snprintf(text, sizeof text, "table: %d of %d points (%.0f %%), %.0f x %.0f mm, %.0f mm from the sensor", out.inliers,
                out.points_in_range, 100 * share, high.x() - low.x() + 2 * m, high.y() - low.y() + 2 * m,
                std::abs(plane.normal.dot(sensor) + plane.offset));
  out.message = text;
  return out;
}

void RecordedLocateOptions::Check() const {
  table.Check();
  detection.Check();
}

RecordedLocateResult LocateInRecordedScene(const PointCloud& cloud, const std::optional<Rigid3>& world_from_sensor,
                                           const ModelDatabase& database, const std::vector<NamedMesh>& meshes,
                                           const RecordedLocateOptions& options) {
  options.Check();
  RecordedLocateResult out;
  out.world_from_sensor = world_from_sensor.value_or(Rigid3::Identity());
  const Eigen::Vector3d sensor = out.world_from_sensor.translation();
  // In a world frame the table faces +z; in the sensor's frame it faces the sensor, which
  // looks along +z.
  const Eigen::Vector3d up = world_from_sensor ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(-Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d x_hint = world_from_sensor ? Eigen::Vector3d::UnitX() : Eigen::Vector3d(out.world_from_sensor.rotation().col(0));
  const PointCloud in_world = world_from_sensor ? cloud.Transformed(*world_from_sensor) : cloud;
  const auto start = std::chrono::steady_clock::now();
  out.table = FindTableFrame(in_world, sensor, up, x_hint, options.table);
  out.table_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!out.table.found) return out;
  const Rigid3 table_from_world = out.table.world_from_table.Inverse();
  const PointCloud in_table = in_world.Transformed(table_from_world);
  DetectionOptions detection = options.detection;
  detection.crop = out.table.crop_in_table;
  out.detection = DetectParts(in_table, database, meshes, table_from_world * sensor, detection);
  const Rigid3 sensor_from_world = out.world_from_sensor.Inverse();
  for (const DetectedObject& o : out.detection.objects) {
    const Rigid3 world_from_object = out.table.world_from_table * o.world_from_object;
    out.world_from_object.push_back(world_from_object);
    out.sensor_from_object.push_back(sensor_from_world * world_from_object);
  }
  return out;
}

}  // namespace cadinspect
