#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/partitioned_render.h"
#include "cadinspect/testing/scenes.h"

namespace cadinspect {
namespace {

Assembly Scene() {
  return testing::MakeScene({{MakeBox({60, 40, 10}, {-30, -20, 0}), Rigid3()},
                             {MakeCylinder(8, 30, 48, 10), Rigid3()},
                             {MakeBox({10, 10, 25}, {12, -5, 10}), Rigid3()}});
}

double Agreement(const cv::Mat& a, const cv::Mat& b) {
  return 1.0 - static_cast<double>(cv::countNonZero(a != b)) / static_cast<double>(a.total());
}

TEST(PartitionedRenderTest, TilesGiveTheWholeImage) {
  const Assembly scene = Scene();
  const Raycaster raycaster(scene);
  const Camera camera = Camera::Pinhole(333, 250, 400, 400, 170.2, 120.7);
  const Rigid3 pose = Rigid3::LookAt({80, -120, 150}, {0, 0, 10}, {0, 0, 1});
  RenderOptions options;
  options.shaded = false;
  const RenderBuffers whole = Render(raycaster, camera, pose, options);
  const std::vector<cv::Rect> tiles = SplitImage({camera.width(), camera.height()}, 64);
  ASSERT_EQ(tiles.size(), 6u * 4u);  // 333 = 5 x 64 + 13, 250 = 3 x 64 + 58
  EXPECT_EQ(tiles.back(), cv::Rect(320, 192, 13, 58));
  const RenderBuffers greedy = RenderAssigned(raycaster, camera, pose, tiles,
                                              GreedyAssign(std::vector<double>(tiles.size(), 1.0), 2), options);
  const RenderBuffers stealing = RenderTilesStealing(raycaster, camera, pose, tiles, options);
  for (const RenderBuffers* b : {&greedy, &stealing}) {
    EXPECT_GE(Agreement(b->part_id, whole.part_id), 0.999);
    EXPECT_GE(Agreement(b->triangle_id, whole.triangle_id), 0.999);
    cv::Mat diff;
    cv::absdiff(b->depth, whole.depth, diff);
    EXPECT_GE(Agreement(diff > 1e-3f * 200, cv::Mat::zeros(diff.size(), CV_8U)), 0.999);
  }
  // Some pixels of every part are drawn (the scene is in view).
  for (int part = 0; part < 3; ++part) EXPECT_GT(cv::countNonZero(greedy.part_id == part), 100) << part;
}

TEST(PartitionedRenderTest, GreedyIsLongestProcessingTimeFirst) {
  const auto assignment = GreedyAssign({3, 5, 3, 4, 3}, 2);
  ASSERT_EQ(assignment.size(), 2u);
  // 5 -> w0; 4 -> w1; 3 -> w1 (7); 3 -> w0 (8); 3 -> w1 (10).
  EXPECT_EQ(assignment[0], (std::vector<int>{1, 2}));
  EXPECT_EQ(assignment[1], (std::vector<int>{3, 0, 4}));
  EXPECT_EQ(GreedyAssign({1, 1, 1}, 5).size(), 5u);
}

TEST(PartitionedRenderTest, LatencyModelRecoversAQuadratic) {
  std::vector<SubImageFeatures> f;
  std::vector<double> t;
  for (int i = 0; i < 40; ++i) {
    SubImageFeatures s;
    s.contrast = 10 + 3.7 * i;
    s.brightness = 200 - 4.1 * i + (i % 3) * 7;
    s.edges = (i * 37) % 50;
    f.push_back(s);
    const double a = s.contrast / 100, b = s.brightness / 100, c = s.edges / 100;
    t.push_back(0.002 + 0.001 * a + 0.0005 * b + 0.003 * c + 0.0002 * a * a + 0.0004 * a * c);
  }
  const RenderLatencyModel model = RenderLatencyModel::Fit(f, t);
  for (std::size_t i = 0; i < f.size(); ++i) EXPECT_NEAR(model.Predict(f[i]), t[i], 1e-9);
  EXPECT_NEAR(model.coefficients()[0], 0.002, 1e-8);
  EXPECT_NEAR(model.coefficients()[3], 0.003, 1e-8);
  // Features of a real tile: a half-black, half-white square has contrast 127.5, mean
  // 127.5 and edges along the boundary.
  cv::Mat tile(100, 100, CV_8U, cv::Scalar(0));
  tile(cv::Rect(50, 0, 50, 100)).setTo(255);
  const SubImageFeatures s = ComputeSubImageFeatures(tile);
  EXPECT_NEAR(s.brightness, 127.5, 1e-9);
  EXPECT_NEAR(s.contrast, 127.5, 1e-9);
  EXPECT_GT(s.edges, 5);
  EXPECT_LT(s.edges, 40);
}

}  // namespace
}  // namespace cadinspect
