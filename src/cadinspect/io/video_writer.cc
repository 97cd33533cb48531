#include "cadinspect/io/video_writer.h"

#include <unistd.h>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

VideoFileWriter::VideoFileWriter(const std::filesystem::path& stem, double fps, cv::Size size) : size_(size) {
  struct Choice {
    const char* fourcc;
    const char* extension;
    const char* codec;
  };
  const Choice choices[] = {{"avc1", ".mp4", "h264"}, {"VP90", ".webm", "vp9"}, {"MJPG", ".avi", "mjpeg"}};
  for (const Choice& c : choices) {
    path_ = stem;
    path_ += c.extension;
    // The temporary keeps the extension: FFmpeg picks the container from it.
    temporary_ = stem.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-" + stem.filename().string() + c.extension);
    const int fourcc = cv::VideoWriter::fourcc(c.fourcc[0], c.fourcc[1], c.fourcc[2], c.fourcc[3]);
    if (writer_.open(temporary_.string(), cv::CAP_FFMPEG, fourcc, fps, size, true) && writer_.isOpened()) {
      codec_ = c.codec;
      return;
    }
    std::error_code ignored;
    std::filesystem::remove(temporary_, ignored);
  }
  throw RuntimeError(stem.string() + ".mp4: no video codec could be opened (H.264, VP9 and Motion JPEG tried)");
}

VideoFileWriter::~VideoFileWriter() {
  if (committed_) return;
  writer_.release();
  std::error_code ignored;
  std::filesystem::remove(temporary_, ignored);
}

void VideoFileWriter::Write(const cv::Mat& bgr) {
  CADINSPECT_CHECK(!committed_ && bgr.type() == CV_8UC3 && bgr.size() == size_) << "a BGR frame of the video's size";
  writer_.write(bgr);
  ++frames_;
}

std::filesystem::path VideoFileWriter::Commit() {
  CADINSPECT_CHECK(!committed_) << "committed once";
  writer_.release();
  std::error_code error;
  std::filesystem::rename(temporary_, path_, error);
  if (error) throw RuntimeError(path_.string() + ": could not write the video (" + error.message() + ")");
  committed_ = true;
  return path_;
}

}  // namespace cadinspect
