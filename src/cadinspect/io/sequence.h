// Sequence folders (FORMATS.md, "Sequence folder"): one assembly in one state filmed by a
// moving camera, as image files or one video file, with only the first frame's believed
// pose; optionally reference poses per frame from another tracker (truth.json).
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/truth_json.h"

namespace cadinspect {

inline constexpr const char* kSequenceFormat = "cadinspect.sequence/1";
inline constexpr const char* kSequenceTruthFormat = "cadinspect.sequence_truth/1";

struct SequenceTruth {
  std::map<std::string, PartTruth> parts;
  std::string pose_source;               // how the reference poses were obtained
  std::map<int, Rigid3> cam_from_world;  // reference pose by frame index (not exact)
};

struct Sequence {
  std::filesystem::path root;
  std::string name;
  Assembly assembly;
  Camera camera;
  std::vector<std::string> frames;  // image files relative to root; empty for a video
  std::string video;                // relative to root; empty for image files
  double fps = 30;
  Rigid3 first_cam_from_world;      // believed pose of frame 0
  std::optional<SequenceTruth> truth;
};

struct SequenceReadOptions {
  bool read_truth = false;  // read truth.json when present (evaluation only)
  MeshReadOptions mesh;
};

// InputError naming the file and key for anything malformed: a missing file, a frame or
// video outside the folder or absent, both or neither of "frames" and "video", a first
// frame that cannot be read or whose size differs from the camera's, truth poses keyed
// by anything but a frame index, truth parts naming no part.
Sequence ReadSequence(const std::filesystem::path& folder, const SequenceReadOptions& options = {});

// The frames in order, as 8-bit grey images checked against the camera's size.
class FrameReader {
 public:
  explicit FrameReader(const Sequence& sequence);
  // The next frame and its index; false at the end. InputError for a frame that cannot
  // be read or has the wrong size.
  bool Next(cv::Mat* grey, int* index);
  // Frames in the sequence: the image files, or the video's frame count as its
  // container states it (-1 when unknown).
  int count() const { return count_; }

 private:
  const Sequence& sequence_;
  std::unique_ptr<cv::VideoCapture> video_;
  int next_ = 0;
  int count_ = -1;
};

}  // namespace cadinspect
