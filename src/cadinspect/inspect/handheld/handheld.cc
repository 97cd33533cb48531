#include "cadinspect/inspect/handheld/handheld.h"

#include <chrono>
#include <cstdio>

#include "cadinspect/util/error.h"

namespace cadinspect {

void HandheldOptions::Check() const {
  tracker.Check();
  inspection.Check();
  if (inspect_every < 1) throw InputError("<options>", "inspect_every", "expected >= 1");
  if (!(min_quality >= 0 && min_quality <= 1)) throw InputError("<options>", "min_quality", "expected 0..1");
}

std::string FrameViewId(int index) {
  char id[32];
  std::snprintf(id, sizeof(id), "frame_%04d", index);
  return id;
}

HandheldResult TrackAndInspect(const Sequence& sequence, const HandheldOptions& options,
                               const std::function<void(int, int)>& progress) {
  options.Check();
  HandheldResult result;
  EdgeTracker tracker(sequence.assembly, sequence.camera, sequence.first_cam_from_world, options.tracker);
  FrameReader reader(sequence);
  std::vector<ViewInput> inputs;
  cv::Mat grey;
  int index = 0;
  const auto start = std::chrono::steady_clock::now();
  while (reader.Next(&grey, &index)) {
    TrackedFrame frame = tracker.Track(grey, index);
    if (frame.state == TrackState::kTracked && frame.quality >= options.min_quality &&
        index % options.inspect_every == 0) {
      inputs.push_back({FrameViewId(index), grey.clone(), sequence.camera, frame.cam_from_world});
      result.inspected_frames.push_back(index);
    }
    result.frames.push_back(std::move(frame));
    if (progress) progress(static_cast<int>(result.frames.size()), reader.count());
  }
  const auto tracked = std::chrono::steady_clock::now();
  result.tracking_seconds = std::chrono::duration<double>(tracked - start).count();
  const AssemblyInspector inspector(sequence.assembly, options.inspection);
  result.inspection = inspector.InspectImages(sequence.name, inputs);
  result.inspection_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tracked).count();
  return result;
}

}  // namespace cadinspect
