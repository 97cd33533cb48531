// The recorded and rendered frame sources: frames in order, their indices and
// timestamps, and the end.
#include "cadinspect/acquire/frame_source.h"

#include <gtest/gtest.h>

#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

TEST(FrameSourceTest, RenderedFramesInOrderThenTheEnd) {
  int calls = 0;
  RenderedFrameSource source(
      [&](int k) {
        ++calls;
        return cv::Mat(4, 6, CV_8UC1, cv::Scalar(10 * k));
      },
      3, 25.0, "station");
  AcquiredFrame frame;
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(source.Next(&frame));
    EXPECT_EQ(frame.index, k);
    EXPECT_DOUBLE_EQ(frame.timestamp_s, k / 25.0);
    EXPECT_EQ(frame.image.at<std::uint8_t>(0, 0), 10 * k);
    EXPECT_EQ(frame.camera_id, "station");
  }
  EXPECT_FALSE(source.Next(&frame));
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(source.lost_frames(), 0);
}

TEST(FrameSourceTest, RecordedSequenceFrames) {
  CADINSPECT_REQUIRE_SHARED("video-dev/cube_seq");
  const Sequence sequence = ReadSequence(testing::SharedData("video-dev/cube_seq"));
  RecordedFrameSource source(sequence);
  AcquiredFrame frame;
  int frames = 0;
  while (source.Next(&frame)) {
    EXPECT_EQ(frame.index, frames);
    EXPECT_EQ(frame.image.cols, sequence.camera.width());
    EXPECT_EQ(frame.image.type(), CV_8UC1);
    ++frames;
  }
  EXPECT_EQ(frames, 100);
  EXPECT_NE(source.camera_id().find("cube_seq"), std::string::npos);
}

}  // namespace
}  // namespace cadinspect
