#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/sim/depth_camera.h"
#include "cadinspect/sim/table_scene.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

Assembly Wall(double albedo, double specular) {
  Assembly a;
  a.name = "wall";
  Part p;
  p.name = "wall";
  p.mesh = std::make_shared<const Mesh>(MakeBox(Eigen::Vector3d(4000, 4000, 10), Eigen::Vector3d(-2000, -2000, -10)));
  p.mesh_source = "<wall>";
  p.material = {albedo, specular, 20};
  a.AddPart(p);
  return a;
}

// Noise of the depth of a wall facing the camera at a distance: mean and sigma over the
// centre of the image.
std::pair<double, double> DepthStatistics(const cv::Mat& depth) {
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int y = 150; y < 270; ++y)
    for (int x = 180; x < 330; ++x) {
      const float z = depth.at<float>(y, x);
      if (z <= 0) continue;
      sum += z;
      sum2 += z * z;
      ++n;
    }
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum2 / n - mean * mean))};
}

TEST(DepthCameraTest, NoiseGrowsWithTheSquareOfTheRange) {
  const Assembly wall = Wall(0.6, 0.0);
  DepthCameraOptions o;
  o.depth_step_mm = 0;  // no quantisation: the noise alone
  const SimDepthCamera camera(wall, KinectOneDepthCamera(), o);
  for (const double range : {800.0, 1600.0, 3200.0}) {
    const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(0, 0, range), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
    const auto [mean, sigma] = DepthStatistics(camera.Capture(cam_from_world));
    const double expected = o.noise_floor_mm + o.noise_at_1m_mm * (range / 1000) * (range / 1000);
    EXPECT_NEAR(mean, range, 3 * expected / 50) << range;  // unbiased (18,000 pixels)
    EXPECT_NEAR(sigma, expected, 0.05 * expected) << range;
  }
}

TEST(DepthCameraTest, DarkAndMirrorLikeSurfacesAndDepthEdgesReturnNothing) {
  const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(0, 0, 1000), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  const auto valid = [&](const Assembly& scene) {
    return cv::countNonZero(SimDepthCamera(scene, KinectOneDepthCamera()).Capture(cam_from_world) > 0);
  };
  const int all = 512 * 424;
  EXPECT_EQ(valid(Wall(0.6, 0.0)), all);
  EXPECT_EQ(valid(Wall(0.03, 0.0)), 0);  // black: nothing comes back
  // A mirror-like wall loses the pixels seen within 8 degrees of its normal: a disc of
  // radius f tan(8 deg) = 51 px around the image centre.
  const int lost = all - valid(Wall(0.6, 0.9));
  const double disc = std::numbers::pi * std::pow(365.0 * std::tan(8.0 * std::numbers::pi / 180), 2);
  EXPECT_NEAR(lost, disc, 0.1 * disc);
  // A block on the wall: the pixels at its outline (a 60 mm step) are lost.
  Assembly step = Wall(0.6, 0.0);
  Part block;
  block.name = "block";
  block.mesh = std::make_shared<const Mesh>(MakeBox(Eigen::Vector3d(200, 200, 60), Eigen::Vector3d(-100, -100, 0)));
  block.mesh_source = "<block>";
  step.AddPart(block);
  const cv::Mat depth = SimDepthCamera(step, KinectOneDepthCamera()).Capture(cam_from_world);
  const cv::Mat exact = SimDepthCamera(step, KinectOneDepthCamera()).RenderExact(cam_from_world);
  int edge_lost = 0, edges = 0;
  for (int y = 1; y < 423; ++y)
    for (int x = 1; x < 511; ++x) {
      const bool edge = std::abs(exact.at<float>(y, x + 1) - exact.at<float>(y, x)) > 20 ||
                        std::abs(exact.at<float>(y + 1, x) - exact.at<float>(y, x)) > 20;
      if (!edge) continue;
      ++edges;
      edge_lost += depth.at<float>(y, x) == 0;
    }
  EXPECT_GT(edges, 250);  // the 200 mm outline is ~4 x 70 px at 0.94 m
  EXPECT_EQ(edge_lost, edges);
  DepthCameraOptions bad;
  bad.max_range_mm = 10;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(TableSceneTest, PartsRestOnTheTableApartOrTouching) {
  const std::vector<TableModel> models = LocateSampleModels();
  for (int seed = 1; seed <= 5; ++seed) {
    RandomTableOptions options;
    options.seed = static_cast<std::uint64_t>(seed);
    options.fallen_share = 0.5;
    const std::vector<TablePlacement> placements = RandomPlacements(models, options);
    const TableScene scene = MakeTableScene(models, placements);
    ASSERT_EQ(scene.world_from_object.size(), 2u);
    std::vector<Eigen::AlignedBox3d> boxes;
    for (std::size_t i = 0; i < 2; ++i) {
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3f& v : models[static_cast<std::size_t>(scene.model_of_object[i])].mesh->vertices())
        box.extend(scene.world_from_object[i] * v.cast<double>());
      EXPECT_NEAR(box.min().z(), 0.0, 1e-6) << seed;  // resting on the top
      boxes.push_back(box);
    }
    EXPECT_FALSE(boxes[0].intersects(boxes[1])) << seed;  // apart (footprint circles 30 mm apart)
    options.touching = true;
    const TableScene touching = MakeTableScene(models, RandomPlacements(models, options));
    Eigen::AlignedBox3d a, b;
    for (const Eigen::Vector3f& v : models[static_cast<std::size_t>(touching.model_of_object[0])].mesh->vertices())
      a.extend(touching.world_from_object[0] * v.cast<double>());
    for (const Eigen::Vector3f& v : models[static_cast<std::size_t>(touching.model_of_object[1])].mesh->vertices())
      b.extend(touching.world_from_object[1] * v.cast<double>());
    EXPECT_NEAR(b.min().x() - a.max().x(), options.touch_gap_mm, 1e-6) << seed;
  }
  TablePlacement wrong;
  wrong.model = 5;
  EXPECT_THROW(MakeTableScene(models, {wrong}), InputError);
}

}  // namespace
}  // namespace cadinspect
