// The recorded and rendered frame sources: frames in order, their indices and
// timestamps, and the end.
#include "cadinspect/acquire/frame_source.h"

#include <gtest/gtest.h>

#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"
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

TEST(FrameSourceTest, TheSimulatedStationsCamera) {
  const Assembly nominal = MakeSampleAssembly({});
  const TrueScene scene = MakeTrueScene(nominal, {});
  const Camera camera = Camera::Pinhole(320, 240, 400, 400, 159.5, 119.5);
  const SimCamera sim(scene, camera);
  OrbitOptions orbit;
  orbit.count = 2;
  const ViewSet views = MakeOrbitViews(nominal, camera, orbit);
  std::vector<Rigid3> poses;
  for (const View& view : views.views) poses.push_back(view.cam_from_world);
  const std::unique_ptr<FrameSource> source = SimulatedCameraSource(sim, poses, 10);
  AcquiredFrame frame;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    ASSERT_TRUE(source->Next(&frame));
    EXPECT_EQ(cv::norm(frame.image, sim.Capture(poses[k], k), cv::NORM_INF), 0.0) << k;
    EXPECT_DOUBLE_EQ(frame.timestamp_s, k / 10.0);
  }
  EXPECT_FALSE(source->Next(&frame));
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
