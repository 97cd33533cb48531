// The hand-held mode (issue 18, paper 000 §3.1.2, §5.2.5): a camera filmed the assembly;
// its pose is tracked against the CAD frame by frame (localize/edge_tracker.h), and the
// well-tracked frames are inspected with the same per-view evidence and decisions as
// `cadinspect inspect` (inspect/assembly), fused over the frames at the end.
#pragma once

#include <functional>
#include <vector>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/io/sequence.h"
#include "cadinspect/localize/edge_tracker.h"

namespace cadinspect {

struct HandheldOptions {
  TrackerOptions tracker;
  AssemblyInspectionOptions inspection;
  int inspect_every = 5;        // one tracked frame in this many is inspected
  double min_quality = 0.5;     // tracked frames of a lower quality (outline support share) are not inspected

  void Check() const;  // InputError("<options>", field, ...)
};

struct HandheldResult {
  std::vector<TrackedFrame> frames;       // one per frame, in order
  std::vector<int> inspected_frames;      // the frames whose evidence was fused
  AssemblyInspectionResult inspection;    // its views are the inspected frames ("frame_0005", ...)
  double tracking_seconds = 0;            // all frames
  double inspection_seconds = 0;
};

// The id of frame `index` as a view of the inspection.
std::string FrameViewId(int index);

// progress(frames done, frames in all or -1 when unknown).
HandheldResult TrackAndInspect(const Sequence& sequence, const HandheldOptions& options,
                               const std::function<void(int, int)>& progress = {});

}  // namespace cadinspect
