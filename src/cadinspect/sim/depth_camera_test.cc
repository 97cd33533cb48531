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

// The matte wall with a 200 x 200 mm block `height_mm` tall standing on it.
Assembly WallWithBlock(double height_mm) {
  Assembly step = Wall(0.6, 0.0);
  Part block;
  block.name = "block";
  block.mesh = std::make_shared<const Mesh>(MakeBox(Eigen::Vector3d(200, 200, height_mm), Eigen::Vector3d(-100, -100, 0)));
  block.mesh_source = "<block>";
  step.AddPart(block);
  return step;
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
  const Assembly step = WallWithBlock(60);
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

// The sensor as it is (issue 19): a bias along the ray, per part; holes wider than the
// edge; flying pixels between the two sides of a step.
TEST(DepthCameraTest, BiasDropoutsAndFlyingPixelsAsAsked) {
  const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(0, 0, 1000), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  const Assembly step = WallWithBlock(100);
  DepthCameraOptions plain;
  plain.noise_floor_mm = plain.noise_at_1m_mm = plain.depth_step_mm = 0;  // exact depth: the effects alone
  const cv::Mat exact = SimDepthCamera(step, KinectOneDepthCamera(), plain).RenderExact(cam_from_world);
  const cv::Mat before = SimDepthCamera(step, KinectOneDepthCamera(), plain).Capture(cam_from_world);
  DepthCameraOptions real = plain;
  real.bias_mm = 3;                   // the wall
  real.part_bias_mm["block"] = 10;    // the block, printed plastic
  real.edge_dropout_px = 2;
  real.flying_pixel_share = 0.5;
  const cv::Mat after = SimDepthCamera(step, KinectOneDepthCamera(), real).Capture(cam_from_world);
  const Camera camera = KinectOneDepthCamera();
  int block_pixels = 0, wall_pixels = 0, flying = 0, edges = 0, extra_lost = 0;
  for (int y = 3; y < exact.rows - 3; ++y)
    for (int x = 3; x < exact.cols - 3; ++x) {
      const float z = exact.at<float>(y, x), b = before.at<float>(y, x), a = after.at<float>(y, x);
      // Along the ray: z grows by bias x cos(the ray's angle to the axis).
      const double u = (x - camera.cx()) / camera.fx(), v = (y - camera.cy()) / camera.fy();
      const double cosine = 1 / std::sqrt(1 + u * u + v * v);
      if (b > 0 && a > 0) {
        if (z < 950) {
          EXPECT_NEAR(a - z, 10 * cosine, 1e-3) << x << "," << y;
          ++block_pixels;
        } else {
          EXPECT_NEAR(a - z, 3 * cosine, 1e-3) << x << "," << y;
          ++wall_pixels;
        }
      }
      if (b == 0 && a > 0) {
        // A flying pixel: an edge pixel whose depth lies between the block's top (900 mm)
        // and the wall (1000 mm), plus its part's bias (at most the block's 10 mm).
        ++flying;
        EXPECT_GT(a, 900);
        EXPECT_LT(a, 1010.01);
      }
      if (b > 0 && a == 0) ++extra_lost;  // lost to the wider holes
      edges += b == 0;
    }
  EXPECT_GT(block_pixels, 1000);
  EXPECT_GT(wall_pixels, 10000);
  // Half the edge pixels fly (not those of the wider band); the band loses two pixels on
  // each side of the outline's ~4 x 75 px.
  EXPECT_NEAR(flying, 0.5 * edges, 0.15 * edges);
  EXPECT_GT(extra_lost, 2 * 4 * 70);
  // Without the effects, the depth is what it was.
  EXPECT_EQ(cv::countNonZero(SimDepthCamera(step, KinectOneDepthCamera(), plain).Capture(cam_from_world) != before), 0);
  DepthCameraOptions bad;
  bad.flying_pixel_share = 1.5;
  EXPECT_THROW(bad.Check(), InputError);
  bad = {};
  bad.part_bias_mm["x"] = 1e6;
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
