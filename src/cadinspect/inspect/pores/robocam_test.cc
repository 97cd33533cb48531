#include <gtest/gtest.h>

#include "cadinspect/inspect/pores/robocam.h"
#include "cadinspect/sim/pore_station.h"

namespace cadinspect {
namespace {

struct LoopRun {
  RoboCamResult result;
  std::set<int> clogged;
};

LoopRun RunOn(const std::vector<ScreenOptions>& screens, PoreLoop loop, const CloggingOptions& clogging) {
  const MeshScreenModel nominal = MakeMeshScreenModel(screens);
  LoopRun run;
  run.clogged = ChooseCloggedPores(nominal, clogging);
  const MeshScreenModel printed = MakeMeshScreenModel(screens, run.clogged);
  const PoreStation station(printed, RoboCamCamera());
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
    if (run.result.sweep_thresholds[k] <= 0.3) EXPECT_LT(sk.precision, 0.5) << run.result.sweep_thresholds[k];
  }
  EXPECT_GE(run.result.pore_coverage, 0.98);
  // The pose-quality figure (§5.2.1): the reference at the PnP pose agrees with the
  // capture almost everywhere (blur and noise only).
  for (const RoboCamImage& im : run.result.images) {
    EXPECT_TRUE(im.pnp_ok);
    EXPECT_LT(im.mask_error, 0.05) << im.iteration;
  }
}

}  // namespace
}  // namespace cadinspect
