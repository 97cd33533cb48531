// The element pose's pure parts, and the octant counts of one half against the whole
// box's; the fits themselves are tested on simulated scenes in
// inspect/assembly/assembly_inspection_test.cc (measured offsets, shape test).
#include "cadinspect/localize/element_pose.h"

#include <gtest/gtest.h>

#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"

namespace cadinspect {
namespace {

// Octant index bits: x > centre (1), y > centre (2), z > centre (4).
TEST(SupportOfHalfTest, PoolsTheFourOctantsOfAHalf) {
  std::array<SupportCount, 8> octants{};
  for (int cell = 0; cell < 8; ++cell) {
    octants[static_cast<std::size_t>(cell)].tested = 10 * (cell + 1);
    octants[static_cast<std::size_t>(cell)].supported = cell + 1;
    octants[static_cast<std::size_t>(cell)].chance = 0.1 * cell;
  }
  // The +z half: octants 4, 5, 6, 7.
  const SupportCount top = SupportOfHalf(octants, 2, 1);
  EXPECT_EQ(top.tested, 50 + 60 + 70 + 80);
  EXPECT_EQ(top.supported, 5 + 6 + 7 + 8);
  EXPECT_NEAR(top.chance, (50 * 0.4 + 60 * 0.5 + 70 * 0.6 + 80 * 0.7) / 260.0, 1e-12);
  // The -x half: octants 0, 2, 4, 6.
  const SupportCount left = SupportOfHalf(octants, 0, 0);
  EXPECT_EQ(left.tested, 10 + 30 + 50 + 70);
  EXPECT_EQ(left.supported, 1 + 3 + 5 + 7);
  // Two halves along one axis hold everything once.
  const SupportCount front = SupportOfHalf(octants, 1, 0), back = SupportOfHalf(octants, 1, 1);
  EXPECT_EQ(front.tested + back.tested, 360);
  // Nothing tested: chance 1 (nothing can be beyond it).
  EXPECT_EQ(SupportOfHalf(std::array<SupportCount, 8>{}, 1, 1).chance, 1.0);
}

// Counting one half only (the shape test's shifted placements) gives the whole box's
// counts for that half's octants, with or without a kept context; the other octants
// stay empty.
TEST(SupportByOctantTest, OneHalfCountsAsTheWholeBoxDoes) {
  SampleAssemblyOptions sample;
  sample.elements = 4;
  const Assembly assembly = MakeSampleAssembly(sample);
  const Camera camera = Camera::Pinhole(960, 720, 1300, 1300, 479.5, 359.5);
  OrbitOptions orbit;
  orbit.count = 2;
  const ViewSet planned = MakeOrbitViews(assembly, camera, orbit);
  const SimulatedViews sim = SimulateViews(assembly, MakeTrueScene(assembly, {}), planned, {});
  const Raycaster raycaster(assembly);
  std::vector<GradientEvidence> evidence;
  for (const cv::Mat& image : sim.images) evidence.push_back(ComputeGradientEvidence(image));
  int compared = 0;
  for (int part : assembly.InspectedPartIndices()) {
    const Part& p = assembly.parts[static_cast<std::size_t>(part)];
    const EdgeletModel model = ComputeEdgeletModel(*p.mesh);
    ElementPoseContext context;
    context.raycaster = &raycaster;
    context.part = part;
    context.model = &model;
    context.mesh = p.mesh.get();
    context.nominal_world_from_part = p.world_from_part;
    std::vector<std::unique_ptr<ContextSampler>> kept;
    std::vector<ElementPoseView> views, kept_views;
    for (std::size_t v = 0; v < planned.views.size(); ++v) {
      const Rigid3& pose = planned.views[v].cam_from_world;
      views.push_back({&camera, pose, &evidence[v]});
      kept.push_back(std::make_unique<ContextSampler>(raycaster, camera, pose, part));
      kept_views.push_back({&camera, pose, &evidence[v], kept.back().get()});
    }
    const Rigid3 shifted = p.world_from_part * Rigid3::Translation({1.5, -2.0, 3.0});
    const auto whole = SupportByOctant(context, views, shifted);
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side)
        for (const auto* pose_views : {&views, &kept_views}) {
          const auto half = SupportByOctant(context, *pose_views, shifted, axis, side);
          for (int cell = 0; cell < 8; ++cell) {
            const SupportCount& h = half[static_cast<std::size_t>(cell)];
            const SupportCount& w = whole[static_cast<std::size_t>(cell)];
            if (((cell >> axis) & 1) != side) {
              EXPECT_EQ(h.tested, 0);
              continue;
            }
            EXPECT_EQ(h.tested, w.tested) << p.name << " cell " << cell;
            EXPECT_EQ(h.supported, w.supported) << p.name << " cell " << cell;
            EXPECT_DOUBLE_EQ(h.chance, w.chance) << p.name << " cell " << cell;
            compared += w.tested > 0;
          }
        }
  }
  EXPECT_GT(compared, 40);
}

}  // namespace
}  // namespace cadinspect
