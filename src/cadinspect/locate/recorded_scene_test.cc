#include "cadinspect/locate/recorded_scene.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <fstream>
#include <numbers>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/locate/experiments.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

// A 600 x 400 mm table on a tilted plane through `origin` with normal `n`, 4 mm grid,
// a 40 mm cube of points standing on it, and a wall 5 m away.
PointCloud TiltedTable(const Eigen::Vector3d& origin, const Eigen::Vector3d& n, const Eigen::Vector3d& u) {
  const Eigen::Vector3d v = n.cross(u);
  PointCloud cloud;
  for (double a = -300; a <= 300; a += 4)
    for (double b = -200; b <= 200; b += 4) cloud.points.push_back((origin + a * u + b * v).cast<float>());
  for (double a = 0; a <= 40; a += 2)
    for (double b = 0; b <= 40; b += 2) cloud.points.push_back((origin + 50 * u + a * v + (b + 1) * n).cast<float>());
  for (double a = -2000; a <= 2000; a += 10)
    for (double b = -2000; b <= 2000; b += 10) cloud.points.push_back(Eigen::Vector3d(a, b, 5000).cast<float>());
  return cloud;
}

TEST(TableFrameTest, TiltedTableGivesItsFrameAndExtent) {
  // A sensor at the origin looking along +z at a table 1 m away, tilted 40 degrees.
  const Eigen::Vector3d n = Eigen::Vector3d(0, -std::sin(0.7), -std::cos(0.7)).normalized();  // faces the sensor
  const Eigen::Vector3d u = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d origin(20, 30, 1000);
  const PointCloud cloud = TiltedTable(origin, n, u);
  TableFrameOptions options;
  options.max_range_mm = 3000;  // the wall is out of range, else it holds most points
  const TableFrame t = FindTableFrame(cloud, Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), options);
  ASSERT_TRUE(t.found) << t.message;
  const Eigen::Matrix3d& r = t.world_from_table.rotation();
  EXPECT_GT(r.col(2).dot(n), 1 - 1e-6) << "z is the table's normal, towards the sensor";
  EXPECT_GT(r.col(0).dot(u), 1 - 1e-6) << "x is the sensor's x on the table";
  // The origin lies on the plane, near the table's centre (the cube shifts it a little).
  EXPECT_NEAR(n.dot(t.world_from_table.translation() - origin), 0, 0.5);
  EXPECT_LT((t.world_from_table.translation() - origin).norm(), 10);
  // Extent: the inliers' 1-99 % bounds (about 588 x 392 mm on this grid) less the margin.
  const Eigen::Vector3f size = t.crop_in_table.sizes();
  EXPECT_NEAR(size.x(), 600 * 0.98 - 2 * options.margin_mm, 8);
  EXPECT_NEAR(size.y(), 400 * 0.98 - 2 * options.margin_mm, 8);
  EXPECT_FLOAT_EQ(t.crop_in_table.min().z(), -static_cast<float>(options.below_mm));
  EXPECT_FLOAT_EQ(t.crop_in_table.max().z(), static_cast<float>(options.above_mm));

  // Without the range limit the wall is the dominant plane: not the table, and the
  // check on the share says so only if it is small; here the wall wins and faces the sensor.
  options.max_range_mm = 0;
  const TableFrame wall = FindTableFrame(cloud, Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), options);
  ASSERT_TRUE(wall.found);
  EXPECT_GT(wall.world_from_table.rotation().col(2).dot(-Eigen::Vector3d::UnitZ()), 1 - 1e-6);
}

TEST(TableFrameTest, NoPlaneIsAnExpectedFailure) {
  Random random(7);
  PointCloud cloud;
  for (int i = 0; i < 20000; ++i)
    {
    const double x = random.Uniform(-500, 500), y = random.Uniform(-500, 500), z = random.Uniform(500, 1500);
    cloud.points.push_back(Eigen::Vector3d(x, y, z).cast<float>());
  }
  const TableFrame t = FindTableFrame(cloud, Eigen::Vector3d::Zero(), -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), {});
  EXPECT_FALSE(t.found);
  EXPECT_NE(t.message.find("no table"), std::string::npos) << t.message;
}

TEST(DepthPngTest, RoundTripsThroughTheCameraModel) {
  testing::TempDir dir;
  DepthCameraFile sensor;
  sensor.camera = Camera::Pinhole(64, 48, 50, 50, 31.5, 23.5);
  sensor.depth_unit_mm = 0.5;
  cv::Mat depth(48, 64, CV_32F, cv::Scalar(0));
  for (int y = 0; y < 48; ++y)
    for (int x = 10; x < 64; ++x) depth.at<float>(y, x) = static_cast<float>(800 + 2 * x + 0.5 * y);  // multiples of 0.5
  WriteDepthPng(depth, sensor.depth_unit_mm, dir.path() / "d.png");
  const PointCloud cloud = ReadDepthPng(dir.path() / "d.png", sensor);
  ASSERT_EQ(cloud.size(), 48u * 54u);
  // Pixel (x, y) at depth z is ((x - cx) z / fx, (y - cy) z / fy, z): check a few.
  std::size_t k = 0;
  for (int y = 0; y < 48; ++y)
    for (int x = 10; x < 64; ++x, ++k) {
      const double z = 800 + 2 * x + 0.5 * y;
      ASSERT_NEAR(cloud.points[k].z(), z, 1e-3);
      ASSERT_NEAR(cloud.points[k].x(), (x - 31.5) * z / 50, 1e-3);
      ASSERT_NEAR(cloud.points[k].y(), (y - 23.5) * z / 50, 1e-3);
    }
  // Bad files: 8 bits, the wrong size, all zero; a depth beyond 16 bits.
  cv::imwrite((dir.path() / "grey.png").string(), cv::Mat(48, 64, CV_8U, cv::Scalar(9)));
  cv::imwrite((dir.path() / "small.png").string(), cv::Mat(40, 64, CV_16U, cv::Scalar(900)));
  cv::imwrite((dir.path() / "zero.png").string(), cv::Mat(48, 64, CV_16U, cv::Scalar(0)));
  for (const char* bad : {"grey.png", "small.png", "zero.png", "absent.png"}) {
    try {
      ReadDepthPng(dir.path() / bad, sensor);
      ADD_FAILURE() << bad << " was read";
    } catch (const InputError& e) {
      EXPECT_NE(e.file().find(bad), std::string::npos) << e.what();
    }
  }
  depth.at<float>(0, 20) = 40000;  // 80,000 counts at 0.5 mm
  EXPECT_THROW(WriteDepthPng(depth, sensor.depth_unit_mm, dir.path() / "far.png"), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "far.png"));
}

TEST(DepthCameraJsonTest, RoundTripsAndNamesTheBadKey) {
  DepthCameraFile sensor;
  sensor.camera = Camera::Pinhole(512, 424, 365, 365, 255.5, 211.5);
  sensor.depth_unit_mm = 0.25;
  sensor.world_from_sensor = Rigid3::AxisAngle(Eigen::Vector3d(1, 2, 3).normalized(), 0.4) * Rigid3::Translation({10, 20, 30});
  const JsonNode back = JsonNode::Parse(DepthCameraToJson(sensor).dump(), "cam.json");
  const DepthCameraFile read = ParseDepthCamera(back);
  EXPECT_EQ(read.camera.width(), 512);
  EXPECT_DOUBLE_EQ(read.camera.fx(), 365);
  EXPECT_DOUBLE_EQ(read.depth_unit_mm, 0.25);
  ASSERT_TRUE(read.world_from_sensor.has_value());
  EXPECT_LT(read.world_from_sensor->TranslationDistanceTo(*sensor.world_from_sensor), 1e-9);

  Json telecentric = DepthCameraToJson(sensor);
  telecentric["camera"]["model"] = "telecentric";
  Json zero_unit = DepthCameraToJson(sensor);
  zero_unit["depth_unit_mm"] = 0;
  Json no_format = DepthCameraToJson(sensor);
  no_format.erase("format");
  Json bad_pose = DepthCameraToJson(sensor);
  bad_pose["world_from_sensor"] = Json::array({1, 2, 3});
  const std::pair<Json, const char*> cases[] = {
      {telecentric, "camera.model"}, {zero_unit, "depth_unit_mm"}, {no_format, "format"}, {bad_pose, "world_from_sensor"}};
  for (const auto& [json, key] : cases) {
    try {
      ParseDepthCamera(JsonNode::Parse(json.dump(), "cam.json"));
      ADD_FAILURE() << key << ": accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "cam.json");
      EXPECT_NE(e.key().find(key), std::string::npos) << e.what();
    }
  }
}

// A simulated scene written as a recording, read back as a user's files would be: each
// true part found with its model, within a few millimetres in the sensor's frame (from
// the depth PNG without a pose) and in the world (from the cloud, with the sensor's pose);
// within the 3D stage's accuracy (5 mm, 8 degrees: detect_parts_test).
TEST(RecordedSceneTest, FindsTheSimulatedPartsFromItsFiles) {
  testing::TempDir dir;
  const std::filesystem::path rec = dir.path() / "rec";
  WriteSimulatedRecording(rec, 5);
  const JsonNode truth = JsonNode::Load(rec / "truth.json");
  const Rigid3 world_from_sensor = ParsePose(truth["world_from_sensor"]);
  std::vector<NamedMesh> meshes;
  for (const char* name : {"part_a", "part_b"}) meshes.push_back({name, ReadMesh(rec / "models" / (std::string(name) + ".stl"))});
  const ModelDatabase database = BuildModelDatabase(meshes);

  const DepthCameraFile sensor = ReadDepthCameraJson(rec / "depth_camera.json");
  EXPECT_FALSE(sensor.world_from_sensor.has_value());
  const PointCloud from_depth = ReadDepthPng(rec / "depth.png", sensor);
  const PointCloud from_cloud = ReadSceneCloud(rec / "cloud.pcd", 1.0);
  ASSERT_EQ(from_depth.size(), from_cloud.size());

  for (const bool with_pose : {false, true}) {
    SCOPED_TRACE(with_pose ? "cloud.pcd with the sensor's pose" : "depth.png in the sensor's frame");
    const RecordedLocateResult r = LocateInRecordedScene(with_pose ? from_cloud : from_depth,
                                                         with_pose ? std::optional<Rigid3>(world_from_sensor) : std::nullopt,
                                                         database, meshes);
    ASSERT_TRUE(r.table.found) << r.table.message;
    // The table frame's z is the simulated table's up, wherever the cloud was.
    const Eigen::Vector3d up_in_frame = with_pose ? Eigen::Vector3d::UnitZ() : world_from_sensor.Inverse().Rotate(Eigen::Vector3d::UnitZ());
    EXPECT_GT(r.table.world_from_table.rotation().col(2).dot(up_in_frame), std::cos(0.5 / kDeg));
    const JsonNode objects = truth["objects"];
    ASSERT_EQ(r.detection.objects.size(), objects.Size());
    for (std::size_t i = 0; i < objects.Size(); ++i) {
      const std::string model = objects.At(i)["model"].AsString();
      const Rigid3 exact = ParsePose(objects.At(i)[with_pose ? "world_from_object" : "sensor_from_object"]);
      int found = -1;
      for (std::size_t k = 0; k < r.detection.objects.size(); ++k)
        if (((with_pose ? r.world_from_object[k] : r.sensor_from_object[k]).translation() - exact.translation()).norm() < 20)
          found = static_cast<int>(k);
      ASSERT_GE(found, 0) << model << " not found";
      const DetectedObject& d = r.detection.objects[static_cast<std::size_t>(found)];
      EXPECT_TRUE(d.recognised) << d.message;
      EXPECT_EQ(d.name, model);
      const Rigid3& pose = with_pose ? r.world_from_object[static_cast<std::size_t>(found)] : r.sensor_from_object[static_cast<std::size_t>(found)];
      EXPECT_LT(pose.TranslationDistanceTo(exact), 5.0) << model;
      EXPECT_LT(pose.RotationAngleTo(exact) * kDeg, 8.0) << model;  // the 3D stage's own bound (detect_parts_test)
      // The two frames agree through the sensor's pose.
      EXPECT_LT((r.world_from_sensor * r.sensor_from_object[static_cast<std::size_t>(found)]).TranslationDistanceTo(r.world_from_object[static_cast<std::size_t>(found)]), 1e-6);
    }
  }
}

}  // namespace
}  // namespace cadinspect
