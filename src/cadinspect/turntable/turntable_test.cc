// The turntable chain end to end on simulated sequences written to disk and read back:
// the parts (two scratches, a dent, a clean part) at a coarser alpha than the
// demo's 1 degree, scored against the simulator's truth; and bad sequence folders.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>

#include "cadinspect/testing/testing.h"
#include "cadinspect/turntable/simulate.h"
#include "cadinspect/turntable/turntable_inspection.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

using testing::TempDir;

TurntableSimulationOptions Coarse(std::uint64_t seed) {
  TurntableSimulationOptions options;
  options.station.angle_step_deg = 3.0;  // 120 images
  options.calibration_step_deg = 15.0;   // 24 board images
  options.seed = seed;
  return options;
}

struct Scored {
  TurntableInspectionResult result;
  TurntableEvaluation evaluation;
};

Scored SimulateAndInspect(const std::filesystem::path& folder, const std::string& part, std::uint64_t seed) {
  SimulateTurntableSequence(folder, part, Coarse(seed));
  const TurntableSequence sequence = ReadTurntableSequence(folder);
  const std::optional<TurntableTruth> truth = ReadTurntableTruth(folder);
  EXPECT_TRUE(truth.has_value());
  Scored scored;
  scored.result = InspectTurntable(sequence);
  EXPECT_TRUE(scored.result.ok) << scored.result.message;
  if (scored.result.ok && truth) scored.evaluation = EvaluateTurntable(scored.result, sequence, *truth);
  const TurntableEvaluation& e = scored.evaluation;
  std::cout << part << ": " << scored.result.defects.size() << " defects, " << scored.result.abnormal << " abnormal of "
            << scored.result.inspected << " points; false defects " << e.false_defects << " (single shot "
            << e.baseline_false_defects << "); magnification " << 100 * e.magnification_error << " %, axis "
            << e.axis_error_deg << " deg, centre " << e.centre_error_px << " px, pose " << e.pose_position_error_mm
            << " mm " << e.pose_angle_error_deg << " deg\n";
  for (const TurntableDefectScore& d : e.defects) {
    std::cout << "  " << d.name << ": recall " << d.recall << " of " << d.truth_points << " points, single shot "
              << d.baseline_recall << "\n";
  }
  return scored;
}

void ExpectCalibratedAndLocated(const TurntableEvaluation& e) {
  EXPECT_LT(e.magnification_error, 1e-3);  // 0.1 %
  EXPECT_LT(e.axis_error_deg, 0.05);
  EXPECT_LT(e.centre_error_px, 0.1);
  EXPECT_LT(e.pose_position_error_mm, 0.1);
  EXPECT_LT(e.pose_angle_error_deg, 0.1);
}

TEST(TurntableInspectionTest, ScratchesFoundAndBaselineWorse) {
  TempDir dir;
  const Scored s = SimulateAndInspect(dir.path() / "scratches", "scratches", 1);
  ASSERT_TRUE(s.result.ok);
  ExpectCalibratedAndLocated(s.evaluation);
  ASSERT_EQ(s.evaluation.defects.size(), 2u);
  double baseline_worst = 1;
  for (const TurntableDefectScore& d : s.evaluation.defects) {
    EXPECT_GE(d.recall, 0.9) << d.name;
    EXPECT_GT(d.truth_points, 10) << d.name;
    baseline_worst = std::min(baseline_worst, d.baseline_recall);
  }
  EXPECT_EQ(s.evaluation.false_defects, 0);
  // The single shot, even on the image each defect shows best in, finds less or more
  // that is not there.
  EXPECT_TRUE(s.evaluation.baseline_false_defects > 0 || baseline_worst < 0.9);
  // Each scratch is one defect found on the CAD where it is.
  EXPECT_GE(s.result.defects.size(), 2u);
}

TEST(TurntableInspectionTest, DentFoundCleanPartClean) {
  TempDir dir;
  const Scored dent = SimulateAndInspect(dir.path() / "dent", "dent", 2);
  ASSERT_TRUE(dent.result.ok);
  ASSERT_EQ(dent.evaluation.defects.size(), 1u);
  EXPECT_GE(dent.evaluation.defects[0].recall, 0.9);
  EXPECT_EQ(dent.evaluation.false_defects, 0);
  EXPECT_TRUE(dent.evaluation.baseline_false_defects > 0 || dent.evaluation.defects[0].baseline_recall < 0.9);
  const Scored clean = SimulateAndInspect(dir.path() / "clean", "clean", 3);
  ASSERT_TRUE(clean.result.ok);
  ExpectCalibratedAndLocated(clean.evaluation);
  EXPECT_EQ(clean.result.defects.size(), 0u);
  EXPECT_EQ(clean.evaluation.false_defects, 0);
  // The bottom is never seen and says so; the rest is inspected.
  EXPECT_GT(clean.result.inspected, 3000);
  EXPECT_GT(clean.result.uninspected, 1000);
}

// Issue 21: sequences rendered by Blender Cycles (path tracing, GGX metal with roughness
// varied over the faces, pixel filter, real V grooves, sensor noise), not by our station.
TEST(TurntableInspectionTest, BlenderSequencesEveryDefectNoFalseOne) {
  CADINSPECT_REQUIRE_SHARED("turntable-dev");
  int sequences = 0, paper_rule_false = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::SharedData("turntable-dev"))) {
    if (!std::filesystem::exists(entry.path() / "turntable.json")) continue;
    ++sequences;
    const TurntableSequence sequence = ReadTurntableSequence(entry.path());
    const std::optional<TurntableTruth> truth = ReadTurntableTruth(entry.path());
    ASSERT_TRUE(truth.has_value()) << entry.path();
    const TurntableInspectionResult result = InspectTurntable(sequence);
    ASSERT_TRUE(result.ok) << entry.path() << ": " << result.message;
    const TurntableEvaluation e = EvaluateTurntable(result, sequence, *truth);
    ExpectCalibratedAndLocated(e);
    for (const TurntableDefectScore& d : e.defects) {
      EXPECT_GE(d.recall, 0.9) << sequence.name << " " << d.name;
      EXPECT_GT(d.truth_points, 10) << sequence.name << " " << d.name;
    }
    EXPECT_EQ(e.false_defects, 0) << sequence.name;
    EXPECT_EQ(result.defects.size(), truth->defects.size()) << sequence.name;  // each scratch one defect
    // The paper's rule (every cluster of abnormal points a defect) on the same points.
    TurntableInspectionOptions paper;
    paper.defect_peak_lambdas = 1;
    const TurntableInspectionResult with_paper_rule = InspectTurntable(sequence, paper);
    ASSERT_TRUE(with_paper_rule.ok);
    EXPECT_EQ(with_paper_rule.abnormal, result.abnormal);
    paper_rule_false += EvaluateTurntable(with_paper_rule, sequence, *truth, paper).false_defects;
  }
  EXPECT_GE(sequences, 2);
  // The smooth change of the riser's glint near its corners makes one (docs/TURNTABLE.md).
  EXPECT_GE(paper_rule_false, 1);
}

// Issue 21, on our own station: what the Blender sequences showed it lacked (pixels that
// integrate their area, blur, roughness varying over a face) and rounded edges. The edge
// break keeps the grid off the rounded edges' glints, and the defect rule (a peak of 4
// lambdas) off the roughness's smooth changes; the paper's cell and rule are not enough.
TEST(TurntableInspectionTest, RoundedEdgesAndVariedRoughness) {
  TempDir dir;
  TurntableSimulationOptions options = Coarse(5);
  options.station.pixel_samples = 2;
  options.station.blur_sigma_px = 0.7;
  options.station.shininess_variation = 0.3;
  options.station.edge_radius_mm = 0.3;
  const std::filesystem::path folder = dir.path() / "scratches";
  SimulateTurntableSequence(folder, "scratches", options);
  const TurntableSequence sequence = ReadTurntableSequence(folder);
  const std::optional<TurntableTruth> truth = ReadTurntableTruth(folder);
  ASSERT_TRUE(truth.has_value());
  TurntableInspectionOptions ours;
  ours.edge_break_mm = 0.3;
  const TurntableInspectionResult result = InspectTurntable(sequence, ours);
  ASSERT_TRUE(result.ok) << result.message;
  const TurntableEvaluation e = EvaluateTurntable(result, sequence, *truth, ours);
  ASSERT_EQ(e.defects.size(), 2u);
  for (const TurntableDefectScore& d : e.defects) EXPECT_GE(d.recall, 0.9) << d.name;
  EXPECT_EQ(e.false_defects, 0);
  // Without the edge break, or with the paper's rule, false defects appear.
  TurntableInspectionOptions sharp = ours, paper = ours;
  sharp.edge_break_mm = 0;
  paper.defect_peak_lambdas = 1;
  const TurntableInspectionResult sharp_result = InspectTurntable(sequence, sharp);
  const TurntableInspectionResult paper_result = InspectTurntable(sequence, paper);
  ASSERT_TRUE(sharp_result.ok && paper_result.ok);
  const int sharp_false = EvaluateTurntable(sharp_result, sequence, *truth, sharp).false_defects;
  const int paper_false = EvaluateTurntable(paper_result, sequence, *truth, paper).false_defects;
  std::cout << "rounded edges, varied roughness: false defects " << e.false_defects << "; without the edge break "
            << sharp_false << "; with the paper's rule " << paper_false << "\n";
  EXPECT_GE(sharp_false, 1);
  EXPECT_GE(paper_false, 1);
}

TEST(TurntableSequenceTest, BadFoldersNameTheFileAndKey) {
  TempDir dir;
  EXPECT_THROW(ReadTurntableSequence(dir.path()), InputError);  // no turntable.json
  TurntableSimulationOptions options = Coarse(4);
  options.station.angle_step_deg = 90;  // 4 frames
  options.calibration_step_deg = 45;
  const std::filesystem::path folder = dir.path() / "s";
  SimulateTurntableSequence(folder, "clean", options);
  EXPECT_NO_THROW(ReadTurntableSequence(folder));
  // Simulating into a folder that is not empty is refused (nothing is overwritten).
  EXPECT_THROW(SimulateTurntableSequence(folder, "clean", options), InputError);
  std::string text = ReadFileToString(folder / "turntable.json");
  const auto replace = [&](const std::string& from, const std::string& to) {
    std::string changed = text;
    changed.replace(changed.find(from), from.size(), to);
    WriteFileAtomically(folder / "turntable.json", changed);
  };
  replace("\"width\": 800", "\"width\": 640");
  try {
    ReadTurntableSequence(folder);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "calibration[0].image") << e.what();
  }
  replace("calibration/b000.png", "../b000.png");
  EXPECT_THROW(ReadTurntableSequence(folder), InputError);
  replace("\"inner_y\": 6", "\"inner_y\": 7");
  try {
    ReadTurntableSequence(folder);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "board.inner_y") << e.what();
  }
}

TEST(TurntableInspectionTest, BadOptionsNameTheField) {
  const auto with = [](const std::function<void(TurntableInspectionOptions&)>& change) {
    return [change] {
      TurntableInspectionOptions options;
      change(options);
      options.Check();
    };
  };
  EXPECT_NO_THROW(with([](auto&) {})());
  EXPECT_NO_THROW(with([](auto& o) { o.defect_peak_lambdas = 1; })());  // the paper's rule
  testing::ExpectInputErrorKey(with([](auto& o) { o.defect_peak_lambdas = 0.5; }), "defect_peak_lambdas");
  testing::ExpectInputErrorKey(with([](auto& o) { o.defect_peak_lambdas = std::nan(""); }), "defect_peak_lambdas");
  testing::ExpectInputErrorKey(with([](auto& o) { o.min_defect_points = 0; }), "min_defect_points");
  testing::ExpectInputErrorKey(with([](auto& o) { o.edge_break_mm = -0.1; }), "edge_break_mm");
  testing::ExpectInputErrorKey(with([](auto& o) { o.min_window_fraction = 0; }), "min_window_fraction");
  testing::ExpectInputErrorKey(with([](auto& o) { o.lambda_factors = {1.0, -2.0}; }), "lambda_factors");
}

}  // namespace
}  // namespace cadinspect
