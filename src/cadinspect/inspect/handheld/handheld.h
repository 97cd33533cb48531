// The hand-held mode (issue 18, paper 000 §3.1.2, §5.2.5, §6.5): a camera films the
// assembly; its pose is tracked against the CAD frame by frame
// (localize/edge_tracker.h), well-tracked key frames are inspected with the same
// per-view evidence as `cadinspect inspect` (inspect/assembly), each element's state is
// updated as the frames arrive, the operator is guided to the viewpoints still needed
// (guidance.h), and the final decisions fuse the inspected frames with `inspect`'s own
// decision code.
//
// Key frames: successive frames of a video see nearly the same thing, so their edge
// evidence is not independent; pooling 20 frames of one viewpoint as 20 views would
// overstate its significance and cost 20 views' fits. A tracked frame is inspected
// only when its viewing direction (from the assembly's centre) is `key_frame_deg` away
// from every frame inspected before, and at most one frame in `inspect_every`.
//
// The live state of an element (before the end) comes from its pooled evidence at the
// nominal placement (ReadNominalEvidence, inspect/assembly): nok (missing) when the context edges it should hide are seen
// beyond chance; nok (not at its place) when its outline is at chance level where a
// conform one would have been significant; ok when its outline is supported
// significantly and by at least
// `inspection.search_below_share` beyond chance (where the final rule would not look
// for it elsewhere); undecided otherwise. The final decision measures each element's
// placement over all the inspected frames (misplaced, wrong shape) and may differ.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/inspect/handheld/guidance.h"
#include "cadinspect/io/sequence.h"
#include "cadinspect/localize/edge_tracker.h"

namespace cadinspect {

struct HandheldOptions {
  TrackerOptions tracker;
  AssemblyInspectionOptions inspection;
  int inspect_every = 5;        // at most one tracked frame in this many is inspected
  double min_quality = 0.5;     // tracked frames of a lower quality (outline support share) are not inspected
  double key_frame_deg = 2.0;   // a frame is inspected only this far (viewing direction) from every inspected one (0: no such test)
  GuidanceOptions guidance;

  void Check() const;  // InputError("<options>", field, ...)
};

// An element's state while the frames arrive.
struct ElementLive {
  int part = -1;
  std::string name;
  Decision decision = Decision::kUninspectable;  // kUninspectable: not decided yet
  std::string reason;                            // nok: "missing" or "not at its place"
  double support_share = 0;                      // pooled, at the nominal placement
  int frames = 0;                                // inspected frames it was inspectable in
};
std::string LiveStateName(Decision decision);    // "ok", "nok", "undecided"

// What one frame changed.
struct FrameUpdate {
  TrackedFrame frame;
  bool inspected = false;
  std::vector<ElementLive> elements;  // the states after this frame, inspected parts in assembly order
  std::vector<Guidance> guidance;     // for each element not yet decided (with viewpoints)
  double seconds = 0;                 // tracking and inspection of this frame
};

struct HandheldResult {
  std::vector<TrackedFrame> frames;       // one per frame, in order
  std::vector<int> inspected_frames;      // the frames whose evidence was fused
  AssemblyInspectionResult inspection;    // its views are the inspected frames ("frame_0005", ...)
  std::vector<std::vector<int>> element_frames;  // per element of `inspection`: the frames it was inspectable in
  double tracking_seconds = 0;            // all frames
  double view_seconds = 0;                // the inspected frames' per-view stage
  double decision_seconds = 0;            // the final decisions
};

// The id of frame `index` as a view of the inspection.
std::string FrameViewId(int index);

class HandheldSession {
 public:
  // `viewpoints` for guidance (none: no guidance).
  HandheldSession(const Assembly& assembly, const Camera& camera, const Rigid3& first_cam_from_world,
                  const HandheldOptions& options, std::vector<GuideViewpoint> viewpoints = {});
  ~HandheldSession();
  FrameUpdate Feed(const cv::Mat& grey, int index);
  // The final decisions over the inspected frames.
  HandheldResult Finish(const std::string& name);
  const EdgeTracker& tracker() const { return tracker_; }
  const AssemblyInspector& inspector() const { return inspector_; }

 private:
  Eigen::Vector3d ViewingDirection(const Rigid3& cam_from_world) const;  // from the assembly's centre
  bool IsKeyFrame(const Eigen::Vector3d& direction) const;
  std::vector<ElementLive> LiveStates() const;  // from the evidence so far

  const Assembly& assembly_;
  Camera camera_;
  HandheldOptions options_;
  EdgeTracker tracker_;
  AssemblyInspector inspector_;
  Guide guide_;
  Eigen::Vector3d centre_in_world_;
  std::vector<Eigen::Vector3d> directions_;  // of the inspected frames
  std::vector<ElementLive> live_;            // LiveStates() after the last inspected frame
  int last_inspected_ = -1000000;
  HandheldResult result_;
  std::vector<ViewState> states_;
};

// Every frame of a sequence through a session. progress(frames done, frames in all or
// -1 when unknown) after each frame.
HandheldResult TrackAndInspect(const Sequence& sequence, const HandheldOptions& options,
                               const std::function<void(int, int)>& progress = {});

}  // namespace cadinspect
