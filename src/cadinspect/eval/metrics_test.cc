// The two counts of FORMATS.md's Scoring section on a hand-made set of calls.
#include "cadinspect/eval/metrics.h"

#include <gtest/gtest.h>

namespace cadinspect {
namespace {

TEST(ScoresTest, StrictCountsUninspectableAsNokDecidedLeavesItOut) {
  Scores scores;
  scores.Add(true, true, false);    // defective, nok: TP
  scores.Add(true, false, true);    // defective, uninspectable: strict TP, decided apart
  scores.Add(false, false, false);  // conform, ok: TN
  scores.Add(false, false, true);   // conform, uninspectable: strict FP, decided apart
  scores.Add(false, true, false);   // conform, nok: FP
  scores.Add(true, false, false);   // defective, ok: FN
  EXPECT_EQ(scores.total(), 6);
  EXPECT_EQ(scores.strict.tp, 2);
  EXPECT_EQ(scores.strict.fp, 2);
  EXPECT_EQ(scores.strict.tn, 1);
  EXPECT_EQ(scores.strict.fn, 1);
  EXPECT_EQ(scores.strict.uninspectable, 2);
  EXPECT_EQ(scores.decided.total(), 4);
  EXPECT_EQ(scores.decided.tp, 1);
  EXPECT_EQ(scores.decided.fp, 1);
  EXPECT_EQ(scores.decided.tn, 1);
  EXPECT_EQ(scores.decided.fn, 1);
  EXPECT_EQ(scores.uninspectable, 2);
  EXPECT_EQ(scores.uninspectable_defective, 1);
  EXPECT_NEAR(scores.UninspectableShare(), 2.0 / 6, 1e-12);
  // F of the decided count: P = R = 1/2.
  EXPECT_NEAR(scores.decided.FScore(), 0.5, 1e-12);
  Scores twice = scores;
  twice += scores;
  EXPECT_EQ(twice.decided.total(), 8);
  EXPECT_EQ(twice.uninspectable_defective, 2);
  const Json json = scores.ToJson();
  EXPECT_EQ(json["strict"]["tp"], 2);
  EXPECT_EQ(json["decided"]["elements"], 4);
  EXPECT_EQ(json["uninspectable"], 2);
}

}  // namespace
}  // namespace cadinspect
