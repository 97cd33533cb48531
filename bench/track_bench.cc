// Hand-held mode per frame (issue 18: tracking plus inspection <= 33 ms a 1920x1080 frame
// on 2 cores). Times EdgeTracker::Track on every frame of the real cube sequence (640 x
// 480, when ../shared is there) and, on a simulated 1920 x 1080 sequence of the sample
// assembly with 10 elements (8 deg/s, tremor, motion blur), the tracking alone and
// TrackAndInspect (tracking and one frame in five inspected) per frame. Frames are
// decoded before timing. Usage: track_bench [--sequence DIR] [--frames N] [--threads N]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "cadinspect/inspect/handheld/handheld.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/sequence_sim.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/memory.h"
#include "cadinspect/util/parallel.h"

using namespace cadinspect;

namespace {

// Milliseconds a frame of tracking `frames` (decoded) from `first`.
double TrackMs(const Assembly& assembly, const Camera& camera, const Rigid3& first, const std::vector<cv::Mat>& frames,
               int* lost) {
  EdgeTracker tracker(assembly, camera, first);
  *lost = 0;
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < frames.size(); ++k)
    *lost += tracker.Track(frames[k], static_cast<int>(k)).state == TrackState::kLost;
  return 1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / frames.size();
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();
  std::string sequence_dir = "../shared/data/video-dev/cube_seq";
  int frames = 60, threads = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--sequence") && i + 1 < argc) sequence_dir = argv[++i];
    else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: track_bench [--sequence DIR] [--frames N] [--threads N]\n");
      return 2;
    }
  }
  ThreadLimit limit(threads);
  if (std::filesystem::exists(sequence_dir)) {
    const Sequence sequence = ReadSequence(sequence_dir);
    FrameReader reader(sequence);
    std::vector<cv::Mat> decoded;
    cv::Mat grey;
    int index = 0;
    while (reader.Next(&grey, &index)) decoded.push_back(grey.clone());
    int lost = 0;
    const double ms = TrackMs(sequence.assembly, sequence.camera, sequence.first_cam_from_world, decoded, &lost);
    std::printf("real %s: %zu frames %dx%d, tracking %.1f ms a frame, %d lost\n", sequence.name.c_str(), decoded.size(),
                sequence.camera.width(), sequence.camera.height(), ms, lost);
  } else {
    std::printf("real sequence: %s not found, skipped\n", sequence_dir.c_str());
  }
  SampleAssemblyOptions sample;
  sample.elements = 10;
  const Assembly nominal = MakeSampleAssembly(sample);
  const TrueScene scene = MakeTrueScene(nominal, {});
  const Camera camera = Camera::Pinhole(1920, 1080, 2400, 2400, 959.5, 539.5);
  HandheldPathOptions path;
  path.frames = frames;
  const SimulatedSequence simulated = SimulateSequence(nominal, scene, camera, path, {});
  int lost = 0;
  const double ms = TrackMs(nominal, camera, simulated.cam_from_world[0], simulated.frames, &lost);
  std::printf("simulated: %d frames 1920x1080, 10 elements, tracking %.1f ms a frame, %d lost\n", frames, ms, lost);
  // Tracking and inspection together, through a sequence folder's frames in memory.
  const std::filesystem::path folder = std::filesystem::temp_directory_path() / "cadinspect_track_bench";
  WriteSequenceFolder(folder, "bench", nominal, scene, simulated, path.fps, simulated.cam_from_world[0], true);
  const Sequence sequence = ReadSequence(folder);
  const auto start = std::chrono::steady_clock::now();
  const HandheldResult result = TrackAndInspect(sequence, {});
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("simulated: track and inspect %.1f ms a frame with PNG decoding (tracking %.1f, inspected frames' views "
              "%.1f, final decisions %.1f ms a frame; %zu frames inspected)\n",
              1000 * total / frames, 1000 * result.tracking_seconds / frames, 1000 * result.view_seconds / frames,
              1000 * result.decision_seconds / frames, result.inspected_frames.size());
  std::filesystem::remove_all(folder);
  return 0;
}
