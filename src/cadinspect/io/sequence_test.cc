// Sequence folders (FORMATS.md, "Sequence folder"): the shipped real sequence, image
// files and a video written here, and bad folders named by file and key.
#include "cadinspect/io/sequence.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <fstream>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

namespace fs = std::filesystem;

TEST(SequenceTest, ReadsTheRealCubeSequenceAndItsReferencePoses) {
  CADINSPECT_REQUIRE_SHARED("video-dev/cube_seq");
  SequenceReadOptions options;
  options.read_truth = true;
  const Sequence sequence = ReadSequence(testing::SharedData("video-dev/cube_seq"), options);
  EXPECT_EQ(sequence.camera.width(), 640);
  EXPECT_EQ(sequence.camera.height(), 480);
  ASSERT_EQ(sequence.frames.size(), 100u);
  ASSERT_TRUE(sequence.truth.has_value());
  EXPECT_EQ(sequence.truth->cam_from_world.size(), 100u);
  EXPECT_EQ(sequence.assembly.InspectedPartIndices().size(), 2u);
  // The first believed pose is the reference's first pose, within a few millimetres.
  const Rigid3& reference = sequence.truth->cam_from_world.at(0);
  EXPECT_LT((sequence.first_cam_from_world.translation() - reference.translation()).norm(), 20.0);
  FrameReader reader(sequence);
  EXPECT_EQ(reader.count(), 100);
  cv::Mat grey;
  int index = -1, frames = 0;
  while (reader.Next(&grey, &index)) {
    EXPECT_EQ(index, frames++);
    EXPECT_EQ(grey.type(), CV_8UC1);
    EXPECT_EQ(grey.cols, 640);
  }
  EXPECT_EQ(frames, 100);
}

// A one-box sequence folder with `count` frames (a bright square moving right), as
// image files or as an MJPEG AVI.
struct SmallSequence {
  explicit SmallSequence(const fs::path& root, bool video, int count = 5) : root(root) {
    Assembly assembly;
    Part box;
    box.name = "box";
    box.mesh = std::make_shared<const Mesh>(MakeCenteredBox({20, 20, 20}));
    box.inspect = true;
    assembly.AddPart(box);
    WriteAssemblyFolder(assembly, root);
    camera = Camera::Pinhole(160, 120, 200, 200, 79.5, 59.5);
    json = {{"format", kSequenceFormat}, {"name", "small"}, {"camera", CameraToJson(camera)}, {"fps", 25},
            {"first_cam_from_world", PoseToJson(Rigid3::LookAt({0, 0, 200}, {0, 0, 0}, {0, 1, 0}))}};
    std::vector<cv::Mat> frames;
    for (int i = 0; i < count; ++i) {
      cv::Mat frame(120, 160, CV_8UC1, cv::Scalar(40));
      cv::rectangle(frame, cv::Rect(40 + 4 * i, 40, 40, 40), cv::Scalar(200), cv::FILLED);
      frames.push_back(frame);
    }
    if (video) {
      cv::VideoWriter writer((root / "video.avi").string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                             cv::Size(160, 120), true);
      EXPECT_TRUE(writer.isOpened());
      for (const cv::Mat& f : frames) {
        cv::Mat bgr;
        cv::cvtColor(f, bgr, cv::COLOR_GRAY2BGR);
        writer.write(bgr);
      }
      json["video"] = "video.avi";
    } else {
      fs::create_directories(root / "frames");
      Json list = Json::array();
      for (int i = 0; i < count; ++i) {
        const std::string name = "frames/" + std::to_string(i) + ".png";
        WriteImage(root / name, frames[static_cast<std::size_t>(i)]);
        list.push_back(name);
      }
      json["frames"] = list;
    }
    Write();
  }
  void Write() const { WriteJsonFile(root / "sequence.json", json); }
  fs::path root;
  Camera camera;
  Json json;
};

TEST(SequenceTest, ReadsImageFilesAndAVideoFrameByFrame) {
  for (bool video : {false, true}) {
    const testing::TempDir dir;
    const SmallSequence small(dir.path(), video);
    const Sequence sequence = ReadSequence(dir.path());
    EXPECT_EQ(sequence.name, "small");
    EXPECT_DOUBLE_EQ(sequence.fps, 25);
    EXPECT_EQ(sequence.video.empty(), !video);
    FrameReader reader(sequence);
    cv::Mat grey;
    int index = -1, frames = 0;
    while (reader.Next(&grey, &index)) {
      ASSERT_EQ(grey.type(), CV_8UC1);
      // The square's left edge moves 4 px a frame (MJPEG keeps it within a pixel).
      int left = 0;
      while (left < grey.cols && grey.at<std::uint8_t>(60, left) < 120) ++left;
      EXPECT_NEAR(left, 40 + 4 * index, 1) << (video ? "video" : "images") << " frame " << index;
      ++frames;
    }
    EXPECT_EQ(frames, 5) << (video ? "video" : "images");
  }
}

// The InputError's text for a sequence folder made bad by `spoil`.
template <typename Spoil>
std::string ErrorOf(bool video, Spoil spoil, bool read_truth = false) {
  const testing::TempDir dir;
  SmallSequence small(dir.path(), video);
  spoil(small);
  SequenceReadOptions options;
  options.read_truth = read_truth;
  try {
    ReadSequence(dir.path(), options);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SequenceTest, BadFoldersNameTheFileAndKey) {
  EXPECT_NE(ErrorOf(false, [](SmallSequence& s) { s.json["video"] = "video.avi"; s.Write(); }).find("not both"),
            std::string::npos);
  EXPECT_NE(ErrorOf(false, [](SmallSequence& s) { s.json.erase("frames"); s.Write(); }).find("not neither"),
            std::string::npos);
  const std::string missing = ErrorOf(false, [](SmallSequence& s) { fs::remove(s.root / "frames/3.png"); });
  EXPECT_NE(missing.find("sequence.json"), std::string::npos) << missing;
  EXPECT_NE(missing.find("frames[3]"), std::string::npos) << missing;
  const std::string outside = ErrorOf(false, [](SmallSequence& s) { s.json["frames"][1] = "../x.png"; s.Write(); });
  EXPECT_NE(outside.find("frames[1]"), std::string::npos) << outside;
  const std::string size = ErrorOf(false, [](SmallSequence& s) {
    WriteImage(s.root / "frames/0.png", cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)));
  });
  EXPECT_NE(size.find("frames[0]"), std::string::npos) << size;
  const std::string pose = ErrorOf(true, [](SmallSequence& s) { s.json["first_cam_from_world"] = {1, 2, 3}; s.Write(); });
  EXPECT_NE(pose.find("first_cam_from_world"), std::string::npos) << pose;
  const std::string video = ErrorOf(true, [](SmallSequence& s) {
    std::ofstream(s.root / "video.avi", std::ios::trunc) << "not a video";
  });
  EXPECT_NE(video.find("video"), std::string::npos) << video;
  const std::string truth = ErrorOf(
      false,
      [](SmallSequence& s) {
        WriteJsonFile(s.root / "truth.json",
                      {{"format", kSequenceTruthFormat},
                       {"parts", {{"box", {{"state", "present"}}}}},
                       {"cam_from_world", {{"7", PoseToJson(Rigid3())}}}});
      },
      true);
  EXPECT_NE(truth.find("truth.json"), std::string::npos) << truth;
  EXPECT_NE(truth.find("cam_from_world.7"), std::string::npos) << truth;
}

}  // namespace
}  // namespace cadinspect
