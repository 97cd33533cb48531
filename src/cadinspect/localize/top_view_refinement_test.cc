// Top-view refinement (paper 001 §3.2): a part placed at known (x, y, angle) on a
// simulated table is found again from a downward capture taken above a rough estimate;
// iterating converges; eq. 5-6 read the angle of a known similarity; failures are values.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <utility>
#include <vector>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/localize/top_view_refinement.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/true_scene.h"
#include "cadinspect/testing/scenes.h"
#include "cadinspect/util/error.h"
#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

using testing::kDeg;
constexpr double kCameraHeightMm = 250;
constexpr double kPlateTopMm = 8;

// A webcam like the paper's Logitech C930e: 1920 x 1080, fx = fy = 1400.
Camera Webcam() { return Camera::Pinhole(1920, 1080, 1400, 1400, 959.5, 539.5); }

Material Grey(double albedo) { return Material{albedo, 0.05, 20}; }

// The part in its own frame (bottom at z = 0): an L-shaped plate with raised details of
// different sizes and greys, none symmetric about the origin: a few large ones and a
// seeded scatter of small ones (like the components of a board), all 1-3 mm high.
Assembly MakeTestPart() {
  const std::vector<Eigen::Vector2d> l_shape = {{-30, -20}, {30, -20}, {30, 2},
                                                {-5, 2},    {-5, 25},  {-30, 25}};
  const std::vector<Eigen::Vector2d> triangle = {{0, 0}, {9, 0}, {2, 7}};
  const Rigid3 on_top = Rigid3::Translation({0, 0, kPlateTopMm});
  std::vector<testing::PlacedMesh> placed;
  // Footprints taken so far (centre, radius) in the plate plane.
  std::vector<std::pair<Eigen::Vector2d, double>> taken;
  placed.push_back({MakePrism(l_shape, kPlateTopMm), Rigid3(), Grey(0.55)});
  placed.push_back(
      {MakeCylinder(5, 3, 48), Rigid3::Translation({16, -10, kPlateTopMm}), Grey(0.9)});
  taken.push_back({{16, -10}, 5});
  placed.push_back({MakeBox({12, 6, 2.5}, {-26, -16, 0}), on_top, Grey(0.85)});
  taken.push_back({{-20, -13}, 6.8});
  placed.push_back(
      {MakeBox({5, 5, 2}, {0, 0, 0}),
       Rigid3(Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
              {-14, 4, kPlateTopMm}),
       Grey(0.25)});
  taken.push_back({{-14.9, 7.9}, 3.6});
  placed.push_back(
      {MakePrism(triangle, 1.5), Rigid3::Translation({2, -15, kPlateTopMm}), Grey(0.2)});
  taken.push_back({{5, -12}, 5});
  placed.push_back({MakeBox({3, 14, 1.2}, {-28, 2, 0}), on_top, Grey(0.95)});
  taken.push_back({{-26.5, 5}, 3.5});
  taken.push_back({{-26.5, 13}, 3.5});
  // The L as two rectangles (min x, min y, max x, max y).
  const std::vector<Eigen::Vector4d> arms = {{-30, -20, 30, 2}, {-30, 2, -5, 25}};
  auto fits = [&](const Eigen::Vector2d& c, double r) {
    bool inside = false;
    for (const Eigen::Vector4d& a : arms)
      inside |= c.x() - r > a[0] + 1 && c.y() - r > a[1] + 1 && c.x() + r < a[2] - 1 &&
                c.y() + r < a[3] - 1;
    if (!inside) return false;
    for (const auto& [centre, radius] : taken)
      if ((centre - c).norm() < radius + r + 1.2) return false;
    return true;
  };
  Random random(7);
  for (int tries = 0; tries < 2000 && taken.size() < 45; ++tries) {
    const Eigen::Vector2d c(random.Uniform(-29, 29), random.Uniform(-19, 24));
    const double r = random.Uniform(1.0, 2.6);
    if (!fits(c, r)) continue;
    taken.push_back({c, r});
    double albedo = random.Uniform(0.05, 0.95);
    if (std::abs(albedo - 0.55) < 0.2) albedo = albedo < 0.55 ? albedo - 0.2 : albedo + 0.2;
    albedo = std::clamp(albedo, 0.05, 0.97);
    const double height = random.Uniform(0.8, 2.0);
    if (random.Below(2) == 0) {
      placed.push_back({MakeCylinder(r, height, 32),
                        Rigid3::Translation({c.x(), c.y(), kPlateTopMm}), Grey(albedo)});
    } else {
      const double side = r * std::sqrt(2.0) * random.Uniform(0.7, 1.0);
      const double turn = random.Uniform(0, 90) * kDeg;
      placed.push_back({MakeCenteredBox({side, r * std::sqrt(2.0), height}),
                        Rigid3(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                               {c.x(), c.y(), kPlateTopMm + height / 2}),
                        Grey(albedo)});
    }
  }
  Assembly part = testing::MakeScene(std::move(placed));
  part.name = "test_part";
  return part;
}

// The table (grey, top at z = 0) with the part placed at table_from_part (or no part).
TrueScene MakeTableScene(const Assembly& part, const Rigid3* table_from_part) {
  Assembly scene;
  scene.name = "table_scene";
  Part table;
  table.name = "table";
  table.mesh = std::make_shared<const Mesh>(MakeBox({600, 600, 10}, {-300, -300, -10}));
  table.material = Grey(0.25);
  scene.AddPart(std::move(table));
  if (table_from_part != nullptr) {
    for (const Part& component : part.parts) {
      Part placed = component;
      placed.world_from_part = *table_from_part * component.world_from_part;
      scene.AddPart(std::move(placed));
    }
  }
  return MakeTrueScene(scene, {});
}

Rigid3 PartPose(double x, double y, double angle_rad) {
  return Rigid3(Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
                {x, y, 0});
}

double AngleDifferenceDeg(double a, double b) {
  return std::remainder(a - b, 2 * std::numbers::pi) / kDeg;
}

struct Fixture {
  Assembly part = MakeTestPart();
  Camera camera = Webcam();
  TopViewReference reference = [this] {
    TopViewReferenceOptions options;
    options.camera_height_mm = kCameraHeightMm;
    options.top_height_mm = kPlateTopMm;
    options.shading.background = 0.22;  // about the table's grey under the ring light
    return RenderTopViewReference(part, camera, options);
  }();
};

const Fixture& Shared() {
  static const Fixture fixture;
  return fixture;
}

struct Case {
  double x, y, angle_deg;     // the truth
  double dx, dy, dangle_deg;  // the rough estimate's error
  bool camera_follows_angle;  // camera yaw = rough angle (else yaw 0, the paper's fixed camera)
};

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = {
      {0, 0, 0, 5, -3, 3, true},
      {35, -20, 37, -4, 6, -4, false},
      {-40, 25, 90, 3, 2.5, 2, true},
      {20, 45, -120, -6, -5, 5, false},
  };
  return cases;
}

TopViewResult CaptureAndEstimate(const Fixture& fixture, const SimCamera& sim, double cam_x,
                                 double cam_y, double yaw_rad, std::uint64_t shot) {
  const Rigid3 cam_from_table = DownwardCameraFromTable(cam_x, cam_y, kCameraHeightMm, yaw_rad);
  const cv::Mat captured = sim.Capture(cam_from_table, shot);
  return EstimateTopView(captured, fixture.camera, cam_from_table, fixture.reference);
}

TEST(TopViewTest, DownwardCameraConvention) {
  const Camera camera = Webcam();
  Eigen::Vector2d centre, right, up;
  const Rigid3 yaw0 = DownwardCameraFromTable(10, -5, 250);
  ASSERT_TRUE(camera.Project(yaw0 * Eigen::Vector3d(10, -5, 0), &centre));
  EXPECT_NEAR(centre.x(), camera.cx(), 1e-9);
  EXPECT_NEAR(centre.y(), camera.cy(), 1e-9);
  ASSERT_TRUE(camera.Project(yaw0 * Eigen::Vector3d(20, -5, 0), &right));
  ASSERT_TRUE(camera.Project(yaw0 * Eigen::Vector3d(10, 5, 0), &up));
  EXPECT_NEAR(right.x() - centre.x(), 10 * 1400 / 250.0, 1e-9);  // table +x: image right
  EXPECT_NEAR(up.y() - centre.y(), -10 * 1400 / 250.0, 1e-9);    // table +y: image up
  EXPECT_NEAR((yaw0.Inverse().Rotate(Eigen::Vector3d::UnitZ()) - Eigen::Vector3d(0, 0, -1)).norm(),
              0, 1e-12);
  // At yaw 90 deg the image x axis is table +y.
  const Rigid3 yaw90 = DownwardCameraFromTable(0, 0, 250, 90 * kDeg);
  ASSERT_TRUE(camera.Project(yaw90 * Eigen::Vector3d(0, 10, 0), &right));
  EXPECT_NEAR(right.x() - camera.cx(), 56, 1e-9);
  EXPECT_NEAR(right.y() - camera.cy(), 0, 1e-9);
}

TEST(TopViewTest, ReferenceIsACropOfThePartAtTheOrigin) {
  const Fixture& fixture = Shared();
  const TopViewReference& reference = fixture.reference;
  EXPECT_EQ(reference.image.type(), CV_8U);
  // The part is ~60 x 45 mm at ~5.8 px/mm: the crop is its silhouette plus the margin.
  EXPECT_GT(reference.image.cols, 300);
  EXPECT_LT(reference.image.cols, 450);
  EXPECT_GT(reference.image.rows, 230);
  EXPECT_LT(reference.image.rows, 350);
  EXPECT_EQ(reference.image.cols, reference.camera.width());
  // The origin is inside, and projects where the full camera puts it minus the crop offset.
  EXPECT_TRUE(reference.camera.IsInside(reference.origin_px));
  Eigen::Vector2d full;
  ASSERT_TRUE(
      fixture.camera.Project(reference.cam_from_table * Eigen::Vector3d(0, 0, kPlateTopMm), &full));
  EXPECT_NEAR(full.x() - reference.origin_px.x(), fixture.camera.cx() - reference.camera.cx(),
              1e-9);
  EXPECT_NEAR(full.y() - reference.origin_px.y(), fixture.camera.cy() - reference.camera.cy(),
              1e-9);
  EXPECT_DOUBLE_EQ(reference.top_height_mm, kPlateTopMm);
  // A camera below the part's top is a configuration error.
  TopViewReferenceOptions low;
  low.camera_height_mm = 5;
  EXPECT_THROW(RenderTopViewReference(fixture.part, fixture.camera, low), InputError);
}

// Test 1: one capture per case from a camera above the rough estimate (3-8 mm and a few
// degrees off). Both the paper's estimate (eq. 5-6 on the SIFT homography) and the
// densely refined one must be within 0.3 mm and 0.3 deg; the refined one within 0.1.
TEST(TopViewTest, RecoversKnownPosesFromARoughEstimate) {
  const Fixture& fixture = Shared();
  SimCameraOptions sensor;
  sensor.noise_sigma = 0.01;
  for (std::size_t i = 0; i < Cases().size(); ++i) {
    const Case& c = Cases()[i];
    const Rigid3 table_from_part = PartPose(c.x, c.y, c.angle_deg * kDeg);
    const SimCamera sim(MakeTableScene(fixture.part, &table_from_part), fixture.camera, sensor);
    const double rough_angle = (c.angle_deg + c.dangle_deg) * kDeg;
    ASSERT_GE(std::hypot(c.dx, c.dy), 3.0);
    const TopViewResult result = CaptureAndEstimate(fixture, sim, c.x + c.dx, c.y + c.dy,
                                                    c.camera_follows_angle ? rough_angle : 0.0, i);
    ASSERT_TRUE(result.success) << "case " << i << ": " << ToString(result.stop) << " "
                                << result.message;
    EXPECT_TRUE(result.dense_refined) << result.dense_message;
    const double mm = std::hypot(result.x_mm - c.x, result.y_mm - c.y);
    const double deg = AngleDifferenceDeg(result.angle_rad, c.angle_deg * kDeg);
    const double sift_mm = std::hypot(result.sift_x_mm - c.x, result.sift_y_mm - c.y);
    const double sift_deg = AngleDifferenceDeg(result.sift_angle_rad, c.angle_deg * kDeg);
    std::printf(
        "case %zu (%.0f, %.0f, %.0f deg): SIFT %.4f mm, %.4f deg; refined %.4f mm, %.4f deg; "
        "%d inliers of %d matches (%d / %d keypoints), rms %.3f px; dense: %s\n",
        i, c.x, c.y, c.angle_deg, sift_mm, sift_deg, mm, deg, result.inliers, result.matches,
        result.reference_keypoints, result.captured_keypoints, result.rms_inlier_px,
        result.dense_message.c_str());
    EXPECT_LT(sift_mm, 0.3) << "case " << i;
    EXPECT_LT(std::abs(sift_deg), 0.3) << "case " << i;
    EXPECT_LT(mm, 0.1) << "case " << i;
    EXPECT_LT(std::abs(deg), 0.1) << "case " << i;
    EXPECT_GE(result.inliers, 30);
    EXPECT_LT(result.rms_inlier_px, 1.0);
    // The pose form agrees with the numbers, and P0 projects near the image centre (the
    // camera is a few mm off).
    EXPECT_NEAR(result.table_from_part.translation().x(), result.x_mm, 1e-12);
    EXPECT_NEAR(result.table_from_part.translation().y(), result.y_mm, 1e-12);
    EXPECT_NEAR(result.table_from_part.RotationAngleTo(table_from_part), std::abs(deg) * kDeg,
                1e-6);
    EXPECT_LT(
        (result.origin_in_capture_px - Eigen::Vector2d(fixture.camera.cx(), fixture.camera.cy()))
            .norm(),
        10 * 1400 / (kCameraHeightMm - kPlateTopMm));
    ASSERT_EQ(result.homography.rows, 3);
  }
}

// Test 2: the paper's loop: move the camera above the estimate (its image axes along the
// estimated angle) and estimate again, three times, from the worst rough start.
TEST(TopViewTest, IteratingAboveTheEstimateConverges) {
  const Fixture& fixture = Shared();
  const Case& c = Cases()[3];
  const Rigid3 table_from_part = PartPose(c.x, c.y, c.angle_deg * kDeg);
  const SimCamera sim(MakeTableScene(fixture.part, &table_from_part), fixture.camera,
                      SimCameraOptions{});
  double x = c.x + c.dx, y = c.y + c.dy, angle = 0;  // a fixed camera yaw to start with
  double mm = 0, deg = 0;
  for (int iteration = 0; iteration < 3; ++iteration) {
    const TopViewResult result = CaptureAndEstimate(fixture, sim, x, y, angle, 100 + iteration);
    ASSERT_TRUE(result.success) << "iteration " << iteration << ": " << result.message;
    x = result.x_mm;
    y = result.y_mm;
    angle = result.angle_rad;
    mm = std::hypot(x - c.x, y - c.y);
    deg = AngleDifferenceDeg(angle, c.angle_deg * kDeg);
    std::printf("iteration %d: %.4f mm, %.4f deg (SIFT only: %.4f mm, %.4f deg)\n", iteration + 1,
                mm, deg, std::hypot(result.sift_x_mm - c.x, result.sift_y_mm - c.y),
                AngleDifferenceDeg(result.sift_angle_rad, c.angle_deg * kDeg));
  }
  EXPECT_LT(mm, 0.1);
  EXPECT_LT(std::abs(deg), 0.1);
}

// Eq. 5-6 alone: the "capture" is the reference image itself turned by a known angle
// about a pixel and shifted, seen by the reference camera on a larger canvas; the image
// turn is a turn of the top plane about the point under that pixel.
TEST(TopViewTest, ReadsTheAngleOfAKnownSimilarity) {
  const Fixture& fixture = Shared();
  const TopViewReference& reference = fixture.reference;
  constexpr int kPad = 120;
  const Camera& rc = reference.camera;
  const Camera canvas = Camera::Pinhole(rc.width() + 2 * kPad, rc.height() + 2 * kPad, rc.fx(),
                                        rc.fy(), rc.cx() + kPad, rc.cy() + kPad);
  for (double angle_deg : {25.0, -140.0}) {
    // Displayed counter-clockwise (OpenCV's positive angle, y down) is counter-clockwise on
    // the table (y up in a yaw-0 top view).
    const cv::Point2f pivot(static_cast<float>(reference.origin_px.x() + 30),
                            static_cast<float>(reference.origin_px.y() - 12));
    cv::Mat m = cv::getRotationMatrix2D(pivot, angle_deg, 1.0);
    m.at<double>(0, 2) += kPad + 17.5;
    m.at<double>(1, 2) += kPad - 9.25;
    cv::Mat warped;
    cv::warpAffine(reference.image, warped, m, cv::Size(canvas.width(), canvas.height()),
                   cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(56));
    TopViewOptions sift_only;
    sift_only.dense_iterations = 0;
    const TopViewResult paper =
        EstimateTopView(warped, canvas, reference.cam_from_table, reference, sift_only);
    const TopViewResult result =
        EstimateTopView(warped, canvas, reference.cam_from_table, reference);
    ASSERT_TRUE(paper.success) << paper.message;
    ASSERT_TRUE(result.success) << result.message;
    EXPECT_FALSE(paper.dense_refined);
    EXPECT_EQ(paper.sift_angle_rad, paper.angle_rad);
    EXPECT_TRUE(result.dense_refined) << result.dense_message;
    const double paper_deg = AngleDifferenceDeg(paper.angle_rad, angle_deg * kDeg);
    const double deg = AngleDifferenceDeg(result.angle_rad, angle_deg * kDeg);
    // Expected position: the warped origin pixel, back in the reference camera, on the top plane.
    const double u = m.at<double>(0, 0) * reference.origin_px.x() +
                     m.at<double>(0, 1) * reference.origin_px.y() + m.at<double>(0, 2) - kPad;
    const double v = m.at<double>(1, 0) * reference.origin_px.x() +
                     m.at<double>(1, 1) * reference.origin_px.y() + m.at<double>(1, 2) - kPad;
    const double scale = (kCameraHeightMm - kPlateTopMm) / rc.fx();
    const double x = (u - rc.cx()) * scale, y = -(v - rc.cy()) * scale;
    const double mm = std::hypot(result.x_mm - x, result.y_mm - y);
    const double paper_mm = std::hypot(paper.x_mm - x, paper.y_mm - y);
    std::printf(
        "similarity %.0f deg: SIFT %.4f deg, %.4f mm off; refined %.4f deg, %.4f mm off; %d "
        "inliers of %d "
        "matches\n",
        angle_deg, paper_deg, paper_mm, deg, mm, result.inliers, result.matches);
    EXPECT_LT(std::abs(paper_deg), 0.05);
    EXPECT_LT(paper_mm, 0.05);
    EXPECT_LT(std::abs(deg), 0.02);
    EXPECT_LT(mm, 0.01);
    EXPECT_NEAR(result.origin_in_capture_px.x(), u + kPad, 0.3);
    EXPECT_NEAR(result.origin_in_capture_px.y(), v + kPad, 0.3);
  }
}

TEST(TopViewTest, NoPartInViewFailsWithTheCounts) {
  const Fixture& fixture = Shared();
  const SimCamera sim(MakeTableScene(fixture.part, nullptr), fixture.camera, SimCameraOptions{});
  const TopViewResult result = CaptureAndEstimate(fixture, sim, 0, 0, 0, 0);
  EXPECT_FALSE(result.success);
  EXPECT_NE(result.stop, TopViewStop::kEstimated);
  EXPECT_NE(result.message.find("needed"), std::string::npos) << result.message;
  std::printf("no part: %s: %s\n", ToString(result.stop).c_str(), result.message.c_str());
  // A blank image too, and an image of the wrong size.
  const Camera small_camera = Camera::Pinhole(640, 480, 700, 700, 319.5, 239.5);
  const cv::Mat blank(small_camera.height(), small_camera.width(), CV_8U, cv::Scalar(60));
  const TopViewResult blank_result =
      EstimateTopView(blank, small_camera, DownwardCameraFromTable(0, 0, 250), fixture.reference);
  EXPECT_FALSE(blank_result.success);
  EXPECT_EQ(blank_result.stop, TopViewStop::kTooFewFeatures);
  EXPECT_NE(blank_result.message.find(", 0 in the capture"), std::string::npos)
      << blank_result.message;
  const TopViewResult small =
      EstimateTopView(cv::Mat(10, 10, CV_8U), fixture.camera, DownwardCameraFromTable(0, 0, 250),
                      fixture.reference);
  EXPECT_EQ(small.stop, TopViewStop::kBadImage);
}

// The same part turned over (a mirror image of its top) is not the part on its top: the
// few SIFT matches a mirror image gives must not produce a pose.
TEST(TopViewTest, AMirroredTopIsNotAPose) {
  const TopViewReference& reference = Shared().reference;
  cv::Mat mirrored;
  cv::flip(reference.image, mirrored, 1);
  const TopViewResult result =
      EstimateTopView(mirrored, reference.camera, reference.cam_from_table, reference);
  std::printf("mirrored: %s: %s\n", ToString(result.stop).c_str(), result.message.c_str());
  EXPECT_FALSE(result.success);
  EXPECT_FALSE(result.message.empty());
}

// The same input gives the same result, whatever OpenCV's thread count (SIFT runs in
// parallel).
TEST(TopViewTest, IsDeterministic) {
  const TopViewReference& reference = Shared().reference;
  cv::Mat turned;
  const cv::Mat m = cv::getRotationMatrix2D(
      cv::Point2f(reference.image.cols / 2.0f, reference.image.rows / 2.0f), 33.0, 1.0);
  cv::warpAffine(reference.image, turned, m, reference.image.size(), cv::INTER_LINEAR,
                 cv::BORDER_CONSTANT, cv::Scalar(56));
  const TopViewResult a =
      EstimateTopView(turned, reference.camera, reference.cam_from_table, reference);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const TopViewResult b =
      EstimateTopView(turned, reference.camera, reference.cam_from_table, reference);
  cv::setNumThreads(threads);
  ASSERT_TRUE(a.success) << a.message;
  EXPECT_EQ(a.x_mm, b.x_mm);
  EXPECT_EQ(a.y_mm, b.y_mm);
  EXPECT_EQ(a.angle_rad, b.angle_rad);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.matches, b.matches);
  EXPECT_NEAR(a.angle_rad / kDeg, 33.0, 0.05);
}

TEST(TopViewTest, BadOptionsNameTheField) {
  auto key_of = [](const TopViewOptions& options) {
    return testing::InputErrorKey([&] { options.Check(); });
  };
  TopViewOptions options;
  EXPECT_EQ(key_of(options), "");
  for (double ratio : {0.0, -0.5, 1.0, 1.5}) {
    options = {};
    options.ratio = ratio;
    EXPECT_EQ(key_of(options), "ratio") << ratio;
  }
  options = {};
  options.min_inliers = 3;
  EXPECT_EQ(key_of(options), "min_inliers");
  options = {};
  options.ransac_reprojection_px = 0;
  EXPECT_EQ(key_of(options), "ransac_reprojection_px");
  options = {};
  options.sift_features = -1;
  EXPECT_EQ(key_of(options), "sift_features");
  options = {};
  options.max_scale_change = 0;
  EXPECT_EQ(key_of(options), "max_scale_change");
  options = {};
  options.dense_iterations = -1;
  EXPECT_EQ(key_of(options), "dense_iterations");
  options = {};
  options.final_inlier_px = -1;
  EXPECT_EQ(key_of(options), "final_inlier_px");
  // EstimateTopView checks its options.
  options = {};
  options.min_inliers = 2;
  const Fixture& fixture = Shared();
  EXPECT_THROW(EstimateTopView(fixture.reference.image, fixture.reference.camera,
                               fixture.reference.cam_from_table, fixture.reference, options),
               InputError);
}

}  // namespace
}  // namespace cadinspect
