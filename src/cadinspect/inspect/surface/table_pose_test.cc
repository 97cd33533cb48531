#include "cadinspect/inspect/surface/table_pose.h"

#include <gtest/gtest.h>

#include <functional>

#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/sim/turntable.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {


Camera TestCamera() { return Camera::Telecentric(800, 600, 16.0, 16.0, 399.5, 299.5); }

Rigid3 TestCamFromTable() {
  const double tilt = 35.0 * std::numbers::pi / 180.0;
  return Rigid3::LookAt(Eigen::Vector3d(0, -100 * std::sin(tilt), 100 * std::cos(tilt)),
                        Eigen::Vector3d(0, 0, 5), Eigen::Vector3d(0, 0, 1));
}

const Mesh& TestPart() {
  static const Mesh part = MakeTurntablePart();
  return part;
}

// The part at (x, y, theta) on a dark table, shaded, 8-bit with seeded noise (sigma 2).
cv::Mat RenderScene(bool with_part, double x_mm, double y_mm, double theta_deg,
                    std::uint64_t seed) {
  Assembly assembly;
  assembly.name = "turntable";
  Part table;
  table.name = "table";
  table.mesh = std::make_shared<const Mesh>(
      MakeBox(Eigen::Vector3d(300, 300, 2), Eigen::Vector3d(-150, -150, -2.001)));
  table.material = Material{0.1, 0.0, 10.0};
  assembly.AddPart(table);
  if (with_part) {
    Part part;
    part.name = "part";
    part.mesh = std::make_shared<const Mesh>(TestPart());
    part.world_from_part = TableFromPart(x_mm, y_mm, theta_deg, Rigid3::Identity());
    part.material = Material{0.5, 0.3, 30.0};
    part.inspect = true;
    assembly.AddPart(part);
  }
  const Raycaster raycaster(assembly);
  RenderOptions options;
  options.depth = options.part_id = options.triangle_id = options.normal = false;
  // Lights low from two sides, so that the side faces are lit too: the faces differ
  // in grey, all brighter than the table.
  options.shading.ambient = 0.35;
  options.shading.ring_light = 0.35;
  options.shading.directional = {DirectionalLight{Eigen::Vector3d(1, 1, -0.7), 0.35},
                                 DirectionalLight{Eigen::Vector3d(-1, -0.6, -0.7), 0.3}};
  const RenderBuffers buffers = Render(raycaster, TestCamera(), TestCamFromTable(), options);
  cv::Mat image(buffers.shaded.size(), CV_8U);
  for (int r = 0; r < image.rows; ++r) {
    Random random = Random::Stream(seed, static_cast<std::uint64_t>(r));
    for (int c = 0; c < image.cols; ++c) {
      const double grey = 255.0 * buffers.shaded.at<float>(r, c) + random.Normal(0.0, 2.0);
      image.at<std::uint8_t>(r, c) =
          static_cast<std::uint8_t>(std::clamp(std::lround(grey), 0L, 255L));
    }
  }
  return image;
}

double AngleError(double a_deg, double b_deg) {
  const double d = std::remainder(a_deg - b_deg, 360.0);
  return std::abs(d);
}

TEST(TablePoseTest, ExactStartRecoversPose) {
  const double x = 2.0, y = -3.0, theta = 37.0;
  const cv::Mat image = RenderScene(true, x, y, theta, 1);
  const TablePoseResult result = EstimateTablePose(
      image, TestPart(), TestCamera(), TestCamFromTable(), Rigid3::Identity(), x, y, theta);
  ASSERT_TRUE(result.found) << result.why;
  EXPECT_NEAR(result.x_mm, x, 0.1);
  EXPECT_NEAR(result.y_mm, y, 0.1);
  EXPECT_LT(AngleError(result.theta_deg, theta), 0.1);
  EXPECT_GE(result.matched_corners, 3);
  EXPECT_EQ(result.image_corners, static_cast<int>(result.corners_px.size()));
  EXPECT_LT(result.rms_px, 2.0);
  const Rigid3 truth = TableFromPart(x, y, theta, Rigid3::Identity());
  EXPECT_LT(result.table_from_part.TranslationDistanceTo(truth), 0.15);
  EXPECT_LT(result.table_from_part.RotationAngleTo(truth), 0.1 * std::numbers::pi / 180);
  std::printf(
      "exact start: error x %.4f y %.4f mm theta %.4f deg; corners %d matched %d rms "
      "%.3f px; outline %d points rms %.3f px; iterations %d + %d\n",
      result.x_mm - x, result.y_mm - y, result.theta_deg - theta, result.image_corners,
      result.matched_corners, result.rms_px, result.outline_points, result.outline_rms_px,
      result.iterations, result.outline_iterations);

  // Deterministic.
  const TablePoseResult again = EstimateTablePose(
      image, TestPart(), TestCamera(), TestCamFromTable(), Rigid3::Identity(), x, y, theta);
  EXPECT_EQ(again.x_mm, result.x_mm);
  EXPECT_EQ(again.y_mm, result.y_mm);
  EXPECT_EQ(again.theta_deg, result.theta_deg);
}

// The paper's +-20 mm / +-20 degree range, with and without the outline refinement.
TEST(TablePoseTest, ConvergesFromStartsTwentyMillimetresAndDegreesOff) {
  struct Truth {
    double x, y, theta;
  };
  const Truth truths[] = {
      {0.0, 0.0, 0.0}, {3.0, -2.0, 37.0}, {-4.0, 3.0, 123.0}, {2.5, 4.0, 250.0}};
  const double offsets[][3] = {{20, 20, 20},  {-20, -20, -20}, {20, -20, -20},
                               {-20, 20, 20}, {20, 0, -20},    {0, -20, 20}};
  std::vector<cv::Mat> images;
  std::uint64_t seed = 10;
  for (const Truth& truth : truths)
    images.push_back(RenderScene(true, truth.x, truth.y, truth.theta, seed++));
  for (const bool refine : {true, false}) {
    TablePoseOptions options;
    options.refine_outline = refine;
    double worst_position = 0, worst_angle = 0;
    double total_s = 0;
    int runs = 0;
    for (std::size_t t = 0; t < std::size(truths); ++t) {
      const Truth& truth = truths[t];
      double pose_position = 0, pose_angle = 0;
      for (const auto& offset : offsets) {
        const auto start = std::chrono::steady_clock::now();
        const TablePoseResult result = EstimateTablePose(
            images[t], TestPart(), TestCamera(), TestCamFromTable(), Rigid3::Identity(),
            truth.x + offset[0], truth.y + offset[1], truth.theta + offset[2], options);
        total_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        ++runs;
        ASSERT_TRUE(result.found) << "truth theta " << truth.theta << " offset " << offset[0] << " "
                                  << offset[1] << " " << offset[2] << ": " << result.why;
        const double angle = AngleError(result.theta_deg, truth.theta);
        EXPECT_LT(std::abs(result.x_mm - truth.x), 0.1) << "theta " << truth.theta;
        EXPECT_LT(std::abs(result.y_mm - truth.y), 0.1) << "theta " << truth.theta;
        EXPECT_LT(angle, 0.1) << "theta " << truth.theta << " offset " << offset[2];
        pose_position =
            std::max(pose_position, std::hypot(result.x_mm - truth.x, result.y_mm - truth.y));
        pose_angle = std::max(pose_angle, angle);
      }
      std::printf("  %s, truth (%.1f, %.1f, %.0f): worst %.4f mm, %.4f deg\n",
                  refine ? "outline" : "corners only", truth.x, truth.y, truth.theta, pose_position,
                  pose_angle);
      worst_position = std::max(worst_position, pose_position);
      worst_angle = std::max(worst_angle, pose_angle);
    }
    std::printf(
        "%s: from +-20 mm / +-20 deg starts (%d runs): worst position error %.4f mm, "
        "worst angle error %.4f deg; %.1f ms per estimate\n",
        refine ? "with outline refinement" : "corners only (paper)", runs, worst_position,
        worst_angle, 1000.0 * total_s / runs);
  }
}

// The coarse start is what the range needs: without the theta scan a start 20 degrees
// off does not reach the pose.
TEST(TablePoseTest, WithoutTheScanTwentyDegreesOffFails) {
  const cv::Mat image = RenderScene(true, 3.0, -2.0, 37.0, 11);
  TablePoseOptions options;
  options.scan_range_deg = 0;
  const TablePoseResult result =
      EstimateTablePose(image, TestPart(), TestCamera(), TestCamFromTable(), Rigid3::Identity(),
                        3.0, -2.0, 57.0, options);
  EXPECT_TRUE(!result.found || AngleError(result.theta_deg, 37.0) > 1.0)
      << "theta " << result.theta_deg;
  std::printf("no scan, 20 deg off: found %d, theta %.3f deg, %s\n", result.found, result.theta_deg,
              result.why.c_str());
}

TEST(TablePoseTest, NoPartIsNotFound) {
  const cv::Mat image = RenderScene(false, 0, 0, 0, 3);
  const TablePoseResult result = EstimateTablePose(image, TestPart(), TestCamera(),
                                                   TestCamFromTable(), Rigid3::Identity(), 0, 0, 0);
  EXPECT_FALSE(result.found);
  EXPECT_FALSE(result.why.empty());
  std::printf("empty table: %s\n", result.why.c_str());

  const cv::Mat black = cv::Mat::zeros(600, 800, CV_8U);
  const TablePoseResult none = EstimateTablePose(black, TestPart(), TestCamera(),
                                                 TestCamFromTable(), Rigid3::Identity(), 0, 0, 0);
  EXPECT_FALSE(none.found);
  EXPECT_FALSE(none.why.empty());
}

TEST(TablePoseTest, ColourImageGivesTheSamePose) {
  const cv::Mat grey = RenderScene(true, -1.0, 1.0, 300.0, 4);
  cv::Mat colour;
  cv::Mat channels[] = {grey, grey, grey};
  cv::merge(channels, 3, colour);
  const TablePoseResult a = EstimateTablePose(grey, TestPart(), TestCamera(), TestCamFromTable(),
                                              Rigid3::Identity(), 5.0, -5.0, 290.0);
  const TablePoseResult b = EstimateTablePose(colour, TestPart(), TestCamera(), TestCamFromTable(),
                                              Rigid3::Identity(), 5.0, -5.0, 290.0);
  ASSERT_TRUE(a.found) << a.why;
  ASSERT_TRUE(b.found) << b.why;
  EXPECT_EQ(a.x_mm, b.x_mm);
  EXPECT_EQ(a.theta_deg, b.theta_deg);
  EXPECT_NEAR(a.x_mm, -1.0, 0.1);
  EXPECT_LT(AngleError(a.theta_deg, 300.0), 0.1);
}

void ExpectInputError(const cv::Mat& image, const TablePoseOptions& options,
                      const std::string& file, const std::string& key) {
  try {
    EstimateTablePose(image, TestPart(), TestCamera(), TestCamFromTable(), Rigid3::Identity(), 0, 0,
                      0, options);
    ADD_FAILURE() << "no InputError for " << file << " " << key;
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), file);
    EXPECT_EQ(error.key(), key);
  }
}

TEST(TablePoseTest, BadOptionsAndImagesAreInputErrors) {
  const cv::Mat good = cv::Mat::zeros(600, 800, CV_8U);
  const TablePoseOptions defaults;
  EXPECT_NO_THROW(defaults.Check());
  // Each bad field, alone, is an InputError naming it.
  const std::vector<std::pair<std::string, std::function<void(TablePoseOptions&)>>> bad = {
      {"threshold", [](TablePoseOptions& o) { o.threshold = 300; }},
      {"morphology_radius_px", [](TablePoseOptions& o) { o.morphology_radius_px = -1; }},
      {"harris_block_size", [](TablePoseOptions& o) { o.harris_block_size = 4; }},
      {"corner_quality", [](TablePoseOptions& o) { o.corner_quality = 0; }},
      {"match_gate_px", [](TablePoseOptions& o) { o.match_gate_px = std::nan(""); }},
      {"scan_step_deg", [](TablePoseOptions& o) { o.scan_step_deg = 0; }},
      {"max_iterations", [](TablePoseOptions& o) { o.max_iterations = 0; }},
      {"min_matched_corners", [](TablePoseOptions& o) { o.min_matched_corners = 1; }},
      {"max_corner_median_px", [](TablePoseOptions& o) { o.max_corner_median_px = 0; }}};
  for (const auto& [key, spoil] : bad) {
    TablePoseOptions o;
    spoil(o);
    ExpectInputError(good, o, "<options>", key);
  }
  ExpectInputError(cv::Mat(), defaults, "<image>", "");
  ExpectInputError(cv::Mat::zeros(600, 800, CV_16U), defaults, "<image>", "type");
  ExpectInputError(cv::Mat::zeros(600, 800, CV_32F), defaults, "<image>", "type");
  ExpectInputError(cv::Mat::zeros(300, 400, CV_8U), defaults, "<image>", "size");
  EXPECT_THROW(EstimateTablePose(good, Mesh(), TestCamera(), TestCamFromTable(), Rigid3::Identity(),
                                 0, 0, 0),
               InputError);
}

}  // namespace
}  // namespace cadinspect
