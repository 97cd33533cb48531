// The hand-held mode on the real cube sequence: every frame tracked, one in five
// inspected, and the cube and the cylinder (both present) decided ok from the fused
// frames; options checked.
#include "cadinspect/inspect/handheld/handheld.h"

#include <gtest/gtest.h>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

TEST(HandheldTest, TheRealCubeSequenceIsTrackedAndItsPresentPartsAreOk) {
  CADINSPECT_REQUIRE_SHARED("video-dev/cube_seq");
  SequenceReadOptions read;
  read.read_truth = true;
  const Sequence sequence = ReadSequence(testing::SharedData("video-dev/cube_seq"), read);
  HandheldOptions options;
  int progress_calls = 0;
  const HandheldResult result = TrackAndInspect(sequence, options, [&](int done, int total) {
    ++progress_calls;
    EXPECT_EQ(total, 100);
    EXPECT_EQ(done, progress_calls);
  });
  ASSERT_EQ(result.frames.size(), 100u);
  for (const TrackedFrame& frame : result.frames) EXPECT_EQ(frame.state, TrackState::kTracked) << frame.index;
  EXPECT_EQ(result.inspected_frames.size(), 20u);
  ASSERT_EQ(result.inspection.elements.size(), 2u);
  for (const ElementResult& element : result.inspection.elements) {
    EXPECT_EQ(sequence.truth->parts.at(element.name).state, PartState::kPresent);
    EXPECT_EQ(element.decision, Decision::kOk) << element.name << ": " << element.reason << " " << element.explanation;
    EXPECT_EQ(element.views.size(), 20u);
  }
}

TEST(HandheldTest, BadOptionsNameTheirField) {
  HandheldOptions options;
  options.inspect_every = 0;
  try {
    options.Check();
    FAIL() << "inspect_every 0 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("inspect_every"), std::string::npos);
  }
  options.inspect_every = 1;
  options.min_quality = 1.5;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace cadinspect
