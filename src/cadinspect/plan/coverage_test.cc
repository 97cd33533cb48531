#include "cadinspect/plan/coverage.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/geometry/segmentation.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/pore_station.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// 800 x 600 px, f = 2000 px: an 80 x 60 mm footprint at d_co = 200 mm.
Camera TestCamera() { return Camera::Pinhole(800, 600, 2000, 2000, 399.5, 299.5); }

// An open grid surface of n x m quads from a position function on [0,1]^2, oriented so
// that its normals point to +z (flat) or away from the axis (strip).
Mesh GridSurface(int n, int m, const std::function<Eigen::Vector3d(double, double)>& position) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Triangle> triangles;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= m; ++j) vertices.push_back(position(double(i) / n, double(j) / m).cast<float>());
  auto index = [&](int i, int j) { return static_cast<std::uint32_t>(i * (m + 1) + j); };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      triangles.push_back({index(i, j), index(i + 1, j), index(i + 1, j + 1)});
      triangles.push_back({index(i, j), index(i + 1, j + 1), index(i, j + 1)});
    }
  return Mesh::FromIndexed(std::move(vertices), std::move(triangles), "grid");
}

// A cylindrical strip about the y axis (through (0, 0, -radius)): the surface point at
// angle a from +z is (radius sin a, y, radius cos a - radius), normal (sin a, 0, cos a).
Mesh CylinderStrip(double radius, double half_angle_deg, double length, int segments = 96) {
  return GridSurface(segments, 8, [=](double s, double t) {
    const double a = (-half_angle_deg + 2 * half_angle_deg * s) * kDeg;
    return Eigen::Vector3d(radius * std::sin(a), length * (t - 0.5), radius * std::cos(a) - radius);
  });
}

Mesh FlatSquare(double side) {
  return GridSurface(8, 8, [=](double s, double t) { return Eigen::Vector3d(side * (s - 0.5), side * (t - 0.5), 0); });
}

struct Scene {
  explicit Scene(Mesh mesh) : assembly(ScreenAssembly(std::make_shared<const Mesh>(std::move(mesh)))), raycaster(assembly) {}
  Assembly assembly;
  Raycaster raycaster;
};

CoverageOptions TestOptions() {
  CoverageOptions options;
  options.plane_c.pixel_mm = 0.25;
  return options;
}

TEST(CoverageTest, PlaneCOfAFlatSquare) {
  const Scene scene(FlatSquare(50));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  EXPECT_GT(c.normal_in_world.z(), 1 - 1e-9);
  EXPECT_NEAR(c.pixel_mm, 0.25, 1e-12);
  EXPECT_NEAR(c.screen_pixels * c.pixel_mm * c.pixel_mm, 2500, 2500 * 0.02);
  // Raster columns along +x, rows along -y (world +y appears up).
  EXPECT_GT(c.right_in_world.x(), 1 - 1e-9);
  EXPECT_GT(-c.down_in_world.y(), 1 - 1e-9);
  // Each pixel's point projects back to the pixel.
  for (int y = 0; y < c.height(); y += 7)
    for (int x = 0; x < c.width(); x += 7) {
      if (!c.screen.at<std::uint8_t>(y, x)) continue;
      const cv::Vec3f p = c.point_in_world.at<cv::Vec3f>(y, x);
      Eigen::Vector2d pixel;
      ASSERT_TRUE(c.camera.Project(c.cam_from_world * Eigen::Vector3d(p[0], p[1], p[2]), &pixel));
      EXPECT_NEAR(pixel.x(), x, 1e-3);
      EXPECT_NEAR(pixel.y(), y, 1e-3);
      EXPECT_NEAR(p[2], 0.0, 1e-4);
    }
}

TEST(CoverageTest, ClosedSheetUsesThePrincipalNormalFacingUp) {
  // A closed 60 x 60 x 1 box: its normals cancel; plane C looks down on the top face.
  const Scene scene(MakeBox({60, 60, 1}, {-30, -30, -1}));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  EXPECT_GT(c.normal_in_world.z(), 1 - 1e-9);
  EXPECT_NEAR(c.screen_pixels * c.pixel_mm * c.pixel_mm, 3600, 3600 * 0.02);
}

TEST(CoverageTest, WindowsGrowUpToInspectedPixels) {
  cv::Mat screen = cv::Mat::ones(100, 100, CV_8UC1);
  cv::Mat inspected = cv::Mat::zeros(100, 100, CV_8UC1);
  // Nothing inspected: w_1 is the whole raster.
  WindowChoice w = SelectWindow(screen, inspected, 20);
  ASSERT_TRUE(w.found);
  EXPECT_EQ(w.rect, cv::Rect(0, 0, 100, 100));
  EXPECT_EQ(w.uninspected_px, 10000);
  EXPECT_EQ(w.windows, 25);
  // A central block x 10..89, y 20..79 inspected: the 100 x 20 top strip (first of the
  // equal top and bottom strips in row-major order).
  inspected(cv::Rect(10, 20, 80, 60)).setTo(1);
  w = SelectWindow(screen, inspected, 20);
  EXPECT_EQ(w.rect, cv::Rect(0, 0, 100, 20));
  EXPECT_EQ(w.uninspected_px, 2000);
  // Growing as a whole, the top-left window stops at its first inspected pixel.
  const WindowChoice whole = SelectWindow(screen, inspected, 20, WindowGrowth::kWhole);
  EXPECT_LE(whole.uninspected_px, 2000);
  // Grey pixels only count on the screen.
  screen(cv::Rect(0, 0, 100, 20)).setTo(0);
  w = SelectWindow(screen, inspected, 20);
  EXPECT_EQ(w.uninspected_px, 2000);  // now the bottom strip
  EXPECT_EQ(w.rect, cv::Rect(0, 80, 100, 20));
  inspected.setTo(1);
  EXPECT_FALSE(SelectWindow(screen, inspected, 20).found);
}

TEST(CoverageTest, InspectedPixelsFollowTheFootprintTheNormalsAndOcclusion) {
  const Scene scene(FlatSquare(100));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  const Camera camera = TestCamera();
  const Rigid3 above = Rigid3::LookAt({0, 0, 200}, {0, 0, 0}, {0, 1, 0});
  const cv::Mat seen = InspectedPixels(c, scene.raycaster, camera, above);
  EXPECT_NEAR(cv::countNonZero(seen) * c.pixel_mm * c.pixel_mm, 80 * 60, 80 * 60 * 0.02);
  // Tilted by 40 degrees (cosine distance 0.234 > 0.2): nothing.
  const Rigid3 tilted = Rigid3::LookAt({200 * std::sin(40 * kDeg), 0, 200 * std::cos(40 * kDeg)}, {0, 0, 0}, {0, 1, 0});
  EXPECT_EQ(cv::countNonZero(InspectedPixels(c, scene.raycaster, camera, tilted)), 0);
  // By 30 degrees: inside T1.
  const Rigid3 tilted30 = Rigid3::LookAt({200 * std::sin(30 * kDeg), 0, 200 * std::cos(30 * kDeg)}, {0, 0, 0}, {0, 1, 0});
  EXPECT_GT(cv::countNonZero(InspectedPixels(c, scene.raycaster, camera, tilted30)), 0);
  // The paper's Euclidean distance 0.2 is 11.5 degrees: 30 is too much.
  InspectableOptions euclidean;
  euclidean.metric = InspectableOptions::NormalMetric::kEuclidean;
  EXPECT_EQ(cv::countNonZero(InspectedPixels(c, scene.raycaster, camera, tilted30, euclidean)), 0);

  // A 20 x 20 mm plate 50 mm above the centre hides part of the view.
  Assembly with_cover = scene.assembly;
  Part cover;
  cover.name = "cover";
  cover.mesh = std::make_shared<const Mesh>(MakeBox({20, 20, 1}, {-10, -10, 50}));
  with_cover.AddPart(std::move(cover));
  const Raycaster covered(with_cover);
  const int hidden = cv::countNonZero(seen) - cv::countNonZero(InspectedPixels(c, covered, camera, above));
  // Its shadow from the camera centre (200 mm up) on z = 0 is 20 * 200 / 150 mm wide.
  const double shadow = std::pow(20.0 * 200 / 149, 2);
  EXPECT_NEAR(hidden * c.pixel_mm * c.pixel_mm, shadow, shadow * 0.05);

  // The image-space rule mapped back agrees with the plane-C rule on this flat screen.
  const cv::Mat image_mask = InspectableImageMask(c, scene.raycaster, camera, above);
  const cv::Mat mapped = PlaneCPixelsInImageMask(c, scene.raycaster, camera, above, image_mask);
  EXPECT_NEAR(cv::countNonZero(mapped), cv::countNonZero(seen), 0.01 * cv::countNonZero(seen));
}

TEST(CoverageTest, SmallFlatSquareTakesOneIteration) {
  // As the paper's flat Sample B: one pose covers the screen.
  const Scene scene(FlatSquare(50));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  const CoveragePlan plan = PlanCoverage(c, scene.raycaster, TestCamera(), TestOptions());
  ASSERT_EQ(plan.poses.size(), 1u);
  EXPECT_EQ(plan.stop, CoverageStop::kTargetReached);
  EXPECT_GE(plan.final_coverage, 0.999);
  // w_1 holds the whole screen; the camera is 200 mm above its centre looking down.
  EXPECT_NEAR(plan.poses[0].target_in_world.norm(), 0.0, 0.2);
  const Rigid3 world_from_cam = plan.poses[0].cam_from_world.Inverse();
  EXPECT_NEAR((world_from_cam.translation() - Eigen::Vector3d(0, 0, 200)).norm(), 0.0, 0.2);
  EXPECT_GT(world_from_cam.Rotate(Eigen::Vector3d::UnitZ()).dot(-Eigen::Vector3d::UnitZ()), 1 - 1e-9);
  // Image rows follow plane C's rows: world +y is up in the image.
  EXPECT_GT(world_from_cam.Rotate(-Eigen::Vector3d::UnitY()).y(), 1 - 1e-9);
}

TEST(CoverageTest, LargeFlatSquareInTheExpectedIterations) {
  // 100 x 100 mm under an 80 x 60 mm footprint. 1: the centre (x 10..90, y 20..80);
  // 2, 3: the 100 x 20 top and bottom strips (their middles, 80 mm of them); 4, 5: the
  // 10 x 100 left and right columns (their middles, 60 mm); 6..9: the four 10 x 20
  // corners (2 % each). Coverage >= 0.98 after 8, complete after 9.
  const Scene scene(FlatSquare(100));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  const CoveragePlan plan = PlanCoverage(c, scene.raycaster, TestCamera(), TestOptions());
  ASSERT_EQ(plan.poses.size(), 9u);
  EXPECT_EQ(plan.stop, CoverageStop::kTargetReached);
  EXPECT_NEAR(plan.coverage[0], 0.48, 0.01);
  EXPECT_NEAR(plan.coverage[2], 0.48 + 2 * 0.16, 0.01);
  EXPECT_NEAR(plan.coverage[4], 0.92, 0.01);
  EXPECT_GE(plan.coverage[7], 0.98);
  EXPECT_GE(plan.final_coverage, 0.999);
  for (std::size_t i = 1; i < plan.coverage.size(); ++i) EXPECT_GE(plan.coverage[i], plan.coverage[i - 1]);
  ::testing::Test::RecordProperty("flat100_iterations", static_cast<int>(plan.poses.size()));
}

TEST(CoverageTest, CylindricalStripNeedsMorePosesAlongItsNormals) {
  // A strip of radius 36 mm bending +-75 degrees (69.5 mm wide on plane C, 50 mm long)
  // and a flat strip of the same extent on plane C: one footprint (80 x 60 mm) holds
  // the flat one, while from one pose only the curved strip's middle +-36.9 degrees
  // are within T1.
  const double radius = 36, half_angle = 75, length = 50;
  const Scene curved(CylinderStrip(radius, half_angle, length));
  const double width = 2 * radius * std::sin(half_angle * kDeg);
  const Scene flat(GridSurface(8, 8, [=](double s, double t) {
    return Eigen::Vector3d(width * (s - 0.5), length * (t - 0.5), 0);
  }));
  const CoverageOptions options = TestOptions();
  const PlaneC c_curved = ProjectToPlaneC(curved.raycaster, CoverageScreen{}, options.plane_c);
  const PlaneC c_flat = ProjectToPlaneC(flat.raycaster, CoverageScreen{}, options.plane_c);
  EXPECT_GT(c_curved.normal_in_world.z(), 1 - 1e-9);
  const CoveragePlan plan_curved = PlanCoverage(c_curved, curved.raycaster, TestCamera(), options);
  const CoveragePlan plan_flat = PlanCoverage(c_flat, flat.raycaster, TestCamera(), options);
  EXPECT_GE(plan_flat.final_coverage, 0.98);
  EXPECT_GE(plan_curved.final_coverage, 0.98);
  EXPECT_EQ(plan_flat.poses.size(), 1u);
  EXPECT_GE(plan_curved.poses.size(), 3u);
  for (const CoveragePose& pose : plan_curved.poses) {
    // The true normal of the cylinder at the target.
    const Eigen::Vector3d axis_point(0, pose.target_in_world.y(), -radius);
    const Eigen::Vector3d normal = (pose.target_in_world - axis_point).normalized();
    EXPECT_NEAR((pose.target_in_world - axis_point).norm(), radius, 0.05);
    const Eigen::Vector3d camera_axis = pose.cam_from_world.rotation().transpose() * Eigen::Vector3d::UnitZ();
    EXPECT_LT(std::acos(std::clamp(-camera_axis.dot(normal), -1.0, 1.0)) / kDeg, 2.0);
    const Eigen::Vector3d centre = pose.cam_from_world.Inverse().translation();
    EXPECT_NEAR((centre - pose.target_in_world).norm(), 200, 1e-6);
  }
  ::testing::Test::RecordProperty("curved_iterations", static_cast<int>(plan_curved.poses.size()));
  ::testing::Test::RecordProperty("flat_iterations", static_cast<int>(plan_flat.poses.size()));
}

TEST(CoverageTest, AnImageThatCannotBeUsedGivesItsWindowUpAndTheLoopGoesOn) {
  const Scene scene(FlatSquare(100));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  const Camera camera = TestCamera();
  // The second image cannot be used (its pose was not found): the loop must not stop for
  // want of gain, must not aim at that window again, and must not count it as covered.
  int calls = 0;
  std::vector<cv::Rect> windows;
  const InspectHook hook = [&](const CoveragePose& pose) {
    windows.push_back(pose.window);
    if (++calls == 2) return cv::Mat();
    return InspectedPixels(c, scene.raycaster, camera, pose.cam_from_world);
  };
  const CoveragePlan plan = PlanCoverage(c, scene.raycaster, camera, TestOptions(), hook);
  ASSERT_GE(plan.poses.size(), 3u);
  EXPECT_TRUE(plan.poses[1].failed);
  EXPECT_EQ(plan.poses[1].newly_inspected_px, 0);
  EXPECT_FALSE(plan.poses[2].failed);
  EXPECT_GT(plan.poses[2].newly_inspected_px, 0);
  for (std::size_t i = 2; i < windows.size(); ++i) EXPECT_NE(windows[i], windows[1]) << i;
  // Only what images reported counts (the other images may well cover the given-up part).
  EXPECT_EQ(plan.inspected_pixels, cv::countNonZero(plan.inspected & c.screen));
  // Every image unusable: max_failed_poses + 1 tries at different places, then given up.
  CoverageOptions options = TestOptions();
  options.max_failed_poses = 2;
  const CoveragePlan hopeless =
      PlanCoverage(c, scene.raycaster, camera, options, [](const CoveragePose&) { return cv::Mat(); });
  ASSERT_EQ(hopeless.poses.size(), 3u);
  EXPECT_EQ(hopeless.stop, CoverageStop::kGivenUp);
  EXPECT_NE(hopeless.poses[0].aim_px, hopeless.poses[1].aim_px);
  EXPECT_NE(hopeless.poses[1].aim_px, hopeless.poses[2].aim_px);
  EXPECT_EQ(hopeless.final_coverage, 0.0);
}

TEST(CoverageTest, CoverageNeverDecreasesAndStopsWhenTheGainStops) {
  const Scene scene(FlatSquare(100));
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  const Camera camera = TestCamera();
  // The camera "sees" for two iterations, then reports nothing new (a robot that keeps
  // missing): the third iteration adds nothing and the plan stops.
  int calls = 0;
  cv::Mat first;
  const InspectHook hook = [&](const CoveragePose& pose) {
    ++calls;
    if (calls == 1) first = InspectedPixels(c, scene.raycaster, camera, pose.cam_from_world);
    if (calls <= 2) return InspectedPixels(c, scene.raycaster, camera, pose.cam_from_world);
    return first.clone();  // already inspected
  };
  const CoveragePlan plan = PlanCoverage(c, scene.raycaster, camera, TestOptions(), hook);
  ASSERT_EQ(plan.poses.size(), 3u);
  EXPECT_EQ(plan.stop, CoverageStop::kNoGain);
  EXPECT_EQ(plan.poses[2].newly_inspected_px, 0);
  EXPECT_EQ(plan.coverage[2], plan.coverage[1]);
  for (std::size_t i = 1; i < plan.coverage.size(); ++i) EXPECT_GE(plan.coverage[i], plan.coverage[i - 1]);
  EXPECT_EQ(plan.inspected_pixels, cv::countNonZero(plan.inspected));

  // max_iterations.
  CoverageOptions options = TestOptions();
  options.max_iterations = 2;
  EXPECT_EQ(PlanCoverage(c, scene.raycaster, camera, options).stop, CoverageStop::kMaxIterations);
  // min_gain larger than anything a pose adds: stops after the first.
  options = TestOptions();
  options.min_gain = 0.9;
  EXPECT_EQ(PlanCoverage(c, scene.raycaster, camera, options).poses.size(), 1u);
}

TEST(CoverageTest, BaselinesCoverLessPerPose) {
  const Scene scene(CylinderStrip(60, 60, 60));
  const CoverageOptions options = TestOptions();
  const PlaneC c = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, options.plane_c);
  const Camera camera = TestCamera();
  const CoveragePlan robocam = PlanCoverage(c, scene.raycaster, camera, options);
  const CoveragePlan grid = PlanExhaustiveGrid(c, scene.raycaster, camera, options);
  const CoveragePlan blocks = PlanOfflineBlocks(c, scene.raycaster, camera, options);
  EXPECT_EQ(grid.method, "exhaustive_grid");
  EXPECT_EQ(blocks.method, "offline_blocks");
  // The grid: 11 x 6 points 10 mm apart over the 104 x 60 mm extent, bottom row first.
  EXPECT_LE(blocks.poses.size(), 15u);
  ASSERT_FALSE(grid.poses.empty());
  EXPECT_GT(grid.poses.size(), robocam.poses.size());
  EXPECT_GT(grid.poses[0].aim_px.y(), c.height() / 2);  // starts at the bottom
  // Grid poses look straight down (the robot translates).
  for (const CoveragePose& pose : grid.poses)
    EXPECT_LT((pose.cam_from_world.rotation().transpose() * Eigen::Vector3d::UnitZ()).z(), -1 + 1e-9);
  // After as many poses as RoboCam needed, the baselines cover less.
  const std::size_t k = robocam.poses.size();
  ASSERT_GE(grid.coverage.size(), k);
  EXPECT_LT(grid.coverage[k - 1], robocam.final_coverage);
  if (blocks.coverage.size() >= k) {
    EXPECT_LT(blocks.coverage[k - 1], robocam.final_coverage);
  }
  for (const CoveragePlan* plan : {&grid, &blocks})
    for (std::size_t i = 1; i < plan->coverage.size(); ++i) EXPECT_GE(plan->coverage[i], plan->coverage[i - 1]);
}

TEST(CoverageTest, TriangleSubsetIsTheScreen) {
  // Half of a flat square's triangles: half the screen pixels.
  const Mesh mesh = FlatSquare(50);
  const Scene scene(mesh);
  CoverageScreen screen;
  for (int t = 0; t < static_cast<int>(mesh.triangle_count()) / 2; ++t) screen.triangles.push_back(t);
  const PlaneC all = ProjectToPlaneC(scene.raycaster, CoverageScreen{}, TestOptions().plane_c);
  const PlaneC half = ProjectToPlaneC(scene.raycaster, screen, TestOptions().plane_c);
  EXPECT_NEAR(half.screen_pixels, all.screen_pixels / 2.0, all.screen_pixels * 0.03);
  screen.part = 3;
  EXPECT_THROW(ProjectToPlaneC(scene.raycaster, screen), InputError);
}

// The screen of a perforated sheet: its top surface, the largest region facing +z.
CoverageScreen TopSurface(const MeshScreenModel& model) {
  SegmentationOptions options;
  options.reference = SegmentationOptions::Reference::kNeighbour;
  options.max_angle_deg = 30;
  const SegmentationResult segments = SegmentMesh(*model.assembly.parts[0].mesh, options);
  CoverageScreen screen;
  double best = 0;
  for (const MeshRegion& region : segments.regions)
    if (region.mean_normal.z() > 0.5 && region.area_mm2 > best) {
      best = region.area_mm2;
      screen.triangles = region.triangles;
    }
  return screen;
}

TEST(CoverageTest, PerforatedMeshScreens) {
  const Camera camera = RoboCamCamera();
  CoverageOptions options;  // W = 20 px, d_co = 200 mm, automatic pixel size
  ScreenOptions flat_options;
  flat_options.width_mm = flat_options.height_mm = 60;
  flat_options.pitch_mm = 1.1;  // as SampleAScreens: room for the pore in the smallest cell
  const MeshScreenModel flat = MakeMeshScreen(flat_options);
  const Raycaster flat_raycaster(flat.assembly);
  const PlaneC flat_c = ProjectToPlaneC(flat_raycaster, TopSurface(flat), options.plane_c);
  const CoveragePlan flat_plan = PlanCoverage(flat_c, flat_raycaster, camera, options);
  EXPECT_EQ(flat_plan.poses.size(), 1u);  // as the paper's flat Sample B
  EXPECT_GE(flat_plan.final_coverage, 0.98);

  ScreenOptions curved_options;
  curved_options.shape = ScreenShape::kCylinder;
  curved_options.radius_mm = 40;
  curved_options.width_mm = 70;  // +-50 degrees of arc
  curved_options.height_mm = 40;
  curved_options.pitch_mm = 1.1;
  const MeshScreenModel curved = MakeMeshScreen(curved_options);
  const Raycaster curved_raycaster(curved.assembly);
  const PlaneC curved_c = ProjectToPlaneC(curved_raycaster, TopSurface(curved), options.plane_c);
  const CoveragePlan curved_plan = PlanCoverage(curved_c, curved_raycaster, camera, options);
  EXPECT_GE(curved_plan.poses.size(), 2u);
  EXPECT_GE(curved_plan.final_coverage, 0.98);
  for (std::size_t i = 1; i < curved_plan.coverage.size(); ++i)
    EXPECT_GE(curved_plan.coverage[i], curved_plan.coverage[i - 1]);
  ::testing::Test::RecordProperty("mesh_curved_iterations", static_cast<int>(curved_plan.poses.size()));
  ::testing::Test::RecordProperty("mesh_curved_coverage", std::to_string(curved_plan.final_coverage));
  ::testing::Test::RecordProperty("mesh_curved_plan_s_per_iteration",
                                  std::to_string(curved_plan.plan_seconds / curved_plan.poses.size()));
  ::testing::Test::RecordProperty("mesh_curved_inspect_s_per_iteration",
                                  std::to_string(curved_plan.inspect_seconds / curved_plan.poses.size()));
  ::testing::Test::RecordProperty("mesh_curved_triangles", static_cast<int>(curved.TriangleCount()));
  ::testing::Test::RecordProperty("mesh_curved_plane_c_px", std::to_string(curved_c.width()) + "x" + std::to_string(curved_c.height()));
}

TEST(CoverageTest, BadOptionsNameTheField) {
  CoverageOptions options;
  options.window_px = 0;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("window_px"), std::string::npos);
  }
  options = CoverageOptions();
  options.inspectable.t1 = -1;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace cadinspect
