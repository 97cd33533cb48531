// The overlay video's writer: what it writes reads back (frame count, size, roughly the
// same pixels), nothing is left behind by a writer that is not committed, and a folder
// that does not exist is a runtime error naming the file.
#include "cadinspect/io/video_writer.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

cv::Mat Frame(int k) {
  cv::Mat frame(120, 160, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::rectangle(frame, cv::Rect(10 + 4 * k, 30, 40, 40), cv::Scalar(220, 220, 220), cv::FILLED);
  return frame;
}

TEST(VideoFileWriterTest, WhatIsWrittenReadsBack) {
  const testing::TempDir dir;
  VideoFileWriter writer(dir.path() / "overlay", 25, cv::Size(160, 120));
  for (int k = 0; k < 12; ++k) writer.Write(Frame(k));
  EXPECT_FALSE(std::filesystem::exists(writer.path())) << "nothing in place before the commit";
  const std::filesystem::path path = writer.Commit();
  EXPECT_EQ(path, writer.path());
  EXPECT_EQ(path.stem(), "overlay");
  ASSERT_TRUE(std::filesystem::exists(path));
  cv::VideoCapture capture(path.string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(capture.isOpened()) << path;
  int frames = 0;
  cv::Mat read;
  double worst = 0;
  while (capture.read(read)) {
    ASSERT_EQ(read.size(), cv::Size(160, 120));
    cv::Mat difference;
    cv::absdiff(read, Frame(frames), difference);
    worst = std::max(worst, cv::mean(difference)[0]);
    ++frames;
  }
  EXPECT_EQ(frames, 12);
  EXPECT_LT(worst, 8.0) << "a lossy codec, but the same pictures";
  // Only the video is left in the folder: the temporary was renamed.
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) files += entry.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(VideoFileWriterTest, AnUncommittedWriterLeavesNothing) {
  const testing::TempDir dir;
  {
    VideoFileWriter writer(dir.path() / "overlay", 25, cv::Size(160, 120));
    writer.Write(Frame(0));
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(VideoFileWriterTest, AMissingFolderIsARuntimeErrorNamingTheFile) {
  const testing::TempDir dir;
  try {
    VideoFileWriter writer(dir.path() / "no_such_folder" / "overlay", 25, cv::Size(160, 120));
    FAIL() << "opened a video in a folder that does not exist";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find("overlay"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cadinspect
