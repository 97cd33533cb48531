// track_bench's peer: ViSP's model-based edge tracker (vpMbEdgeTracker) on decoded
// frames. Its own translation unit, built as C++17 (bench/CMakeLists.txt): ViSP 3.5's
// headers do not compile as C++20, and this interface needs nothing of cadinspect's.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <string>
#include <vector>

namespace cadinspect::bench {

using RowMajor4 = std::array<double, 16>;  // a 4 x 4 rigid transform, row-major

struct VispPeerInput {
  std::string cao_model;                         // ViSP's .cao text, in metres
  double fx = 0, fy = 0, cx = 0, cy = 0;         // pinhole intrinsics (px), no distortion
  RowMajor4 first_cam_from_object{};             // frame 0's pose, translation in metres
  const std::vector<cv::Mat>* frames = nullptr;  // 8-bit grey, decoded
};

struct VispPeerRun {
  double ms = 0;         // wall time a frame, of track() alone
  double cpu_share = 0;  // process CPU time over wall time, over the tracking loop
  int lost = 0;          // frames where track() threw (too few moving edges)
  std::vector<RowMajor4> cam_from_object;  // a frame, translation in metres
};

// loadModel, initFromPose on frame 0, then track() on every frame, frame 0 included. The
// frames are converted to vpImage before timing; after a throw the tracker goes on from
// its last pose.
VispPeerRun RunVispPeer(const VispPeerInput& input);

std::string VispPeerVersion();   // "3.5"
std::string VispPeerSettings();  // the moving-edge and visibility settings, in words

}  // namespace cadinspect::bench
