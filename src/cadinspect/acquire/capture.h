// Capturing a dataset folder (FORMATS.md) from a camera (issue 22, `cadinspect capture`):
// one view per planned viewpoint or per count, each with the pose the robot reports for
// it, and with bracketing several exposures per view (paper 000 §6.1: ids "v03_e2"), so
// that `inspect` can choose per element the exposure that shows it best. Written
// atomically at the end: a camera that fails mid-way leaves no folder behind.
#pragma once

#include <filesystem>
#include <functional>
#include <istream>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/acquire/frame_source.h"
#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

// Believed camera poses, one JSON line per capture (a robot's pose stream on stdin, or a
// file): an array of 16 numbers (cam_from_world, row-major) or {"cam_from_world": [...]}.
// Blank lines are skipped. InputError("<name>:<line>", ...) for a malformed line, and
// when the stream ends before the capture that needs it.
class PoseStream {
 public:
  PoseStream(std::istream& in, std::string name);
  Rigid3 Next();

 private:
  std::istream& in_;
  std::string name_;
  int line_ = 0;
};

struct CaptureOptions {
  std::vector<double> bracket_us;  // exposures taken at every view (microseconds); empty: one, as set
  int settle_frames = 2;           // frames dropped after each exposure change (bracketing)
  bool overwrite = false;          // replace an existing non-empty output folder
  void Check() const;              // InputError("<options>", field, ...)
};

struct CaptureResult {
  int views = 0;        // views written (views x exposures with bracketing)
  int lost_frames = 0;  // incomplete frames the camera sent and that were skipped
  double seconds = 0;
};

// Takes `view_ids.size()` captures from `source` (the camera's frames of `camera`'s
// size; InputError("<intrinsics>", "width", ...) otherwise), the believed pose of capture
// i from pose_of(i), and writes the dataset folder `out`. set_exposure changes the
// camera's exposure (needed with bracketing); the settle_frames after each change are
// dropped here. progress(done, total) after each capture.
CaptureResult CaptureDataset(FrameSource& source, const std::function<void(double)>& set_exposure,
                             const Assembly& assembly, const Camera& camera, const std::string& intrinsics_file,
                             const std::vector<std::string>& view_ids, const std::function<Rigid3(int)>& pose_of,
                             const std::filesystem::path& out, const CaptureOptions& options,
                             const std::function<void(int, int)>& progress = {});

}  // namespace cadinspect
