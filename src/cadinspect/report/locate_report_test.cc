#include "cadinspect/report/locate_report.h"

#include <gtest/gtest.h>

#include "cadinspect/geometry/primitives.h"

namespace cadinspect {
namespace {

// A recognised 40 mm box and an unknown cluster seen by a camera 600 mm above the table
// looking straight down: each cluster's points take its outcome's colour where they
// project, the recognised model is drawn at its pose, and the page lists both with their
// reasons.
TEST(LocateReportTest, ClustersTakeTheirOutcomesColourAndThePageListsThem) {
  RecordedLocateResult r;
  r.table.found = true;
  r.table.message = "table: test";
  r.table.world_from_table = Rigid3::Identity();
  r.table.crop_in_table = Eigen::AlignedBox3f(Eigen::Vector3f(-300, -200, -60), Eigen::Vector3f(300, 200, 300));
  // The sensor 600 mm above the origin looking down (its y along -table y).
  const Rigid3 sensor_from_table = Rigid3::LookAt(Eigen::Vector3d(0, 0, 600), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  r.world_from_sensor = sensor_from_table.Inverse();
  const std::vector<NamedMesh> meshes = {{"box", std::make_shared<const Mesh>(MakeCenteredBox(Eigen::Vector3d(40, 40, 40)))}};
  DetectedObject part;
  part.recognised = true;
  part.outcome = "recognised";
  part.model = 0;
  part.name = "box";
  part.message = "scene explained 0.98";
  part.world_from_object = Rigid3::Translation({-100, 0, 20});
  DetectedObject other;
  other.outcome = "too tall";
  other.message = "unknown: too tall: it reaches 300 mm";
  for (double x = -10; x <= 10; x += 2)
    for (double y = -10; y <= 10; y += 2) {
      part.cloud.points.emplace_back(static_cast<float>(-100 + x), static_cast<float>(y), 40.0f);
      other.cloud.points.emplace_back(static_cast<float>(100 + x), static_cast<float>(y), 40.0f);
    }
  part.centroid = Eigen::Vector3d(-100, 0, 40);
  other.centroid = Eigen::Vector3d(100, 0, 40);
  r.detection.objects = {part, other};
  const Camera camera = Camera::Pinhole(640, 480, 500, 500, 319.5, 239.5);
  LocateReportInput input;
  input.title = "test <scene>";
  input.result = &r;
  input.meshes = &meshes;
  input.camera = camera;
  input.depth_mm = cv::Mat(480, 640, CV_32F, cv::Scalar(600));
  input.stage_seconds = {{"match", 1.5}};
  const cv::Mat image = DrawLocateScene(input);
  ASSERT_EQ(image.size(), cv::Size(640, 480));
  const auto at = [&](const Eigen::Vector3d& in_table) {
    Eigen::Vector2d p;
    EXPECT_TRUE(camera.Project(sensor_from_table * in_table, &p));
    return image.at<cv::Vec3b>(static_cast<int>(std::lround(p.y())), static_cast<int>(std::lround(p.x())));
  };
  const cv::Vec3b green = at({-96, 4, 40}), red = at({96, 4, 40});
  EXPECT_GT(green[1], green[2] + 60) << "recognised: green";
  EXPECT_GT(red[2], red[1] + 60) << "unknown before matching: red";
  // The model's surface at its pose: its top face's corner region is drawn white.
  int white = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) white += image.at<cv::Vec3b>(y, x) == cv::Vec3b(255, 255, 255);
  EXPECT_GT(white, 100);
  const std::string html = LocateReportHtml(input);
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(html.find("test &lt;scene&gt;"), std::string::npos);  // escaped
  EXPECT_NE(html.find("data-outcome=\"recognised\""), std::string::npos);
  EXPECT_NE(html.find("data-outcome=\"too tall\""), std::string::npos);
  EXPECT_NE(html.find("unknown: too tall: it reaches 300 mm"), std::string::npos);
  EXPECT_NE(html.find("<td>match</td><td>1.500</td>"), std::string::npos);
  // Without a depth image: from above, the same colours.
  input.camera.reset();
  input.depth_mm = cv::Mat();
  const cv::Mat above = DrawLocateScene(input);
  EXPECT_EQ(above.cols, 320);  // 600 + 40 mm at 2 mm a pixel
}

}  // namespace
}  // namespace cadinspect
