#include "cadinspect/lens/lens_inspection.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "cadinspect/io/image_io.h"
#include "cadinspect/lens/lens_dataset.h"
#include "cadinspect/lens/simulate.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

// A small lens and sensor, so that the whole chain (plan, simulate, inspect) runs in
// seconds: 140 x 70 mm, a 480 x 360 sensor (the paper's pixel and focal length).
LensSetupOptions SmallSetupOptions() {
  LensSetupOptions options;
  options.lens.length_mm = 140;
  options.lens.width_mm = 70;
  options.lens.crown_mm = 8;
  options.lens.bulge_mm = 10;
  options.lens.sweep_mm = 25;
  options.lens.element_mm = 8;
  options.sensor.width = 480;
  options.sensor.height = 360;
  options.plan.genetic.population = 24;
  options.plan.genetic.generations = 30;
  return options;
}

struct Fixture {
  LensGuideline guideline = DefaultLensGuideline();
  LensSetup setup;
  LensSimulationOptions simulation;
  std::vector<SimulatedLens> lenses;
};

const Fixture& Shared() {
  static const std::unique_ptr<Fixture> fixture = [] {
    auto f = std::make_unique<Fixture>();
    const FuzzyResolutionSystem rules = ReadFuzzyRules(testing::RepositoryDir() / "data/lens/resolution_rules.json");
    f->setup = PlanLens(SmallSetupOptions(), f->guideline, rules);
    f->simulation.lenses = 6;
    f->simulation.keep_images_lenses = 0;
    f->lenses = SimulateLenses(f->setup, f->guideline, f->simulation);
    return f;
  }();
  return *fixture;
}

TEST(LensChainTest, PlanCoversEveryElementAndOwnsItOnce) {
  const Fixture& f = Shared();
  const LensPlan& plan = f.setup.plan;
  ASSERT_FALSE(plan.views.empty());
  EXPECT_TRUE(plan.uncovered.empty()) << plan.uncovered.size() << " elements uncovered";
  ASSERT_EQ(plan.owner.size(), f.setup.lens.elements.size());
  for (std::size_t e = 0; e < plan.owner.size(); ++e) {
    const int owner = plan.owner[e];
    ASSERT_GE(owner, 0) << "element " << e;
    const std::vector<int>& row = f.setup.covered.at(owner);
    EXPECT_TRUE(std::binary_search(row.begin(), row.end(), static_cast<int>(e)))
        << "element " << e << " owned by view " << owner << " which does not cover it";
  }
  // The zones' required resolutions follow the guideline: red finest.
  EXPECT_LT(f.setup.zone_resolution[0].mm_per_px, f.setup.zone_resolution[1].mm_per_px);
  EXPECT_LT(f.setup.zone_resolution[1].mm_per_px, f.setup.zone_resolution[2].mm_per_px);
}

TEST(LensChainTest, PoseMasksFollowThePlan) {
  const Fixture& f = Shared();
  LensStation station(f.setup.lens, f.setup.sensor, f.simulation.station);
  const LensPoseGeometry geometry = station.Prepare(f.setup.plan.views[0]);
  const LensPoseSetup setup = MakeLensPoseSetup(0, geometry, f.setup.covered[0], f.setup.plan.owner,
                                                f.setup.lens.elements, f.setup.sensor);
  int owned = 0, roi = 0;
  for (int y = 0; y < setup.roi.rows; ++y) {
    for (int x = 0; x < setup.roi.cols; ++x) {
      const int e = geometry.element.at<int>(y, x);
      const bool in_roi = setup.roi.at<std::uint8_t>(y, x) != 0;
      const bool is_owned = setup.owned.at<std::uint8_t>(y, x) != 0;
      roi += in_roi;
      owned += is_owned;
      if (is_owned) {
        ASSERT_TRUE(in_roi) << "an owned pixel outside the ROI at " << x << "," << y;
      }
      if (e < 0) {
        ASSERT_FALSE(in_roi);
        continue;
      }
      const bool covered = std::binary_search(f.setup.covered[0].begin(), f.setup.covered[0].end(), e);
      if (covered) {
        ASSERT_TRUE(in_roi) << "a covered element's pixel outside the ROI at " << x << "," << y;
      }
      if (is_owned) {
        ASSERT_EQ(f.setup.plan.owner[e], 0);
      }
      ASSERT_EQ(setup.zones.at<std::uint8_t>(y, x), static_cast<int>(f.setup.lens.elements[e].zone));
    }
  }
  EXPECT_GT(owned, 0);
  EXPECT_GE(roi, owned);
}

TEST(LensChainTest, SimulatedLensesAreJudgedByTheGuideline) {
  const Fixture& f = Shared();
  ASSERT_EQ(f.lenses.size(), 6u);
  for (const SimulatedLens& lens : f.lenses) {
    const LensEvaluation& e = lens.evaluation;
    SCOPED_TRACE(lens.name + " (" + ToString(lens.kind) + ")");
    EXPECT_EQ(e.false_defects, 0);
    EXPECT_EQ(e.defects_found, e.defects_total);
    EXPECT_FALSE(e.false_reject);
    EXPECT_FALSE(e.false_accept);
    switch (lens.kind) {
      case LensSampleKind::kClean:
        EXPECT_TRUE(lens.truth.empty());
        EXPECT_TRUE(lens.result.defects.empty());
        EXPECT_TRUE(lens.result.decision.accepted);
        break;
      case LensSampleKind::kBelow:
        EXPECT_FALSE(lens.truth.empty());
        EXPECT_TRUE(lens.result.decision.accepted);
        break;
      case LensSampleKind::kAbove:
        EXPECT_EQ(e.above_total, 1);
        EXPECT_EQ(e.above_found, 1);
        EXPECT_FALSE(lens.result.decision.accepted);
        break;
    }
  }
}

TEST(LensChainTest, FoundDefectsAreMeasuredInMillimetres) {
  const Fixture& f = Shared();
  int measured = 0;
  for (const SimulatedLens& lens : f.lenses) {
    for (const LensDefectMatch& m : lens.evaluation.matches) {
      if (m.found < 0) continue;
      const SimulatedLensDefect& truth = lens.truth[m.truth];
      const FoundLensDefect& found = lens.result.defects[m.found];
      // The judged size (diameter or length) within a pixel and a half of the truth, and
      // the defect located on the CAD within a millimetre.
      EXPECT_NEAR(m.measured_mm, truth.size_mm, 1.5 * found.mm_per_px + 0.1 * truth.size_mm)
          << lens.name << " defect " << m.truth;
      EXPECT_LT((found.centre_in_lens - truth.centre_in_lens).norm(), 1.0) << lens.name << " defect " << m.truth;
      EXPECT_EQ(found.measured.zone, truth.zone);
      ++measured;
    }
  }
  EXPECT_GT(measured, 3);
}

TEST(LensChainTest, DatasetRoundTripGivesTheSameDecision) {
  const Fixture& f = Shared();
  const SimulatedLens& lens = f.lenses[2];  // "above"
  ASSERT_EQ(lens.kind, LensSampleKind::kAbove);
  testing::TempDir dir;
  LensStationOptions station_options = f.simulation.station;
  station_options.seed = LensNoiseSeed(f.simulation.station.seed, 2);  // as SimulateLenses
  LensStation station(f.setup.lens, f.setup.sensor, station_options);
  const std::vector<LensPoseGeometry> geometry = PrepareLensPoses(station, f.setup);
  std::vector<LensPoseImages> images;
  for (std::size_t p = 0; p < geometry.size(); ++p) {
    images.push_back(station.Acquire(geometry[p], lens.truth, static_cast<int>(p)));
  }
  const auto folder = dir.path() / "lens";
  WriteLensDataset(folder, f.setup.sensor, f.simulation.station.stripes, MakeLensPoseSetups(f.setup, geometry),
                   images, &lens.truth);
  const LensDataset dataset = ReadLensDataset(folder);
  ASSERT_EQ(dataset.poses.size(), f.setup.plan.views.size());
  ASSERT_TRUE(dataset.truth.has_value());
  ASSERT_EQ(dataset.truth->size(), lens.truth.size());
  const LensInspectionResult result = InspectLensDataset(dataset, f.guideline);
  EXPECT_EQ(result.decision.accepted, lens.result.decision.accepted);
  ASSERT_EQ(result.defects.size(), lens.result.defects.size());
  for (std::size_t i = 0; i < result.defects.size(); ++i) {
    EXPECT_EQ(result.defects[i].measured.pixels, lens.result.defects[i].measured.pixels);
    EXPECT_NEAR(result.defects[i].measured.major_axis_mm, lens.result.defects[i].measured.major_axis_mm, 1e-6);
  }
  const LensEvaluation e = EvaluateLens(result, *dataset.truth, f.guideline);
  EXPECT_EQ(e.defects_found, e.defects_total);

  // Bad datasets name the file and the key.
  try {
    ReadLensDataset(dir.path() / "nope");
    ADD_FAILURE() << "no error for a missing folder";
  } catch (const InputError& error) {
    EXPECT_NE(error.file().find("lens.json"), std::string::npos);
  }
  WriteImage(folder / "pose_00" / "roi.png", cv::Mat::zeros(10, 10, CV_8UC1));
  try {
    ReadLensDataset(folder);
    ADD_FAILURE() << "no error for a mis-sized mask";
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "poses[0].folder");
  }
  Json json = Json::parse(ReadFileToString(folder / "lens.json"));
  json["stripes"]["shift_px"] = 5;  // does not divide T = 18
  WriteFileAtomically(folder / "lens.json", json.dump());
  try {
    ReadLensDataset(folder);
    ADD_FAILURE() << "no error for a bad stripe shift";
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "stripes.shift_px");
  }
}

TEST(LensChainTest, EvaluationMatchesByPlaceAndLighting) {
  const LensGuideline guideline = DefaultLensGuideline();
  SimulatedLensDefect truth;
  truth.optics = LensDefectOptics::kTransparent;
  truth.kind = LensDefectKind::kPunctual;
  truth.zone = LensZone::kYellow;
  truth.size_mm = 2.0;  // above yellow's 1.5 mm
  truth.centre_in_lens = {10, 5, 20};
  LensInspectionResult result;
  FoundLensDefect near;
  near.lighting = LensLighting::kStripes;
  near.centre_in_lens = {11, 5, 20};
  near.measured.zone = LensZone::kYellow;
  near.measured.major_axis_mm = 2.0;
  FoundLensDefect wrong_light = near;
  wrong_light.lighting = LensLighting::kUniform;
  FoundLensDefect far = near;
  far.centre_in_lens = {40, 5, 20};
  result.defects = {wrong_light, near, far};
  result.decision.accepted = false;
  const LensEvaluation e = EvaluateLens(result, {truth}, guideline);
  ASSERT_EQ(e.matches.size(), 1u);
  EXPECT_EQ(e.matches[0].found, 1);
  EXPECT_TRUE(e.matches[0].above_limit);
  EXPECT_EQ(e.false_defects, 2);
  EXPECT_TRUE(e.should_reject);
  EXPECT_FALSE(e.false_reject);
  // Accepting it is a false accept; with the truth below the limit, rejecting is a false
  // reject, unless the zone holds more defects than its count allows.
  result.decision.accepted = true;
  EXPECT_TRUE(EvaluateLens(result, {truth}, guideline).false_accept);
  truth.size_mm = 0.5;
  result.decision.accepted = false;
  EXPECT_TRUE(EvaluateLens(result, {truth}, guideline).false_reject);
  EXPECT_FALSE(EvaluateLens(result, {truth, truth, truth}, guideline).false_reject);  // 3 > 2 in yellow
}

TEST(LensChainTest, ARegionCutByTheImageEdgeIsDroppedWhenAnotherPoseSawItWhole) {
  const LensGuideline guideline = DefaultLensGuideline();
  auto defect = [](int pose, double x, double major, bool cut) {
    FoundLensDefect d;
    d.pose = pose;
    d.centre_in_lens = {x, 0, 0};
    d.measured.major_axis_mm = major;
    d.measured.zone = LensZone::kGreen;
    d.cut_by_image_edge = cut;
    return d;
  };
  std::vector<LensPoseResult> poses(3);
  for (int p = 0; p < 3; ++p) poses[p].pose = p;
  poses[0].defects = {defect(0, 0.0, 3.0, false)};             // whole
  poses[1].defects = {defect(1, 0.8, 1.5, true),               // part of it: dropped
                      defect(1, 30.0, 1.0, true)};             // cut, alone: kept
  poses[2].defects = {defect(2, 30.4, 1.0, true)};             // cut as much: the lower pose keeps it
  const LensInspectionResult result = JudgeLens(poses, guideline);
  EXPECT_EQ(result.duplicates, 2);
  ASSERT_EQ(result.defects.size(), 2u);
  EXPECT_EQ(result.defects[0].pose, 0);
  EXPECT_EQ(result.defects[1].pose, 1);
  EXPECT_DOUBLE_EQ(result.defects[1].centre_in_lens.x(), 30.0);
}

}  // namespace
}  // namespace cadinspect
