#include <gtest/gtest.h>

#include "cadinspect/inspect/pores/robocam.h"
#include "cadinspect/sim/pore_station.h"

namespace cadinspect {
namespace {

struct LoopRun {
  RoboCamResult result;
  std::set<int> clogged;
};

LoopRun RunOn(const std::vector<ScreenOptions>& screens, PoreLoop loop, const CloggingOptions& clogging,
              const PoreStationOptions& station_options = {}) {
  const MeshScreenModel nominal = MakeMeshScreenModel(screens);
  LoopRun run;
  run.clogged = ChooseCloggedPores(nominal, clogging);
  const MeshScreenModel printed = MakeMeshScreenModel(screens, run.clogged);
  const PoreStation station(printed, RoboCamCamera(), station_options);
  RoboCamOptions options;
  options.loop = loop;
  run.result = RunRoboCam(nominal, RoboCamCamera(), [&](const Rigid3& pose) { return station.Capture(pose).image; },
                          options);
  return run;
}

TEST(RoboCamTest, FlatScreenEndToEnd) {
  ScreenOptions flat;
  flat.width_mm = flat.height_mm = 40;
  flat.pitch_mm = 1.1;
  flat.pore_sides = 16;
  CloggingOptions clogging;
  clogging.singles = 30;
  clogging.clusters = 4;
  clogging.cluster_size = 5;
  const LoopRun run = RunOn({flat}, PoreLoop::kRoboCam, clogging);
  const PoreScore score = ScoreAgainstTruth(run.result.pores, run.clogged);
  std::printf("pores %zu clogged %zu: TP %d FP %d FN %d precision %.4f recall %.4f coverage %.4f pore coverage %.4f "
              "iterations %d captures %d\n",
              run.result.pores.size(), run.clogged.size(), score.tp, score.fp, score.fn, score.precision, score.recall,
              run.result.coverage, run.result.pore_coverage, run.result.iterations, run.result.captures);
  for (const RoboCamImage& im : run.result.images)
    std::printf("  screen %d it %d pnp %d (%s) rect %dx%d ref %d seen %d clogged %d gate %.1f rectified %.2f mm\n",
                im.screen, im.iteration, im.pnp_ok, im.pnp_message.c_str(), im.rectangle.width, im.rectangle.height,
                im.reference_pores, im.captured_pores, im.clogged, im.gate_px, im.rectification_mm);
  for (std::size_t k = 0; k < run.result.sweep_thresholds.size(); ++k) {
    const PoreScore sk = ScoreAggregation(run.result.sweep_by_id[k], run.clogged);
    std::printf("  sweep %.2f: precision %.4f recall %.4f\n", run.result.sweep_thresholds[k], sk.precision, sk.recall);
  }
  EXPECT_GE(score.recall, 0.98);
  EXPECT_GE(score.precision, 0.98);
  // The threshold sweep: mid-grey thresholds give the same answer; one at the material's
  // grey (0.3: material 0.18-0.30 plus noise) joins material into pores and calls open
  // pores clogged.
  ASSERT_EQ(run.result.sweep_by_id.size(), run.result.sweep_thresholds.size());
  for (std::size_t k = 0; k < run.result.sweep_thresholds.size(); ++k) {
    const PoreScore sk = ScoreAggregation(run.result.sweep_by_id[k], run.clogged);
    if (run.result.sweep_thresholds[k] >= 0.45 && run.result.sweep_thresholds[k] <= 0.85) {
      EXPECT_GE(sk.precision, 0.98) << run.result.sweep_thresholds[k];
      EXPECT_GE(sk.recall, 0.98) << run.result.sweep_thresholds[k];
    }
    if (run.result.sweep_thresholds[k] <= 0.3) {
      EXPECT_LT(sk.precision, 0.5) << run.result.sweep_thresholds[k];
    }
  }
  EXPECT_GE(run.result.pore_coverage, 0.98);
  // The pose-quality figure (§5.2.1): the reference at the PnP pose agrees with the
  // capture almost everywhere (blur and noise only).
  for (const RoboCamImage& im : run.result.images) {
    EXPECT_TRUE(im.pnp_ok);
    EXPECT_LT(im.mask_error, 0.05) << im.iteration;
  }
}

double MeanWindowOverlap(const RoboCamResult& r) {
  double sum = 0;
  int n = 0;
  for (const CoveragePlan& plan : r.screens)
    for (const CoveragePose& pose : plan.poses) sum += pose.window_overlap, ++n;
  return n ? sum / n : 0;
}

// Figures 12 and 15 on a curved screen: without physical rectification the images land
// 1-2 cm (and, with an arm whose orientation error is 4-8 degrees, several degrees) from
// their planned poses, cover less of the planned window, and the loop needs more poses.
TEST(RoboCamTest, CurvedScreenPhysicalRectificationBeatsDigitalOnly) {
  ScreenOptions cylinder;
  cylinder.shape = ScreenShape::kCylinder;
  cylinder.width_mm = 45;
  cylinder.height_mm = 25;
  cylinder.radius_mm = 30;
  CloggingOptions clogging;
  clogging.singles = 20;
  clogging.clusters = 2;
  clogging.cluster_size = 4;
  PoreStationOptions arm;
  arm.positioner.min_rotation_error_deg = 4;
  arm.positioner.max_rotation_error_deg = 8;
  const LoopRun robocam = RunOn({cylinder}, PoreLoop::kRoboCam, clogging, arm);
  const LoopRun digital = RunOn({cylinder}, PoreLoop::kDigitalOnly, clogging, arm);
  const auto distance = [](const RoboCamResult& r) {
    double sum = 0;
    int n = 0;
    for (const RoboCamImage& im : r.images)
      if (im.pnp_ok) sum += PlannedToEstimatedMm(im), ++n;
    return n ? sum / n : 1e9;
  };
  const PoreScore score = ScoreAgainstTruth(robocam.result.pores, robocam.clogged);
  std::printf("robocam: %d poses, coverage %s, overlap %.3f, distance %.2f mm, recall %.3f precision %.3f\n",
              robocam.result.iterations, ::testing::PrintToString(robocam.result.screens[0].coverage).c_str(),
              MeanWindowOverlap(robocam.result), distance(robocam.result), score.recall, score.precision);
  std::printf("digital-only: %d poses, coverage %s, overlap %.3f, distance %.2f mm\n", digital.result.iterations,
              ::testing::PrintToString(digital.result.screens[0].coverage).c_str(), MeanWindowOverlap(digital.result),
              distance(digital.result));
  EXPECT_GE(score.recall, 0.98);
  EXPECT_GE(score.precision, 0.98);
  EXPECT_GE(robocam.result.pore_coverage, 0.98);
  // Figure 12(a): the rectified images are far closer to their plan (the arm misses by 9-22 mm).
  EXPECT_LT(distance(robocam.result), 5.0);
  EXPECT_GT(distance(digital.result), 9.0);
  // Figure 12(b) and 15: less of each window, lower coverage after as many poses, more poses.
  EXPECT_LT(MeanWindowOverlap(digital.result), MeanWindowOverlap(robocam.result));
  const std::vector<double>& rc = robocam.result.screens[0].coverage;
  const std::vector<double>& dc = digital.result.screens[0].coverage;
  ASSERT_FALSE(rc.empty());
  ASSERT_FALSE(dc.empty());
  const std::size_t k = std::min(rc.size(), dc.size());
  double gap = 0;
  for (std::size_t i = 0; i < k; ++i) {
    EXPECT_LT(dc[i], rc[i]) << "after " << i + 1 << " poses";
    gap += (rc[i] - dc[i]) / static_cast<double>(k);
  }
  EXPECT_GT(gap, 0.03) << "mean coverage gap over the first " << k << " poses";
  EXPECT_GT(digital.result.iterations, robocam.result.iterations);
}

}  // namespace
}  // namespace cadinspect
