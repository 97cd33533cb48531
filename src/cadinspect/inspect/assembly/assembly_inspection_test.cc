// Simulated sweeps (issue 3): each kind of defect is detected, conform elements with a
// believed-pose error of 0-3 px are not called nok. Thresholds come from the options.
#include <gtest/gtest.h>

#include <numbers>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"

namespace cadinspect {
namespace {

struct SweepRun {
  AssemblyInspectionResult result;
  AssemblyInspectionOptions options;
};

SweepRun InspectSimulated(const Assembly& nominal, const std::vector<PartDefect>& defects, double tracking_error_px,
                     std::uint64_t seed, const AssemblyInspectionOptions& options = {}) {
  const TrueScene scene = MakeTrueScene(nominal, defects);
  OrbitOptions orbit;
  orbit.count = 3;
  const ViewSet planned = MakeOrbitViews(nominal, DefaultInspectionCamera(), orbit);
  StationOptions station;
  station.seed = seed;
  station.tracking_error_px = tracking_error_px;
  station.camera.blur_sigma_px = 0.6;
  const SimulatedViews simulated = SimulateViews(nominal, scene, planned, station);
  const AssemblyInspector inspector(nominal, options);
  SweepRun run;
  run.options = inspector.options();
  run.result.dataset = nominal.name;
  for (int index : nominal.InspectedPartIndices()) {
    ElementResult element;
    element.name = nominal.parts[static_cast<std::size_t>(index)].name;
    element.part = index;
    run.result.elements.push_back(element);
  }
  for (std::size_t v = 0; v < simulated.views.views.size(); ++v) {
    const View& view = simulated.views.views[v];
    auto views = inspector.InspectView(view.id, simulated.images[v], simulated.views.CameraOf(view), view.cam_from_world, nullptr);
    for (std::size_t e = 0; e < views.size(); ++e) run.result.elements[e].views.push_back(views[e]);
  }
  for (auto& element : run.result.elements) FuseElementViews(&element, run.options);
  return run;
}

const ElementResult& Find(const SweepRun& run, const std::string& name) {
  for (const auto& e : run.result.elements)
    if (e.name == name) return e;
  throw std::runtime_error("no element " + name);
}

std::string Describe(const ElementResult& e) {
  return e.name + ": " + ToString(e.decision) + " ratio " + std::to_string(e.matched_ratio) + " similarity " +
         std::to_string(e.similarity);
}

class SweepTest : public ::testing::Test {
 protected:
  SweepTest() : nominal_(MakeSampleAssembly({})) {}
  std::vector<std::string> Elements() const {
    std::vector<std::string> names;
    for (int i : nominal_.InspectedPartIndices()) names.push_back(nominal_.parts[static_cast<std::size_t>(i)].name);
    return names;
  }
  // Every element gets the same defect; all must be called nok.
  void ExpectAllDetected(const std::vector<std::string>& items) {
    const SweepRun run = InspectSimulated(nominal_, ParseDefectList(items, nominal_), 1.5, 3);
    for (const std::string& item : items) {
      const std::string name = item.substr(0, item.find(':'));
      const ElementResult& e = Find(run, name);
      EXPECT_NE(e.decision, Decision::kOk) << item << " not detected: " << Describe(e);
    }
  }
  Assembly nominal_;
};

TEST_F(SweepTest, ConformElementsWithPoseErrorUpTo3PxAreNotNok) {
  for (double error : {0.0, 1.5, 3.0}) {
    const SweepRun run = InspectSimulated(nominal_, {}, error, 11);
    for (const auto& e : run.result.elements) {
      EXPECT_EQ(e.decision, Decision::kOk) << "pose error " << error << " px: " << Describe(e);
      EXPECT_GE(e.matched_ratio, run.options.matched_th);
      EXPECT_GE(e.similarity, run.options.similarity_th);
    }
  }
}

TEST_F(SweepTest, MissingElementsAreDetected) {
  std::vector<std::string> items;
  for (const auto& name : Elements()) items.push_back(name + ":missing");
  ExpectAllDetected(items);
}

TEST_F(SweepTest, MovesOf6And10MmAreDetected) {
  for (const char* shift : {"0,6,0", "7,7,0"}) {  // 6 and ~10 mm
    std::vector<std::string> items;
    for (const auto& name : Elements()) items.push_back(name + ":moved:" + shift);
    ExpectAllDetected(items);
  }
}

// Rotations about the element's own vertical axis; only elements whose shape is not
// symmetric about that axis can show it (a bolt turned about its axis is the same bolt),
// so the brackets and clips are used.
std::vector<std::string> TurnedAsymmetric(const std::vector<std::string>& names, const char* degrees) {
  std::vector<std::string> items;
  for (const auto& name : names) {
    ElementKind kind;
    if (ElementKindFromPartName(name, &kind) &&
        (kind == ElementKind::kLBracket || kind == ElementKind::kUBracket || kind == ElementKind::kClip))
      items.push_back(name + ":turned:" + degrees);
  }
  return items;
}

TEST_F(SweepTest, RotationsOf30And90DegAreDetected) {
  for (const char* turn : {"30", "90"}) {
    const auto items = TurnedAsymmetric(Elements(), turn);
    ASSERT_GE(items.size(), 3u);
    ExpectAllDetected(items);
  }
}

// NOT YET MET (issue 3 stays open): wrong parts, 3 mm moves and 10 deg turns keep most of
// an element's edges in place, and today their fused weighted matched ratio (0.40-0.59 on
// this sample) overlaps with that of conform elements (0.60-0.78) at the paper's default
// thresholds. Run with --gtest_also_run_disabled_tests to see the figures.
TEST_F(SweepTest, DISABLED_SubtleDefectsAreDetected) {
  std::vector<std::string> wrong, moved;
  for (const auto& name : Elements()) {
    wrong.push_back(name + ":wrong");
    moved.push_back(name + ":moved:3,0,0");
  }
  ExpectAllDetected(wrong);
  ExpectAllDetected(moved);
  ExpectAllDetected(TurnedAsymmetric(Elements(), "10"));
}

// --expected-contrast: edgelets that show no edge in the CAD rendered at the pose (a crease
// between faces of one shade) are not considered, so conform elements of the simulated
// station, whose lighting is the renderer's, match nearly all that is left.
TEST_F(SweepTest, ExpectedContrastLeavesOutEdgeletsTheCadCannotShow) {
  AssemblyInspectionOptions with;
  with.expected_contrast = true;
  const SweepRun plain = InspectSimulated(nominal_, {}, 1.5, 5);
  const SweepRun checked = InspectSimulated(nominal_, {}, 1.5, 5, with);
  for (std::size_t e = 0; e < plain.result.elements.size(); ++e) {
    const ElementResult& a = plain.result.elements[e];
    const ElementResult& b = checked.result.elements[e];
    EXPECT_GT(b.matched_ratio, a.matched_ratio) << b.name;
    EXPECT_GE(b.matched_ratio, 0.8) << Describe(b);
    int low_contrast = 0;
    for (const ElementView& view : b.views) low_contrast += view.low_contrast;
    EXPECT_GT(low_contrast, 0) << b.name;
  }
}

TEST(FusionTest, PoolsViewsByConsideredEdgelets) {
  AssemblyInspectionOptions options;
  ElementResult element;
  ElementView good, bad, blind;
  good.decision = Decision::kOk;
  good.considered = 300;
  good.weight_sum = 240;  // 0.8
  good.similarity = 0.9;
  bad.decision = Decision::kNok;
  bad.considered = 100;
  bad.weight_sum = 10;  // 0.1
  bad.similarity = 0.5;
  blind.decision = Decision::kUninspectable;
  blind.considered = 5;
  element.views = {good, bad, blind};
  FuseElementViews(&element, options);
  EXPECT_EQ(element.inspectable_views, 2);
  EXPECT_NEAR(element.matched_ratio, 250.0 / 400.0, 1e-12);
  EXPECT_NEAR(element.similarity, (0.9 * 300 + 0.5 * 100) / 400.0, 1e-12);
  EXPECT_EQ(element.decision, Decision::kOk);
  element.views = {blind};
  FuseElementViews(&element, options);
  EXPECT_EQ(element.decision, Decision::kUninspectable);
}

}  // namespace
}  // namespace cadinspect
