// What the hand-held mode shows (issue 18): each frame drawn with the CAD's outline at
// its tracked pose in its element's live colour (ok green, nok red, undecided grey; the
// context's parts thin blue), the tracking state and quality, and an arrow towards the
// next viewpoint; and report.html: the elements with their final decisions and the
// frames that decided them, a plot of tracking quality over the frames, the inspected
// key frames with their evidence drawn (report/overlay.h), and the overlay video.
#pragma once

#include <opencv2/core.hpp>

#include <filesystem>
#include <string>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/inspect/handheld/handheld.h"

namespace cadinspect {

// A colour copy of `grey` with the frame's overlay: `outline` (EdgeTracker::outline() of
// this frame) in each part's colour by `elements`' states, the state and quality, and the
// first of `guidance` as an arrow with its distance and turn. `stride`: the outline holds
// one edgelet in this many (EdgeTracker::outline_stride()), drawn as strokes that long.
cv::Mat DrawHandheldFrame(const cv::Mat& grey, const Assembly& assembly, const std::vector<OutlinePoint>& outline,
                          const FrameUpdate& update, int stride = 1);

// One inspected frame for the report: its image with the evidence drawn.
struct HandheldKeyFrame {
  int index = 0;
  cv::Mat drawn;  // BGR
};

struct HandheldReportInput {
  std::string sequence;                 // its name
  std::string timestamp;                // shown in the title; empty: none
  const HandheldResult* result = nullptr;
  std::vector<HandheldKeyFrame> key_frames;
  std::string video;                    // the overlay video's file name, relative to the report; empty: none
  int max_image_width_px = 640;         // key frames wider than this are downscaled
};

// The whole page, self-contained except the video, which it links (a sibling file).
std::string HandheldReportHtml(const HandheldReportInput& input);
// Writes it atomically. RuntimeError naming the file on failure.
void WriteHandheldReport(const std::filesystem::path& path, const HandheldReportInput& input);

}  // namespace cadinspect
