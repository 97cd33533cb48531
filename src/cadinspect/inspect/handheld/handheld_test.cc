// The hand-held mode on the real cube sequence: every frame tracked, one in five
// inspected, and the cube and the cylinder (both present) decided ok from the fused
// frames; options checked.
#include "cadinspect/inspect/handheld/handheld.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "cadinspect/io/video_writer.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/sequence_sim.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

TEST(HandheldTest, TheRealCubeSequenceIsTrackedAndItsPresentPartsAreOk) {
  CADINSPECT_REQUIRE_SHARED("video-dev/cube_seq");
  SequenceReadOptions read;
  read.read_truth = true;
  const Sequence sequence = ReadSequence(testing::SharedData("video-dev/cube_seq"), read);
  HandheldOptions options;
  int progress_calls = 0;
  const HandheldResult result = TrackAndInspect(sequence, options, [&](int done, int total) {
    ++progress_calls;
    EXPECT_EQ(total, 100);
    EXPECT_EQ(done, progress_calls);
  });
  ASSERT_EQ(result.frames.size(), 100u);
  for (const TrackedFrame& frame : result.frames) EXPECT_EQ(frame.state, TrackState::kTracked) << frame.index;
  // Key frames: at least inspect_every frames and key_frame_deg of viewing direction apart.
  ASSERT_GE(result.inspected_frames.size(), 3u);
  EXPECT_EQ(result.inspected_frames.front(), 0);
  const Eigen::Vector3d centre = sequence.assembly.WorldBoundingBox().center();
  auto direction = [&](int index) {
    return (result.frames[static_cast<std::size_t>(index)].cam_from_world.Inverse().translation() - centre).normalized();
  };
  for (std::size_t a = 0; a < result.inspected_frames.size(); ++a) {
    if (a > 0) {
      EXPECT_GE(result.inspected_frames[a] - result.inspected_frames[a - 1], options.inspect_every);
    }
    for (std::size_t b = 0; b < a; ++b) {
      const double cos = direction(result.inspected_frames[a]).dot(direction(result.inspected_frames[b]));
      EXPECT_LE(cos, std::cos(options.key_frame_deg * std::numbers::pi / 180))
          << result.inspected_frames[a] << " and " << result.inspected_frames[b];
    }
  }
  ASSERT_EQ(result.inspection.elements.size(), 2u);
  ASSERT_EQ(result.element_frames.size(), 2u);
  for (std::size_t e = 0; e < result.inspection.elements.size(); ++e) {
    const ElementResult& element = result.inspection.elements[e];
    EXPECT_EQ(sequence.truth->parts.at(element.name).state, PartState::kPresent);
    EXPECT_EQ(element.decision, Decision::kOk) << element.name << ": " << element.reason << " " << element.explanation;
    EXPECT_EQ(element.views.size(), result.inspected_frames.size());
    EXPECT_EQ(result.element_frames[e], result.inspected_frames) << element.name << " is seen in every key frame";
  }
}

// The same real frames as an H.264 video (the codec of phones and tablets): written with
// the mode's own video writer into a sequence folder with "video" instead of "frames",
// then tracked and inspected as a video. OpenCV's writer compresses hard (about 240
// kbit/s here, where a phone records several Mbit/s): 8 x 8 block edges, and the cube's
// texture smeared. On it the tracker is never lost, 1.13 px from the reference in the
// median and 2.50 px at worst, within the 3 px that other real sequences are held to.
// The edges alone (no photometric term) reach 3.14 px there (frames 34-37, against 1.6
// px on the PNG frames; docs/HANDHELD.md).
TEST(HandheldTest, TheRealCubeSequenceAsAnH264VideoIsTrackedAsWell) {
  CADINSPECT_REQUIRE_SHARED("video-dev/cube_seq");
  const std::filesystem::path shared = testing::SharedData("video-dev/cube_seq");
  const Sequence frames = ReadSequence(shared);
  const testing::TempDir dir;
  const std::filesystem::path root = dir.path() / "cube_video";
  std::filesystem::create_directories(root);
  std::filesystem::copy(shared / "assembly.json", root / "assembly.json");
  std::filesystem::copy(shared / "meshes", root / "meshes", std::filesystem::copy_options::recursive);
  std::filesystem::copy(shared / "truth.json", root / "truth.json");
  VideoFileWriter writer(root / "video", frames.fps, cv::Size(frames.camera.width(), frames.camera.height()));
  ASSERT_EQ(writer.codec(), "h264") << "this OpenCV cannot encode H.264 (libavcodec with libx264)";
  FrameReader reader(frames);
  cv::Mat grey, colour;
  int index = 0;
  while (reader.Next(&grey, &index)) {
    cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
    writer.Write(colour);
  }
  EXPECT_EQ(writer.Commit().filename(), "video.mp4");
  Json json = Json::parse(ReadFileToString(shared / "sequence.json"));
  json.erase("frames");
  json["video"] = "video.mp4";
  WriteJsonFile(root / "sequence.json", json);

  SequenceReadOptions read;
  read.read_truth = true;
  const Sequence video = ReadSequence(root, read);
  ASSERT_FALSE(video.video.empty());
  const HandheldResult result = TrackAndInspect(video, {});
  ASSERT_EQ(result.frames.size(), 100u) << "every frame decoded";
  std::vector<double> errors;
  for (const TrackedFrame& frame : result.frames) {
    EXPECT_EQ(frame.state, TrackState::kTracked) << frame.index;
    errors.push_back(ReprojectionErrorPx(video.assembly, video.camera, frame.cam_from_world,
                                         video.truth->cam_from_world.at(frame.index)));
  }
  std::sort(errors.begin(), errors.end());
  RecordProperty("median_px", std::to_string(errors[errors.size() / 2]));
  RecordProperty("max_px", std::to_string(errors.back()));
  EXPECT_LE(errors[errors.size() / 2], 1.5);
  EXPECT_LE(errors.back(), 3.0);  // issue 18's bar for other real sequences (2.5 px with the photometric term, 3.14 px without)
  for (const ElementResult& element : result.inspection.elements)
    EXPECT_EQ(element.decision, Decision::kOk) << element.name << ": " << element.reason << " " << element.explanation;
}

TEST(HandheldTest, BadOptionsNameTheirField) {
  HandheldOptions options;
  options.inspect_every = 0;
  try {
    options.Check();
    FAIL() << "inspect_every 0 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("inspect_every"), std::string::npos);
  }
  options.inspect_every = 1;
  options.min_quality = 1.5;
  EXPECT_THROW(options.Check(), InputError);
}

// A simulated hand-held sequence around the sample assembly (640 x 480, tremor and
// motion blur), with one element missing and one moved 6 mm: the tracked poses stay
// within 1 px RMS of the exact ones, the defects are found, the conform elements are not
// nok.
TEST(HandheldTest, ASimulatedSequenceIsTrackedWithinAPixelAndItsDefectsFound) {
  SampleAssemblyOptions sample;
  sample.elements = 5;
  const Assembly nominal = MakeSampleAssembly(sample);
  const std::vector<int> elements = nominal.InspectedPartIndices();
  const std::string missing = nominal.parts[static_cast<std::size_t>(elements[1])].name;
  const std::string moved = nominal.parts[static_cast<std::size_t>(elements[3])].name;
  PartDefect gone;
  gone.part = missing;
  gone.state = PartState::kMissing;
  PartDefect shifted;
  shifted.part = moved;
  shifted.state = PartState::kMisplaced;
  shifted.part_from_moved = Rigid3::Translation({6, 0, 0});
  const TrueScene scene = MakeTrueScene(nominal, {gone, shifted});
  const Camera camera = Camera::Pinhole(640, 480, 800, 800, 319.5, 239.5);
  HandheldPathOptions path;
  path.frames = 300;
  const SimulatedSequence simulated = SimulateSequence(nominal, scene, camera, path, {});
  const testing::TempDir dir;
  // The first believed pose a pixel and a half off, as an operator's alignment leaves it.
  const Rigid3 believed = PerturbToReprojectionError(nominal, camera, simulated.cam_from_world[0], 1.5, 7);
  WriteSequenceFolder(dir.path() / "seq", "handheld", nominal, scene, simulated, path.fps, believed, false);
  SequenceReadOptions read;
  read.read_truth = true;
  const Sequence sequence = ReadSequence(dir.path() / "seq", read);
  // Frame by frame through a session, with the planner's candidates for guidance.
  const Raycaster raycaster(sequence.assembly);
  HandheldSession session(sequence.assembly, sequence.camera, sequence.first_cam_from_world, {},
                          CandidateViewpoints(sequence.assembly, raycaster, sequence.camera));
  FrameReader reader(sequence);
  cv::Mat grey;
  int index = 0;
  std::map<std::string, Decision> first_live;  // each element's first decided live state
  int guided_frames = 0;
  while (reader.Next(&grey, &index)) {
    const FrameUpdate update = session.Feed(grey, index);
    std::set<int> undecided;
    for (const ElementLive& e : update.elements) {
      if (e.decision == Decision::kUninspectable) undecided.insert(e.part);
      else first_live.emplace(e.name, e.decision);
    }
    // Guidance for exactly the undecided elements (each has accessible candidates).
    std::set<int> guided;
    for (const Guidance& g : update.guidance) guided.insert(g.element);
    EXPECT_EQ(guided, undecided) << "frame " << index;
    guided_frames += !update.guidance.empty();
  }
  const HandheldResult result = session.Finish(sequence.name);
  ASSERT_EQ(result.frames.size(), static_cast<std::size_t>(path.frames));
  // Live: the missing element is called nok before the end, no conform element is.
  EXPECT_EQ(first_live.count(missing), 1u);
  if (first_live.count(missing)) {
    EXPECT_EQ(first_live.at(missing), Decision::kNok);
  }
  for (const auto& [name, decision] : first_live)
    if (sequence.truth->parts.at(name).state == PartState::kPresent) {
      EXPECT_EQ(decision, Decision::kOk) << name;
    }
  EXPECT_GT(guided_frames, 0);
  double worst = 0;
  int lost = 0;
  for (const TrackedFrame& frame : result.frames) {
    lost += frame.state == TrackState::kLost;
    const double error = ReprojectionErrorPx(nominal, camera, frame.cam_from_world, sequence.truth->cam_from_world.at(frame.index));
    worst = std::max(worst, error);
  }
  RecordProperty("max_px", std::to_string(worst));
  EXPECT_EQ(lost, 0);
  EXPECT_LE(worst, 1.0);
  for (const ElementResult& element : result.inspection.elements) {
    const PartState truth = sequence.truth->parts.at(element.name).state;
    if (truth == PartState::kPresent)
      EXPECT_NE(element.decision, Decision::kNok) << element.name << ": " << element.reason << " " << element.explanation;
    else
      EXPECT_EQ(element.decision, Decision::kNok) << element.name << " is " << ToString(truth) << ": " << element.explanation;
  }
}

// A jerk (one frame blurred by 16 times the motion) and a hand over the lens for five
// frames: the tracker calls the frames under the hand lost (rather than locking onto
// the hand's edges), finds the view again from the last good pose, and is back within
// a pixel of the exact poses.
TEST(HandheldTest, AJerkAndAShortOcclusionAreSurvived) {
  SampleAssemblyOptions sample;
  sample.elements = 5;
  const Assembly nominal = MakeSampleAssembly(sample);
  const TrueScene scene = MakeTrueScene(nominal, {});
  const Camera camera = Camera::Pinhole(640, 480, 800, 800, 319.5, 239.5);
  HandheldPathOptions path;
  path.frames = 100;
  path.jerk_frames = {30};
  path.occluded = {{60, 64}};
  const SimulatedSequence simulated = SimulateSequence(nominal, scene, camera, path, {});
  EdgeTracker tracker(nominal, camera, simulated.cam_from_world[0]);
  std::vector<TrackedFrame> frames;
  for (int k = 0; k < path.frames; ++k) frames.push_back(tracker.Track(simulated.frames[static_cast<std::size_t>(k)], k));
  auto error = [&](int k) {
    return ReprojectionErrorPx(nominal, camera, frames[static_cast<std::size_t>(k)].cam_from_world,
                               simulated.cam_from_world[static_cast<std::size_t>(k)]);
  };
  int lost_under_hand = 0;
  for (int k = 60; k <= 64; ++k) lost_under_hand += frames[static_cast<std::size_t>(k)].state == TrackState::kLost;
  EXPECT_GE(lost_under_hand, 3) << "a hand over most of the view is not tracked through";
  for (int k = 0; k < path.frames; ++k) {
    if (k >= 60 && k <= 64) continue;
    EXPECT_EQ(frames[static_cast<std::size_t>(k)].state, TrackState::kTracked) << "frame " << k;
  }
  // The jerk's frame itself may be off (about 4 px); the next ones are within 1.5 px.
  // (The constant velocity carries the jerk's error on as a slow swing of about 1.2 px
  // that dies out over some 20 frames: 1.25 px at frames 44-47 with the points'
  // prediction, under 1.0 without it.)
  for (int k = 31; k < 60; ++k) EXPECT_LE(error(k), 1.5) << "after the jerk, frame " << k;
  for (int k = 50; k < 60; ++k) EXPECT_LE(error(k), 1.0) << "after the jerk, frame " << k;
  // Recovered within ten frames of the hand leaving.
  for (int k = 75; k < path.frames; ++k) EXPECT_LE(error(k), 1.0) << "after the occlusion, frame " << k;
}

}  // namespace
}  // namespace cadinspect
