// track_bench's peer through ViSP's public API (bench/track_bench_visp.h).
#include "track_bench_visp.h"

#include <visp3/core/vpCameraParameters.h>
#include <visp3/core/vpConfig.h>
#include <visp3/core/vpException.h>
#include <visp3/core/vpHomogeneousMatrix.h>
#include <visp3/core/vpImage.h>
#include <visp3/mbt/vpMbEdgeTracker.h>
#include <visp3/me/vpMe.h>

#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace cadinspect::bench {
namespace {

// The moving-edge settings of ViSP's tutorials (its cube example's cube.xml).
constexpr unsigned kMaskSize = 5, kMaskNumber = 180, kRange = 8;
constexpr double kThreshold = 10000, kMu1 = 0.5, kMu2 = 0.5, kSampleStep = 4;

vpHomogeneousMatrix ToVisp(const RowMajor4& m) {
  vpHomogeneousMatrix h;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) h[i][j] = m[4 * i + j];
  return h;
}

RowMajor4 FromVisp(const vpHomogeneousMatrix& h) {
  RowMajor4 m{};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m[4 * i + j] = h[i][j];
  return m;
}

}  // namespace

std::string VispPeerVersion() {
  return std::to_string(VISP_VERSION_MAJOR) + "." + std::to_string(VISP_VERSION_MINOR);
}

std::string VispPeerSettings() {
  return "vpMe mask size 5, 180 masks, range 8, threshold 10000, mu 0.5/0.5, sample step 4; "
         "one scale, ViSP's default visibility (no Ogre, no scan-line test, faces at up to 89 "
         "deg)";
}

VispPeerRun RunVispPeer(const VispPeerInput& input) {
  const std::vector<cv::Mat>& frames = *input.frames;
  VispPeerRun run;
  if (frames.empty()) return run;
  const std::filesystem::path cao =
      std::filesystem::temp_directory_path() / "cadinspect_track_bench_visp.cao";
  std::ofstream(cao) << input.cao_model;
  vpMbEdgeTracker tracker;
  vpMe me;
  me.setMaskSize(kMaskSize);
  me.setMaskNumber(kMaskNumber);
  me.setRange(kRange);
  me.setThreshold(kThreshold);
  me.setMu1(kMu1);
  me.setMu2(kMu2);
  me.setSampleStep(kSampleStep);
  tracker.setMovingEdge(me);
  vpCameraParameters cam;
  cam.initPersProjWithoutDistortion(input.fx, input.fy, input.cx, input.cy);
  tracker.setCameraParameters(cam);
  tracker.setDisplayFeatures(false);
  {
    // loadModel prints the model's counts to std::cout even when not verbose.
    std::ostringstream quiet;
    std::streambuf* const out = std::cout.rdbuf(quiet.rdbuf());
    tracker.loadModel(cao.string());
    std::cout.rdbuf(out);
  }
  std::filesystem::remove(cao);

  std::vector<vpImage<unsigned char>> images(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const cv::Mat& grey = frames[k];
    images[k].resize(static_cast<unsigned>(grey.rows), static_cast<unsigned>(grey.cols));
    for (int r = 0; r < grey.rows; ++r)
      std::memcpy(images[k][r], grey.ptr(r), static_cast<std::size_t>(grey.cols));
  }
  tracker.initFromPose(images[0], ToVisp(input.first_cam_from_object));
  using Clock = std::chrono::steady_clock;
  double tracking = 0;
  const std::clock_t cpu = std::clock();
  const auto loop = Clock::now();
  for (const vpImage<unsigned char>& image : images) {
    const auto start = Clock::now();
    try {
      tracker.track(image);
    } catch (const vpException&) {
      ++run.lost;
    }
    tracking += std::chrono::duration<double>(Clock::now() - start).count();
    vpHomogeneousMatrix cMo;
    tracker.getPose(cMo);
    run.cam_from_object.push_back(FromVisp(cMo));
  }
  const double wall = std::chrono::duration<double>(Clock::now() - loop).count();
  run.cpu_share = (std::clock() - cpu) / static_cast<double>(CLOCKS_PER_SEC) / wall;
  run.ms = 1000 * tracking / static_cast<double>(frames.size());
  return run;
}

}  // namespace cadinspect::bench
