#include <gtest/gtest.h>

#include <cmath>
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

TEST(PartLocatorTest, AFallenPartKeepsItsRoughPoseAndSaysWhy) {
  TablePlacement fallen;
  fallen.model = 0;
  fallen.resting = Resting::kFallen;
  fallen.side = 2;
  fallen.angle_rad = 0.7;
  SimulatedCell station(LocateSampleModels(), {fallen}, 4);
  const LocateResult r = station.Locate(Locator());
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_TRUE(r.objects[0].rough.recognised) << r.objects[0].rough.message;
  EXPECT_FALSE(r.objects[0].refined);
  EXPECT_EQ(r.objects[0].moves, 0);
  EXPECT_NE(r.objects[0].message.find("not upright"), std::string::npos) << r.objects[0].message;
}

}  // namespace
}  // namespace cadinspect
