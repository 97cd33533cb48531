#include "cadinspect/acquire/frame_source.h"

#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

RecordedFrameSource::RecordedFrameSource(const Sequence& sequence)
    : reader_(sequence), id_("recorded:" + sequence.name), fps_(sequence.fps > 0 ? sequence.fps : 30.0) {}

bool RecordedFrameSource::Next(AcquiredFrame* frame) {
  int index = 0;
  if (!reader_.Next(&frame->image, &index)) return false;
  frame->index = delivered_++;
  frame->timestamp_s = index / fps_;
  frame->camera_id = id_;
  return true;
}

RenderedFrameSource::RenderedFrameSource(std::function<cv::Mat(int)> render, int count, double fps, std::string id)
    : render_(std::move(render)), count_(count), fps_(fps), id_(std::move(id)) {
  CADINSPECT_CHECK(render_ && count_ >= 0 && fps_ > 0) << "a renderer, a count >= 0 and fps > 0";
}

bool RenderedFrameSource::Next(AcquiredFrame* frame) {
  if (next_ >= count_) return false;
  frame->image = render_(next_);
  if (frame->image.empty() || frame->image.type() != CV_8UC1) {
    throw InternalError("rendered frame " + std::to_string(next_) + " is not 8-bit grey");
  }
  frame->index = next_;
  frame->timestamp_s = next_ / fps_;
  frame->camera_id = id_;
  ++next_;
  return true;
}

std::unique_ptr<FrameSource> SimulatedCameraSource(const SimCamera& camera, std::vector<Rigid3> exact_cam_from_world,
                                                   double fps) {
  const int count = static_cast<int>(exact_cam_from_world.size());
  return std::make_unique<RenderedFrameSource>(
      [&camera, poses = std::move(exact_cam_from_world)](int k) {
        return camera.Capture(poses[static_cast<std::size_t>(k)], static_cast<std::uint64_t>(k));
      },
      count, fps, "simulated");
}

}  // namespace cadinspect
