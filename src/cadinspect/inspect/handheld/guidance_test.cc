// Guidance (issue 18): the camera motion to a viewpoint in the current camera frame on
// poses whose answer is known by construction; the nearest unvisited viewpoint of each
// element; plan.json's served elements checked against the assembly.
#include "cadinspect/inspect/handheld/guidance.h"

#include <gtest/gtest.h>

#include <numbers>

#include "cadinspect/sim/sample_models.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

// A camera at `eye` (world), turned by `yaw_deg` about the world's y axis from looking
// down +z: cam_from_world = (world_from_cam)^-1.
Rigid3 CameraAt(const Eigen::Vector3d& eye, double yaw_deg) {
  const Rigid3 world_from_cam = Rigid3::Translation(eye) * Rigid3::AxisAngle(Eigen::Vector3d::UnitY(), yaw_deg * kDeg);
  return world_from_cam.Inverse();
}

TEST(GuidanceTest, MotionIsInTheCurrentCameraFrame) {
  // The current camera at the origin looking down +z; the target 100 mm to its right
  // (+x), 50 mm ahead (+z), turned 90 degrees about y.
  const Guidance g = MotionBetween(CameraAt({0, 0, 0}, 0), CameraAt({100, 0, 50}, 90));
  EXPECT_NEAR(g.move_mm.x(), 100, 1e-9);
  EXPECT_NEAR(g.move_mm.y(), 0, 1e-9);
  EXPECT_NEAR(g.move_mm.z(), 50, 1e-9);
  EXPECT_NEAR(g.distance_mm, std::sqrt(100.0 * 100 + 50 * 50), 1e-9);
  EXPECT_NEAR(g.angle_deg, 90, 1e-9);
  EXPECT_NEAR(g.turn_deg.y(), 90, 1e-9);
  EXPECT_NEAR(g.turn_deg.x(), 0, 1e-9);
  // The same two cameras both turned 90 degrees about y: the current camera's right (+x)
  // is the world's -z, so the target, 100 mm along world +x and 50 along +z from it, is
  // 50 mm to the left and 100 mm ahead; no turn left.
  const Guidance h = MotionBetween(CameraAt({0, 0, 0}, 90), CameraAt({100, 0, 50}, 90));
  EXPECT_NEAR(h.move_mm.x(), -50, 1e-9);
  EXPECT_NEAR(h.move_mm.z(), 100, 1e-9);
  EXPECT_NEAR(h.angle_deg, 0, 1e-9);
  // Moving the current camera by the motion (in its own frame) lands on the target.
  const Rigid3 from = CameraAt({10, -20, 30}, 25), to = CameraAt({-40, 60, 0}, -70);
  const Guidance m = MotionBetween(from, to);
  const Eigen::Vector3d landed = from.Inverse() * m.move_mm;
  EXPECT_LT((landed - to.Inverse().translation()).norm(), 1e-9);
  const Eigen::Matrix3d turned =
      from.rotation().transpose() * Rigid3::AxisAngle(m.turn_deg.normalized(), m.angle_deg * kDeg).rotation();
  EXPECT_LT((turned - to.rotation().transpose()).norm(), 1e-9) << "the turn takes the current axes onto the target's";
}

TEST(GuidanceTest, TheNearestUnvisitedViewpointOfEachElement) {
  std::vector<GuideViewpoint> viewpoints = {{"near", CameraAt({50, 0, 0}, 0), {1}},
                                       {"far", CameraAt({400, 0, 0}, 0), {1, 2}},
                                       {"turned", CameraAt({40, 0, 0}, 60), {1}}};
  Guide guide(viewpoints);
  const Rigid3 here = CameraAt({0, 0, 0}, 0);
  std::vector<Guidance> next = guide.Next(here, {1, 2, 3});
  ASSERT_EQ(next.size(), 2u) << "part 3 has no viewpoint";
  EXPECT_EQ(next[0].element, 1);
  EXPECT_EQ(next[0].viewpoint, "near") << "40 mm and 60 deg costs more than 50 mm at 3 mm a degree";
  EXPECT_EQ(next[1].viewpoint, "far");
  EXPECT_FALSE(next[0].visited);
  // Once the camera has been at "near", part 1's next is "turned"; once at every one of
  // them, the nearest of all again, marked visited.
  guide.Visit(CameraAt({45, 0, 0}, 3));
  EXPECT_TRUE(guide.visited(0));
  EXPECT_FALSE(guide.visited(2));
  EXPECT_EQ(guide.Next(here, {1})[0].viewpoint, "turned");
  guide.Visit(CameraAt({40, 0, 0}, 60));
  guide.Visit(CameraAt({400, 0, 0}, 0));
  next = guide.Next(here, {1});
  EXPECT_EQ(next[0].viewpoint, "near");
  EXPECT_TRUE(next[0].visited);
}

TEST(GuidanceTest, PlanElementsMustBePartsOfTheAssembly) {
  SampleAssemblyOptions sample;
  sample.elements = 3;
  const Assembly assembly = MakeSampleAssembly(sample);
  const std::vector<int> inspected = assembly.InspectedPartIndices();
  PlanViewpoint view;
  view.view.id = "v00";
  view.view.cam_from_world = CameraAt({0, 0, -300}, 0);
  view.serves = {assembly.parts[static_cast<std::size_t>(inspected[1])].name};
  const std::vector<GuideViewpoint> viewpoints = ViewpointsFromPlan({view}, assembly, "plan.json");
  ASSERT_EQ(viewpoints.size(), 1u);
  EXPECT_EQ(viewpoints[0].serves, std::vector<int>{inspected[1]});
  view.serves = {"no_such_part"};
  try {
    ViewpointsFromPlan({view}, assembly, "plan.json");
    FAIL() << "an unknown element accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("plan.json"), std::string::npos) << what;
    EXPECT_NE(what.find("views[0].serves[0].element"), std::string::npos) << what;
    EXPECT_NE(what.find("no_such_part"), std::string::npos) << what;
  }
}

TEST(GuidanceTest, EveryInspectedElementGetsAccessibleCandidates) {
  SampleAssemblyOptions sample;
  sample.elements = 3;
  const Assembly assembly = MakeSampleAssembly(sample);
  const Raycaster raycaster(assembly);
  const Camera camera = Camera::Pinhole(640, 480, 800, 800, 319.5, 239.5);
  const std::vector<GuideViewpoint> viewpoints = CandidateViewpoints(assembly, raycaster, camera);
  for (int part : assembly.InspectedPartIndices()) {
    int serving = 0;
    for (const GuideViewpoint& v : viewpoints) serving += v.serves == std::vector<int>{part};
    EXPECT_GT(serving, 0) << assembly.parts[static_cast<std::size_t>(part)].name;
  }
}

}  // namespace
}  // namespace cadinspect
