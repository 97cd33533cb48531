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

struct SweepScene {
  double exposure = 1.0;     // the simulated camera's exposure (0.3: dim light)
  double specular = -1;      // when >= 0, every true part's specular weight (shiny parts)
};

SweepRun InspectSimulated(const Assembly& nominal, const std::vector<PartDefect>& defects, double tracking_error_px,
                          std::uint64_t seed, const AssemblyInspectionOptions& options = {},
                          const SweepScene& look = {}) {
  TrueScene scene = MakeTrueScene(nominal, defects);
  if (look.specular >= 0)
    for (Part& part : scene.assembly.parts) {
      part.material.specular = look.specular;
      part.material.shininess = 60;
    }
  OrbitOptions orbit;
  orbit.count = 3;
  const ViewSet planned = MakeOrbitViews(nominal, DefaultInspectionCamera(), orbit);
  StationOptions station;
  station.seed = seed;
  station.tracking_error_px = tracking_error_px;
  station.camera.blur_sigma_px = 0.6;
  station.camera.exposure = look.exposure;
  const SimulatedViews simulated = SimulateViews(nominal, scene, planned, station);
  const AssemblyInspector inspector(nominal, options);
  SweepRun run;
  run.options = inspector.options();
  std::vector<ViewInput> inputs;
  for (std::size_t v = 0; v < simulated.views.views.size(); ++v) {
    const View& view = simulated.views.views[v];
    inputs.push_back({view.id, simulated.images[v], simulated.views.CameraOf(view), view.cam_from_world});
  }
  run.result = inspector.InspectImages(nominal.name, inputs);
  return run;
}

const ElementResult& Find(const SweepRun& run, const std::string& name) {
  for (const auto& e : run.result.elements)
    if (e.name == name) return e;
  throw std::runtime_error("no element " + name);
}

std::string Describe(const ElementResult& e) {
  return e.name + ": " + ToString(e.decision) + " " + e.reason + " (" + e.explanation + ") ratio " +
         std::to_string(e.matched_ratio) + " similarity " + std::to_string(e.similarity);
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
  void ExpectAllDetected(const std::vector<std::string>& items, const AssemblyInspectionOptions& options = {}) {
    const SweepRun run = InspectSimulated(nominal_, ParseDefectList(items, nominal_), 1.5, 3, options);
    for (const std::string& item : items) {
      const std::string name = item.substr(0, item.find(':'));
      const ElementResult& e = Find(run, name);
      EXPECT_EQ(e.decision, Decision::kNok) << item << " not detected: " << Describe(e);
    }
  }
  Assembly nominal_;
};

TEST_F(SweepTest, ConformElementsWithPoseErrorUpTo3PxAreNotNok) {
  for (double error : {0.0, 1.5, 3.0}) {
    const SweepRun run = InspectSimulated(nominal_, {}, error, 11);
    for (const auto& e : run.result.elements) {
      EXPECT_EQ(e.decision, Decision::kOk) << "pose error " << error << " px: " << Describe(e);
      EXPECT_GE(e.support_share, run.options.min_support_share) << Describe(e);
      EXPECT_LT(e.log10_nfa, run.options.log10_nfa) << Describe(e);
    }
  }
}

// The paper's rule stays selectable, with its own figures.
TEST_F(SweepTest, PaperRuleConformElementsAreOk) {
  AssemblyInspectionOptions paper;
  paper.decision = DecisionRule::kPaper;
  const SweepRun run = InspectSimulated(nominal_, {}, 1.5, 11, paper);
  for (const auto& e : run.result.elements) {
    EXPECT_EQ(e.decision, Decision::kOk) << Describe(e);
    EXPECT_GE(e.matched_ratio, run.options.matched_th);
    EXPECT_GE(e.similarity, run.options.similarity_th);
    EXPECT_TRUE(e.reason.empty());
  }
}

TEST_F(SweepTest, ConformElementsUnderDimLightAreNotNok) {
  SweepScene dim;
  dim.exposure = 0.3;
  const SweepRun run = InspectSimulated(nominal_, {}, 1.5, 13, {}, dim);
  for (const auto& e : run.result.elements) EXPECT_NE(e.decision, Decision::kNok) << "exposure 0.3: " << Describe(e);
  // The paper's fixed Canny thresholds lose them (the reason for the new rule).
  AssemblyInspectionOptions paper;
  paper.decision = DecisionRule::kPaper;
  const SweepRun baseline = InspectSimulated(nominal_, {}, 1.5, 13, paper, dim);
  int paper_nok = 0;
  for (const auto& e : baseline.result.elements) paper_nok += e.decision == Decision::kNok;
  EXPECT_GT(paper_nok, 0);
}

TEST_F(SweepTest, ConformShinyElementsAreNotNok) {
  SweepScene shiny;
  shiny.specular = 0.9;
  const SweepRun run = InspectSimulated(nominal_, {}, 1.5, 17, {}, shiny);
  for (const auto& e : run.result.elements) EXPECT_NE(e.decision, Decision::kNok) << "specular 0.9: " << Describe(e);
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

// Wrong parts, 3 mm moves and 10 deg turns keep most of an element's edges in place: the
// paper's matched ratio could not separate them from conform elements (0.40-0.59 against
// 0.60-0.78). With the default options, a fit beyond tolerance whose residuals are
// clearly smaller than the best fit's within tolerance finds the moves and turns, and the
// shape test (one half of the box found beside on its own) finds the wrong parts.
TEST_F(SweepTest, SubtleDefectsAreDetected) {
  std::vector<std::string> wrong, moved;
  for (const auto& name : Elements()) {
    wrong.push_back(name + ":wrong");
    moved.push_back(name + ":moved:3,0,0");
  }
  ExpectAllDetected(wrong);
  ExpectAllDetected(moved);
  ExpectAllDetected(TurnedAsymmetric(Elements(), "10"));
}

// The sample's wrong brackets, bolts and standoffs are shorter copies (their top half
// lower); the shape test reports that half and how much lower, within 2 mm of the
// difference of the two meshes' heights (computed from the meshes here).
TEST_F(SweepTest, WrongPartsAreWrongShapeWithTheirHeightMeasured) {
  std::vector<std::string> items;
  for (const auto& name : Elements()) {
    ElementKind kind;
    if (ElementKindFromPartName(name, &kind) && kind != ElementKind::kClip) items.push_back(name + ":wrong");
  }
  ASSERT_GE(items.size(), 4u);
  const std::vector<PartDefect> defects = ParseDefectList(items, nominal_);
  const SweepRun run = InspectSimulated(nominal_, defects, 1.5, 3);
  int measured = 0;
  for (const PartDefect& defect : defects) {
    const ElementResult& e = Find(run, defect.part);
    ASSERT_EQ(e.decision, Decision::kNok) << Describe(e);
    EXPECT_EQ(e.reason, "wrong_shape") << Describe(e);
    if (!e.shape.measured()) continue;  // decided before (context it hides is seen)
    ++measured;
    EXPECT_EQ(e.shape.axis, 2) << Describe(e);
    EXPECT_EQ(e.shape.side, 1) << Describe(e);
    const Mesh& nominal_mesh = *nominal_.parts[static_cast<std::size_t>(e.part)].mesh;
    const double lower = nominal_mesh.bounding_box().max().z() - defect.replacement->bounding_box().max().z();
    ASSERT_GT(lower, 5.0) << defect.part;
    EXPECT_NEAR(-e.shape.shift_mm, lower, 2.0) << Describe(e);
    EXPECT_LT(e.shape_log10_nfa, run.options.log10_nfa) << Describe(e);
  }
  EXPECT_GE(measured, 3);
  // The shape test off: the same wrong parts pass as ok (what the test adds).
  AssemblyInspectionOptions off;
  off.shape_test = false;
  const SweepRun without = InspectSimulated(nominal_, defects, 1.5, 3, off);
  int ok = 0;
  for (const PartDefect& defect : defects) ok += Find(without, defect.part).decision == Decision::kOk;
  EXPECT_GE(ok, static_cast<int>(defects.size()) - 1);
}

// --expected-contrast: edgelets that show no edge in the CAD rendered at the pose (a crease
// between faces of one shade) are not considered, so conform elements of the simulated
// station, whose lighting is the renderer's, match nearly all that is left.
TEST_F(SweepTest, ExpectedContrastLeavesOutEdgeletsTheCadCannotShow) {
  AssemblyInspectionOptions with, plain_options;
  plain_options.decision = with.decision = DecisionRule::kPaper;
  with.expected_contrast = true;
  const SweepRun plain = InspectSimulated(nominal_, {}, 1.5, 5, plain_options);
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

// The measured element pose: simulated moves and turns are reported within 1 mm and 2
// degrees of the truth (box-centre distance and angle of the relative rotation).
TEST_F(SweepTest, MeasuredOffsetsMatchTheTruth) {
  std::vector<std::string> asymmetric;
  for (const auto& item : TurnedAsymmetric(Elements(), "0")) asymmetric.push_back(item.substr(0, item.find(':')));
  ASSERT_GE(asymmetric.size(), 3u);
  for (const char* defect : {"moved:3,0,0", "moved:0,6,0", "moved:6,8,0", "moved:12,16,0", "turned:10", "turned:30"}) {
    std::vector<std::string> items;
    for (const auto& name : asymmetric) items.push_back(name + ":" + defect);
    const std::vector<PartDefect> defects = ParseDefectList(items, nominal_);
    const SweepRun run = InspectSimulated(nominal_, defects, 1.0, 23);
    for (const PartDefect& d : defects) {
      const ElementResult& e = Find(run, d.part);
      const Part& part = nominal_.GetPart(d.part);
      const Eigen::Vector3d centre = part.mesh->bounding_box().center();
      const Rigid3 truth = part.world_from_part * d.part_from_moved;
      const double true_mm = (truth * centre - part.world_from_part * centre).norm();
      const double true_deg = truth.RotationAngleTo(part.world_from_part) * 180 / std::numbers::pi;
      ASSERT_TRUE(e.pose.measured) << d.part << " " << defect << ": " << Describe(e);
      EXPECT_NEAR(e.pose.offset_mm, true_mm, 1.0) << d.part << " " << defect << ": " << Describe(e);
      // The angle of the measured placement against the true one: 0, or 180 degrees for an
      // element that a half turn maps onto itself (the image cannot tell those apart).
      const double error_deg = e.pose.world_from_part.RotationAngleTo(truth) * 180 / std::numbers::pi;
      EXPECT_TRUE(error_deg < 2.0 || error_deg > 178.0)
          << d.part << " " << defect << ": " << error_deg << " deg from the truth; " << Describe(e);
      if (error_deg < 2.0) {
        EXPECT_NEAR(e.pose.offset_deg, true_deg, 2.0) << d.part << " " << defect;
      }
      // Beyond the small ones (see SubtleDefectsAreDetected), each is also called nok.
      if (true_mm >= 6 || true_deg >= 30) {
        EXPECT_EQ(e.decision, Decision::kNok) << d.part << " " << defect << ": " << Describe(e);
      }
      EXPECT_GT(e.pose.sigma_mm, 0) << d.part;
    }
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
