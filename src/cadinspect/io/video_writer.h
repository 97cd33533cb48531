// Writing a video (issue 18: the hand-held mode's overlay.mp4) with OpenCV's FFmpeg
// backend: H.264 in MP4 (plays in browsers), else VP9 in WebM, else Motion JPEG in AVI,
// whichever this OpenCV build can encode. Frames go to a temporary file beside the
// target, renamed into place by Commit(); a writer destroyed without Commit() removes it,
// so a failed run leaves no half-written video.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <filesystem>
#include <string>

namespace cadinspect {

class VideoFileWriter {
 public:
  // `stem`: the target without its extension (e.g. DIR/overlay); the extension follows
  // the codec chosen. RuntimeError naming the file when no codec can be opened.
  VideoFileWriter(const std::filesystem::path& stem, double fps, cv::Size size);
  ~VideoFileWriter();
  VideoFileWriter(const VideoFileWriter&) = delete;
  VideoFileWriter& operator=(const VideoFileWriter&) = delete;

  void Write(const cv::Mat& bgr);  // 8-bit, 3 channels, the size given
  // Closes the file and renames it into place; returns the final path.
  std::filesystem::path Commit();

  const std::string& codec() const { return codec_; }  // "h264", "vp9" or "mjpeg"
  const std::filesystem::path& path() const { return path_; }
  int frames() const { return frames_; }

 private:
  cv::VideoWriter writer_;
  std::filesystem::path path_, temporary_;
  std::string codec_;
  cv::Size size_;
  int frames_ = 0;
  bool committed_ = false;
};

}  // namespace cadinspect
