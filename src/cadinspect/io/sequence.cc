#include "cadinspect/io/sequence.h"

#include <opencv2/imgproc.hpp>

#include <cstdlib>

#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

namespace fs = std::filesystem;

namespace {

// FFmpeg first (it reads MP4 and AVI quietly), then whatever else OpenCV has.
std::unique_ptr<cv::VideoCapture> OpenVideo(const fs::path& path) {
  auto capture = std::make_unique<cv::VideoCapture>(path.string(), cv::CAP_FFMPEG);
  if (!capture->isOpened()) capture = std::make_unique<cv::VideoCapture>(path.string(), cv::CAP_ANY);
  return capture;
}

SequenceTruth ParseSequenceTruth(const JsonNode& root, const Sequence& sequence) {
  root.ExpectFormat(kSequenceTruthFormat);
  SequenceTruth truth;
  truth.parts = ParseTruthParts(root["parts"]);
  for (const auto& [name, part] : truth.parts)
    if (sequence.assembly.FindPart(name) < 0) root["parts"][name].Fail("expected a part of assembly.json: none is named so");
  truth.pose_source = root.GetString("pose_source", "");
  if (const auto poses = root.Find("cam_from_world")) {
    if (!poses->IsObject()) poses->Fail("expected an object of poses by frame index");
    for (const std::string& key : poses->Keys()) {
      char* end = nullptr;
      const long index = std::strtol(key.c_str(), &end, 10);
      if (key.empty() || *end != '\0' || index < 0 || (!sequence.frames.empty() && index >= static_cast<long>(sequence.frames.size())))
        (*poses)[key].Fail("expected a frame index of sequence.json (0.." +
                           (sequence.frames.empty() ? std::string("the video's last") : std::to_string(sequence.frames.size() - 1)) +
                           ") as the key");
      truth.cam_from_world[static_cast<int>(index)] = ParsePose((*poses)[key]);
    }
  }
  return truth;
}

}  // namespace

Sequence ReadSequence(const fs::path& folder, const SequenceReadOptions& options) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw InputError(folder.string(), "", "expected a sequence folder");
  Sequence sequence;
  sequence.root = folder;
  const fs::path assembly_file = folder / "assembly.json";
  const fs::path sequence_file = folder / "sequence.json";
  if (!fs::exists(assembly_file))
    throw InputError(assembly_file.string(), "", "missing: a sequence folder needs assembly.json");
  if (!fs::exists(sequence_file))
    throw InputError(sequence_file.string(), "", "missing: a sequence folder needs sequence.json");
  sequence.assembly = ReadAssemblyJson(assembly_file, options.mesh);
  const JsonNode root = JsonNode::Load(sequence_file);
  root.ExpectFormat(kSequenceFormat);
  sequence.name = root.GetString("name", folder.filename().string());
  sequence.camera = ParseCamera(root["camera"]);
  sequence.fps = root.GetDouble("fps", 30);
  if (!(sequence.fps > 0 && sequence.fps < 10000)) root["fps"].Fail("expected frames per second, > 0");
  sequence.first_cam_from_world = ParsePose(root["first_cam_from_world"]);
  const bool has_frames = root.Has("frames"), has_video = root.Has("video");
  if (has_frames == has_video) root.Fail("expected an object with either \"frames\" (image files) or \"video\" (one file), not " +
                                         std::string(has_frames ? "both" : "neither"));
  if (has_frames) {
    const JsonNode frames = root["frames"];
    if (!frames.IsArray() || frames.Size() == 0) frames.Fail("expected a non-empty array of image files");
    for (std::size_t i = 0; i < frames.Size(); ++i) {
      const JsonNode node = frames.At(i);
      const std::string relative = node.AsString();
      const fs::path path = ResolveInside(folder, relative, sequence_file.string(), node.key());
      if (!fs::exists(path)) node.Fail("expected an image file: " + path.string() + " not found");
      sequence.frames.push_back(relative);
    }
    ReadGreyImage(folder / sequence.frames.front(), sequence.camera.width(), sequence.camera.height(),
                  sequence_file.string(), frames.At(0).key());
  } else {
    const JsonNode node = root["video"];
    sequence.video = node.AsString();
    const fs::path path = ResolveInside(folder, sequence.video, sequence_file.string(), node.key());
    if (!fs::exists(path)) node.Fail("expected a video file: " + path.string() + " not found");
    if (!OpenVideo(path)->isOpened()) node.Fail("expected a video OpenCV can read (MP4, AVI): " + path.string() + " does not open");
  }
  const fs::path truth_file = folder / "truth.json";
  if (options.read_truth && fs::exists(truth_file)) sequence.truth = ParseSequenceTruth(JsonNode::Load(truth_file), sequence);
  return sequence;
}

FrameReader::FrameReader(const Sequence& sequence) : sequence_(sequence) {
  if (!sequence.frames.empty()) {
    count_ = static_cast<int>(sequence.frames.size());
    return;
  }
  const fs::path path = sequence.root / sequence.video;
  video_ = OpenVideo(path);
  if (!video_->isOpened()) throw InputError((sequence.root / "sequence.json").string(), "video", "expected a video OpenCV can read: " + path.string() + " does not open");
  const double frames = video_->get(cv::CAP_PROP_FRAME_COUNT);
  count_ = frames > 0 ? static_cast<int>(frames) : -1;
}

bool FrameReader::Next(cv::Mat* grey, int* index) {
  const std::string json = (sequence_.root / "sequence.json").string();
  const int width = sequence_.camera.width(), height = sequence_.camera.height();
  if (!video_) {
    if (next_ >= count_) return false;
    *grey = ReadGreyImage(sequence_.root / sequence_.frames[static_cast<std::size_t>(next_)], width, height, json,
                          "frames[" + std::to_string(next_) + "]");
    *index = next_++;
    return true;
  }
  cv::Mat frame;
  if (!video_->read(frame) || frame.empty()) return false;
  if (frame.cols != width || frame.rows != height)
    throw InputError(json, "video", "expected frames of the camera's size " + std::to_string(width) + "x" + std::to_string(height) +
                                        ", frame " + std::to_string(next_) + " is " + std::to_string(frame.cols) + "x" +
                                        std::to_string(frame.rows));
  if (frame.channels() == 3)
    cv::cvtColor(frame, *grey, cv::COLOR_BGR2GRAY);
  else if (frame.channels() == 4)
    cv::cvtColor(frame, *grey, cv::COLOR_BGRA2GRAY);
  else
    *grey = frame;
  if (grey->depth() != CV_8U) grey->convertTo(*grey, CV_8U);
  *index = next_++;
  return true;
}

}  // namespace cadinspect
