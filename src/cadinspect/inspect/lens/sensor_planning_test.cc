#include "cadinspect/inspect/lens/sensor_planning.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// The test lens: a flat 200 x 100 mm plate in z = 0 (x in [-100, 100], y in [-50, 50]),
// 10 mm cells of two triangles each; the elements are the cells, index j * 20 + i with
// centre (-95 + 10 i, -45 + 10 j, 0). With `occluder`, a 15 x 20 mm plate at z = 100
// over x in [15, 30], y in [-5, 15] hides element 112 (centre (25, 5)) from a camera
// above element 110 (centre (5, 5)).
constexpr int kCellsX = 20, kCellsY = 10;
constexpr int kAim = 110;  // centre (5, 5, 0)

int ElementAt(int i, int j) { return j * kCellsX + i; }

std::shared_ptr<const Mesh> PlateMesh(bool occluder) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Triangle> triangles;
  for (int j = 0; j <= kCellsY; ++j)
    for (int i = 0; i <= kCellsX; ++i)
      vertices.emplace_back(-100.0f + 10 * i, -50.0f + 10 * j, 0.0f);
  const auto vertex = [](int i, int j) {
    return static_cast<std::uint32_t>(j * (kCellsX + 1) + i);
  };
  for (int j = 0; j < kCellsY; ++j)
    for (int i = 0; i < kCellsX; ++i) {
      triangles.push_back({vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1)});
      triangles.push_back({vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1)});
    }
  if (occluder) {
    const auto base = static_cast<std::uint32_t>(vertices.size());
    vertices.emplace_back(15.0f, -5.0f, 100.0f);
    vertices.emplace_back(30.0f, -5.0f, 100.0f);
    vertices.emplace_back(30.0f, 15.0f, 100.0f);
    vertices.emplace_back(15.0f, 15.0f, 100.0f);
    triangles.push_back({base, base + 1, base + 2});
    triangles.push_back({base, base + 2, base + 3});
  }
  return std::make_shared<const Mesh>(Mesh::FromIndexed(vertices, triangles, "plate"));
}

std::vector<LensElement> PlateElements() {
  std::vector<LensElement> elements;
  for (int j = 0; j < kCellsY; ++j)
    for (int i = 0; i < kCellsX; ++i) {
      LensElement e;
      e.centre_in_lens = {-95.0 + 10 * i, -45.0 + 10 * j, 0.0};
      e.area_mm2 = 100;
      elements.push_back(e);
    }
  return elements;
}

LensPlanningModel PlateModel(bool occluder, double required = 0.2,
                             const ConstraintOptions& options = {}, const LensSensor& sensor = {}) {
  const std::vector<LensElement> elements = PlateElements();
  return LensPlanningModel(PlateMesh(occluder), elements,
                           std::vector<double>(elements.size(), required), sensor, options);
}

// A camera straight above element 110 at height h (looking down, theta_z = 0).
ViewPose Above(const LensPlanningModel& model, double h) { return model.Decode({5, 5, h, 0}); }

// The default sensor's constants for the analytic borders.
const LensSensor kSensor;
double MmPerPx(double h) { return h * kSensor.pixel_mm / kSensor.focal_mm; }

TEST(LensSensorTest, CameraAndViewArea) {
  const Camera camera = kSensor.MakeCamera();
  EXPECT_DOUBLE_EQ(camera.fx(), 25.0 / 0.00465);
  EXPECT_DOUBLE_EQ(camera.fy(), 25.0 / 0.00465);
  EXPECT_DOUBLE_EQ(camera.cx(), 516.5);
  EXPECT_DOUBLE_EQ(camera.cy(), 388.5);
  EXPECT_EQ(camera.width(), 1034);
  EXPECT_NEAR(kSensor.ViewAreaMm2At(500), (1034 * MmPerPx(500)) * (778 * MmPerPx(500)), 1e-9);
  EXPECT_DOUBLE_EQ(kSensor.MmPerPxAt(500), 0.093);
  EXPECT_EQ(ToString(LensConstraint::kFieldOfView), "field of view");
}

TEST(LensSensorTest, BadOptionsNameTheField) {
  LensSensor s;
  s.width = 0;
  testing::ExpectInputErrorKey([&] { s.Check(); }, "width");
  s = {};
  s.pixel_mm = -1;
  testing::ExpectInputErrorKey([&] { s.Check(); }, "pixel_mm");
  s = {};
  s.max_distance_mm = 100;
  testing::ExpectInputErrorKey([&] { s.Check(); }, "max_distance_mm");
  ConstraintOptions o;
  o.max_view_angle_deg = 95;
  testing::ExpectInputErrorKey([&] { o.Check(); }, "max_view_angle_deg");
  o = {};
  o.visibility_epsilon_mm = -1;
  testing::ExpectInputErrorKey([&] { o.Check(); }, "visibility_epsilon_mm");
  o = {};
  o.fov_margin_px = 400;  // more than half of 778
  testing::ExpectInputErrorKey([&] { PlateModel(false, 0.2, o); }, "fov_margin_px");
  const std::vector<LensElement> elements = PlateElements();
  testing::ExpectInputErrorKey([&] { LensPlanningModel(PlateMesh(false), elements, {0.2}, kSensor); },
                      "required_mm_per_px");
  std::vector<double> required(elements.size(), 0.2);
  required[3] = 0;
  testing::ExpectInputErrorKey([&] { LensPlanningModel(PlateMesh(false), elements, required, kSensor); },
                      "required_mm_per_px[3]");
  testing::ExpectInputErrorKey(
      [&] {
        LensPlanningModel(nullptr, elements, std::vector<double>(elements.size(), 0.2), kSensor);
      },
      "lens_mesh");
  testing::ExpectInputErrorKey([&] { LensPlanningModel(PlateMesh(false), {}, {}, kSensor); }, "elements");
  s = {};
  s.focal_mm = 0;
  testing::ExpectInputErrorKey([&] { PlateModel(false, 0.2, {}, s); }, "focal_mm");
}

TEST(LensPlanningModelTest, AreaAndNearestElement) {
  const LensPlanningModel model = PlateModel(true);
  EXPECT_DOUBLE_EQ(model.lens_area_mm2(), 20000);
  EXPECT_EQ(model.NearestElement({5, 5, 500}), kAim);
  EXPECT_EQ(model.NearestElement({-200, -200, 0}), 0);
  // Equidistant from four centres: the lowest index.
  EXPECT_EQ(model.NearestElement({0, 0, 300}), ElementAt(9, 4));
  EXPECT_EQ(model.raycaster().triangle_count(), 402u);
}

TEST(DecodeTest, OpticalAxisPassesThroughTheAim) {
  const LensPlanningModel model = PlateModel(false);
  const Viewpoint viewpoints[] = {
      {5, 5, 400, 0.3}, {-37, 12, 350, -1}, {80, -40, 300, 2}, {150, 0, 200, 3}};
  for (const Viewpoint& v : viewpoints) {
    const ViewPose pose = model.Decode(v);
    EXPECT_EQ(pose.viewpoint, v);
    EXPECT_EQ(pose.aim_element, model.NearestElement({v.x, v.y, v.z}));
    const Eigen::Vector3d aim_in_cam =
        pose.cam_from_lens * model.elements()[pose.aim_element].centre_in_lens;
    EXPECT_NEAR(aim_in_cam.x(), 0, 1e-9);
    EXPECT_NEAR(aim_in_cam.y(), 0, 1e-9);
    EXPECT_NEAR(aim_in_cam.z(), pose.aim_distance_mm, 1e-9);
    EXPECT_NEAR(
        (pose.cam_from_lens.Inverse().translation() - Eigen::Vector3d(v.x, v.y, v.z)).norm(), 0,
        1e-9);
  }
}

TEST(DecodeTest, ThetaZRotatesTheImageXAxis) {
  const LensPlanningModel model = PlateModel(false);
  // Straight down: theta_z = 0 puts image x on lens x.
  const Eigen::Matrix3d down = model.Decode({5, 5, 400, 0}).cam_from_lens.rotation();
  EXPECT_NEAR((down.row(0).transpose() - Eigen::Vector3d::UnitX()).norm(), 0, 1e-12);
  EXPECT_NEAR((down.row(2).transpose() + Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12);
  for (const Eigen::Vector3d& c : {Eigen::Vector3d(5, 5, 400), Eigen::Vector3d(-60, 30, 320)}) {
    const Eigen::Matrix3d r0 = model.Decode({c.x(), c.y(), c.z(), 0}).cam_from_lens.rotation();
    // theta_z = 0 is the closest to lens x: image x is lens x minus its axial part.
    const Eigen::Vector3d axis = r0.row(2).transpose();
    const Eigen::Vector3d expected_x = (Eigen::Vector3d::UnitX() - axis.x() * axis).normalized();
    EXPECT_NEAR((r0.row(0).transpose() - expected_x).norm(), 0, 1e-12);
    for (double t : {0.4, -2.0, std::numbers::pi}) {
      const Eigen::Matrix3d rt = model.Decode({c.x(), c.y(), c.z(), t}).cam_from_lens.rotation();
      const Eigen::Vector3d x_t =
          std::cos(t) * r0.row(0).transpose() + std::sin(t) * r0.row(1).transpose();
      EXPECT_NEAR((rt.row(0).transpose() - x_t).norm(), 0, 1e-12) << t;
      EXPECT_NEAR((rt.row(2) - r0.row(2)).norm(), 0, 1e-12) << "the optical axis does not turn";
      // The angle between the two image x axes is |theta_z|.
      EXPECT_NEAR(std::acos(std::clamp(rt.row(0).dot(r0.row(0)), -1.0, 1.0)), std::abs(t), 1e-7);
    }
  }
}

TEST(DecodeTest, DegenerateAxes) {
  const LensPlanningModel model = PlateModel(false);
  // The centre on the aim: looks along -normal.
  const ViewPose on = model.Decode({5, 5, 0, 0});
  EXPECT_EQ(on.aim_element, kAim);
  EXPECT_NEAR(on.aim_distance_mm, 0, 1e-12);
  EXPECT_NEAR((on.cam_from_lens.rotation().row(2).transpose() + Eigen::Vector3d::UnitZ()).norm(), 0,
              1e-12);
  // The axis along lens x (the aim is the -x edge element, looked at from -x): lens y
  // is the reference for image x.
  const ViewPose side = model.Decode({-300, 5, 0, 0});
  EXPECT_EQ(side.aim_element, ElementAt(0, 5));
  EXPECT_NEAR((side.cam_from_lens.rotation().row(2).transpose() - Eigen::Vector3d::UnitX()).norm(),
              0, 1e-12);
  EXPECT_NEAR((side.cam_from_lens.rotation().row(0).transpose() - Eigen::Vector3d::UnitY()).norm(),
              0, 1e-12);
}

TEST(SensorPlanningTest, ProjectEq1EqualsCameraProject) {
  const LensPlanningModel model = PlateModel(false);
  const Camera camera = model.sensor().MakeCamera();
  const Viewpoint viewpoints[] = {{5, 5, 400, 0.3}, {-37, 12, 350, -1}, {80, -40, 300, 2}};
  const Eigen::Vector3d points[] = {{5, 5, 0}, {-95, 45, 0}, {60, -20, 30}, {0, 0, -100}};
  for (const Viewpoint& v : viewpoints) {
    const ViewPose pose = model.Decode(v);
    for (const Eigen::Vector3d& p : points) {
      Eigen::Vector2d eq1, reference;
      ASSERT_TRUE(model.ProjectEq1(pose, p, &eq1));
      ASSERT_TRUE(camera.Project(pose.cam_from_lens * p, &reference));
      EXPECT_NEAR((eq1 - reference).norm(), 0, 1e-8);
    }
    // Behind the camera.
    Eigen::Vector2d pixel;
    EXPECT_FALSE(
        model.ProjectEq1(pose, Eigen::Vector3d(v.x, v.y, v.z) + Eigen::Vector3d(0, 0, 50), &pixel));
  }
}

TEST(ConstraintTest, VisibilityOccluderAndFacingAway) {
  const LensPlanningModel hidden = PlateModel(true);
  const LensPlanningModel open = PlateModel(false);
  const int e = ElementAt(12, 5);  // (25, 5): the ray crosses z = 100 at x = 21
  EXPECT_EQ(hidden.Check(Above(hidden, 500), e), LensConstraint::kVisibility);
  EXPECT_EQ(open.Check(Above(open, 500), e), LensConstraint::kSatisfied);
  // Its neighbours are not under the occluder's shadow.
  EXPECT_EQ(hidden.Check(Above(hidden, 500), ElementAt(11, 5)), LensConstraint::kSatisfied);
  // From below every face is turned away.
  EXPECT_EQ(open.Check(open.Decode({5, 5, -500, 0}), kAim), LensConstraint::kVisibility);
}

TEST(ConstraintTest, FieldOfViewBorder) {
  const LensPlanningModel model = PlateModel(true);
  const int e = ElementAt(14, 5);  // (45, 5): 40 mm to the right of the axis
  // The last admissible column is w - 1 - margin, (w - 1) / 2 - margin right of the
  // principal point: 40 mm lands on it at this depth.
  const double h = 40.0 / ((0.5 * (kSensor.width - 1) - 20.0) * MmPerPx(1.0));
  EXPECT_EQ(model.Check(Above(model, h * 1.001), e), LensConstraint::kSatisfied);
  EXPECT_EQ(model.Check(Above(model, h * 0.999), e), LensConstraint::kFieldOfView);
  // The same along y (rows), with y = 5 + 30 mm: image y points along lens -y.
  const int f = ElementAt(10, 8);  // (5, 35)
  const double hy = 30.0 / ((0.5 * (kSensor.height - 1) - 20.0) * MmPerPx(1.0));
  EXPECT_EQ(model.Check(Above(model, hy * 1.001), f), LensConstraint::kSatisfied);
  EXPECT_EQ(model.Check(Above(model, hy * 0.999), f), LensConstraint::kFieldOfView);
}

TEST(ConstraintTest, ViewingAngleLimit) {
  ConstraintOptions options;
  options.max_view_angle_deg = 5;
  const LensPlanningModel model = PlateModel(true, 0.2, options);
  const int e = ElementAt(14, 5);  // 40 mm off the axis: angle atan(40 / h)
  const double h = 40.0 / std::tan(5.0 * std::numbers::pi / 180);
  EXPECT_EQ(model.Check(Above(model, h * 1.001), e), LensConstraint::kSatisfied);
  EXPECT_EQ(model.Check(Above(model, h * 0.999), e), LensConstraint::kViewingAngle);
}

TEST(ConstraintTest, ResolutionAndRange) {
  const LensPlanningModel fine = PlateModel(true, 0.1);
  const double h = 0.1 * kSensor.focal_mm / kSensor.pixel_mm;  // eq. 4 with equality
  EXPECT_EQ(fine.Check(Above(fine, h * (1 - 1e-6)), kAim), LensConstraint::kSatisfied);
  EXPECT_EQ(fine.Check(Above(fine, h * (1 + 1e-6)), kAim), LensConstraint::kResolution);
  const LensPlanningModel coarse = PlateModel(true, 0.2);
  EXPECT_EQ(coarse.Check(Above(coarse, 649), kAim), LensConstraint::kSatisfied);
  EXPECT_EQ(coarse.Check(Above(coarse, 651), kAim), LensConstraint::kResolution);
  EXPECT_EQ(coarse.Check(Above(coarse, 301), kAim), LensConstraint::kSatisfied);
  EXPECT_EQ(coarse.Check(Above(coarse, 299), kAim), LensConstraint::kResolution);
}

TEST(ConstraintTest, FieldOfViewComesBeforeResolution) {
  const LensPlanningModel model = PlateModel(true, 0.2);
  const int e = ElementAt(17, 5);  // (75, 5): 70 mm off the axis, outside at 700 mm
  EXPECT_EQ(model.Check(Above(model, 700), e), LensConstraint::kFieldOfView);
  EXPECT_EQ(model.Check(Above(model, 700), kAim), LensConstraint::kResolution);  // too far
}

TEST(SensorPlanningTest, CoveredEqualsCheckingEachElement) {
  const LensPlanningModel model = PlateModel(true, 0.15);
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> ux(-120, 120), uy(-60, 60), uz(150, 700), ut(-3.1, 3.1);
  int non_empty = 0, hidden = 0;
  for (int k = 0; k < 60; ++k) {
    const ViewPose pose = model.Decode({ux(random), uy(random), uz(random), ut(random)});
    std::vector<int> expected;
    for (int e = 0; e < static_cast<int>(model.elements().size()); ++e) {
      const LensConstraint c = model.Check(pose, e);
      if (c == LensConstraint::kSatisfied) expected.push_back(e);
      if (c == LensConstraint::kVisibility &&
          model.elements()[e].normal_in_lens.z() * (pose.viewpoint.z) > 0)
        ++hidden;
    }
    EXPECT_EQ(model.Covered(pose), expected) << k;
    non_empty += !expected.empty();
  }
  EXPECT_GT(non_empty, 20);
  EXPECT_GT(hidden, 0) << "some views must see the occluder";
}

TEST(QualityMatrixTest, ZeroColumnsAndCounts) {
  QualityMatrix q;
  q.elements = 5;
  q.rows = {{0, 1}, {1, 3}};
  EXPECT_EQ(q.ZeroColumns(), (std::vector<int>{2, 4}));
  EXPECT_EQ(q.CoveredCount(), 3);
  EXPECT_EQ(q.CoveredCount({1}), 2);
  const LensPlanningModel model = PlateModel(true);
  const std::vector<ViewPose> views = {Above(model, 400), model.Decode({-60, -20, 450, 0.5})};
  const QualityMatrix built = BuildQualityMatrix(model, views);
  ASSERT_EQ(built.rows.size(), 2u);
  EXPECT_EQ(built.elements, 200);
  std::vector<char> seen(200, 0);
  for (int v = 0; v < 2; ++v) {
    EXPECT_EQ(built.rows[v], model.Covered(views[v]));
    for (int e : built.rows[v]) seen[e] = 1;
  }
  const std::vector<int> zero = built.ZeroColumns();
  EXPECT_EQ(static_cast<int>(zero.size()) + built.CoveredCount(), 200);
  for (int e : zero) EXPECT_FALSE(seen[e]);
  EXPECT_FALSE(zero.empty());  // two views do not see the whole plate at these depths
}

}  // namespace
}  // namespace cadinspect
