#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "cadinspect/locate/experiments.h"
#include "cadinspect/sim/table_scene.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

const PartLocator& Locator() {
  static const PartLocator locator(ToLocateModels(LocateSampleModels()), CellWebcam());
  return locator;
}

double AngleDeg(const Rigid3& a, const Rigid3& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180 / kPi;
}

// The paper's experiment 3 in small: both parts upright anywhere on the table; the 3D
// stage finds them within millimetres, the eye-in-hand camera to assembly tolerance.
TEST(PartLocatorTest, TwoStagesReachAssemblyTolerance) {
  const std::vector<TableModel> models = LocateSampleModels();
  double worst_rough = 0, worst_mm = 0, worst_deg = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    RandomTableOptions random;
    random.seed = seed;
    SimulatedCell station(models, RandomPlacements(models, random), seed);
    const LocateResult r = station.Locate(Locator());
    ASSERT_EQ(r.objects.size(), 2u) << seed;
    for (const LocatedObject& o : r.objects) {
      ASSERT_TRUE(o.rough.recognised) << o.rough.message;
      // Which true object is it?
      int truth = -1;
      for (std::size_t i = 0; i < station.scene.world_from_object.size(); ++i)
        if ((station.scene.world_from_object[i].translation() - o.rough.world_from_object.translation()).norm() < 30) truth = static_cast<int>(i);
      ASSERT_GE(truth, 0);
      EXPECT_EQ(o.rough.model, station.scene.model_of_object[static_cast<std::size_t>(truth)]);
      const Rigid3& exact = station.scene.world_from_object[static_cast<std::size_t>(truth)];
      const double rough_mm = (o.rough.world_from_object.translation() - exact.translation()).head<2>().norm();
      const double mm = (o.world_from_object.translation() - exact.translation()).norm();
      const double deg = AngleDeg(o.world_from_object, exact);
      std::printf("seed %llu %s: rough %.2f mm, refined %.3f mm %.3f deg (%s)\n", static_cast<unsigned long long>(seed),
                  o.rough.name.c_str(), rough_mm, mm, deg, o.message.c_str());
      EXPECT_TRUE(o.refined) << o.message;
      EXPECT_TRUE(o.converged) << o.message;
      worst_rough = std::max(worst_rough, rough_mm);
      worst_mm = std::max(worst_mm, mm);
      worst_deg = std::max(worst_deg, deg);
    }
  }
  std::printf("worst: rough %.2f mm; refined %.3f mm, %.3f deg\n", worst_rough, worst_mm, worst_deg);
  EXPECT_LT(worst_rough, 5.0);
  EXPECT_LT(worst_mm, 0.5);
  EXPECT_LT(worst_deg, 0.5);
}

// With the 6-DoF stage off, a fallen part keeps its rough pose, as in the paper.
TEST(PartLocatorTest, WithoutSixDofAFallenPartKeepsItsRoughPoseAndSaysWhy) {
  TablePlacement fallen;
  fallen.model = 0;
  fallen.resting = Resting::kFallen;
  fallen.side = 2;
  fallen.angle_rad = 0.7;
  LocateOptions options;
  options.six_dof = false;
  const PartLocator locator(ToLocateModels(LocateSampleModels()), CellWebcam(), options, &Locator().database());
  SimulatedCell station(LocateSampleModels(), {fallen}, 4);
  const LocateResult r = station.Locate(locator);
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_TRUE(r.objects[0].rough.recognised) << r.objects[0].rough.message;
  EXPECT_FALSE(r.objects[0].refined);
  EXPECT_FALSE(r.objects[0].six_dof);
  EXPECT_EQ(r.objects[0].moves, 0);
  EXPECT_NE(r.objects[0].message.find("not upright"), std::string::npos) << r.objects[0].message;
}

// Paper 001 §3.2, issue 6: parts A and B fallen over onto different sides, at several
// positions and angles. The 6-DoF stage (model-based PnP of the eye-in-hand image)
// brings every one from the 3D stage's rough pose to within 0.5 mm (full 3D
// translation) and 0.5 degrees of the simulation's true pose, and closer than the rough
// pose was. (When written, the 3D stage gave seed 11's part A turned over, 25 mm and
// 180 degrees off; the 6-DoF stage found it from the rough pose's half turns.)
TEST(PartLocatorTest, SixDofRefinesFallenParts) {
  const std::vector<TableModel> models = LocateSampleModels();
  struct Scene {
    std::uint64_t seed;
    std::vector<TablePlacement> placements;
  };
  const auto fallen = [](int model, int side, double x, double y, double angle) {
    TablePlacement p;
    p.model = model;
    p.resting = Resting::kFallen;
    p.side = side;
    p.x_mm = x;
    p.y_mm = y;
    p.angle_rad = angle;
    return p;
  };
  const std::vector<Scene> scenes = {
      {11, {fallen(0, 0, -90, 50, 0.4), fallen(1, 2, 70, -50, -1.1)}},
      {12, {fallen(0, 3, 60, 60, 2.2), fallen(1, 1, -70, -40, 0.9)}},
  };
  double worst_mm = 0, worst_deg = 0;
  int fallen_objects = 0;
  for (const Scene& scene : scenes) {
    SimulatedCell station(models, scene.placements, scene.seed);
    const auto start = std::chrono::steady_clock::now();
    const LocateResult r = station.Locate(Locator());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("seed %llu: %zu objects in %.1f s (3D stage %.1f s)\n", static_cast<unsigned long long>(scene.seed),
                r.objects.size(), seconds, r.detection.seconds.count("match") ? r.detection.seconds.at("match") : -1.0);
    ASSERT_EQ(r.objects.size(), scene.placements.size()) << scene.seed;
    for (const LocatedObject& o : r.objects) {
      ASSERT_TRUE(o.rough.recognised) << o.rough.message;
      int truth = -1;
      for (std::size_t i = 0; i < station.scene.world_from_object.size(); ++i)
        if ((station.scene.world_from_object[i].translation() - o.rough.world_from_object.translation()).norm() < 30)
          truth = static_cast<int>(i);
      ASSERT_GE(truth, 0) << o.rough.name;
      const std::size_t t = static_cast<std::size_t>(truth);
      EXPECT_EQ(o.rough.model, station.scene.model_of_object[t]);
      const TablePlacement& placement = scene.placements[t];
      const Rigid3& exact = station.scene.world_from_object[t];
      const double rough_mm = (o.rough.world_from_object.translation() - exact.translation()).norm();
      const double rough_deg = AngleDeg(o.rough.world_from_object, exact);
      const double mm = (o.world_from_object.translation() - exact.translation()).norm();
      const double deg = AngleDeg(o.world_from_object, exact);
      std::printf("  %s side %d at (%.0f, %.0f, %.2f rad): rough %.2f mm %.2f deg -> %.3f mm %.3f deg (%s)\n",
                  o.rough.name.c_str(), placement.side, placement.x_mm, placement.y_mm, placement.angle_rad, rough_mm,
                  rough_deg, mm, deg, o.message.c_str());
      ++fallen_objects;
      EXPECT_TRUE(o.six_dof) << o.message;
      EXPECT_TRUE(o.refined) << o.message;
      EXPECT_GE(o.moves, 1);
      EXPECT_LT(mm, 0.5) << o.message;
      EXPECT_LT(deg, 0.5) << o.message;
      EXPECT_LT(mm, rough_mm) << o.message;
      EXPECT_LT(deg, rough_deg) << o.message;
      worst_mm = std::max(worst_mm, mm);
      worst_deg = std::max(worst_deg, deg);
    }
  }
  EXPECT_EQ(fallen_objects, 4);
  std::printf("worst refined: %.3f mm, %.3f deg\n", worst_mm, worst_deg);
}

}  // namespace
}  // namespace cadinspect
