// Simulated hand-held sequences (issue 18): a camera carried around the assembly on a
// smooth path, with the hand's tremor, motion blur over the exposure, and optionally a
// jerk of heavy blur or a hand passing in front of the lens; written as a sequence
// folder (../shared/FORMATS.md) with the exact poses as the truth's reference.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/true_scene.h"

namespace cadinspect {

struct HandheldPathOptions {
  int frames = 120;
  double fps = 30;
  double speed_deg_s = 8;       // azimuth swept per second (80 degrees over 300 frames at 30 fps)
  double azimuth_deg = 20;      // where it starts
  double elevation_deg = 50;    // mean elevation, with a slow wave of +-6 degrees ...
  double wave_period_s = 10;    // ... of this period (a hand's pace, whatever the sequence's length)
  double fill = 0.8;            // share of the image's smaller side the assembly's bounding sphere fills
  double shake_mm = 0.8;        // hand tremor: smooth random translation, RMS per axis
  double shake_deg = 0.25;      // and rotation
  double exposure = 0.5;        // exposure as a share of the frame interval (motion blur; 0: none)
  int blur_samples = 3;         // renders averaged over the exposure
  std::vector<int> jerk_frames;             // frames taken during a fast jerk (16x the motion over the exposure)
  std::vector<std::pair<int, int>> occluded;  // [first, last] frames with a hand covering most of the view
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<options>", field, ...)
};

struct SimulatedSequence {
  Camera camera;
  std::vector<Rigid3> cam_from_world;  // exact pose of each frame (at mid-exposure)
  std::vector<cv::Mat> frames;         // 8-bit grey
};

SimulatedSequence SimulateSequence(const Assembly& nominal, const TrueScene& scene, const Camera& camera,
                                   const HandheldPathOptions& path, const SimCameraOptions& sensor);

// Writes the sequence folder atomically: assembly.json with the nominal CAD, frames as
// PNG, sequence.json with `first_believed` as the first pose, and truth.json with the
// parts' states and every exact pose. An existing non-empty folder is an InputError
// unless overwrite.
void WriteSequenceFolder(const std::filesystem::path& folder, const std::string& name, const Assembly& nominal,
                         const TrueScene& scene, const SimulatedSequence& sequence, double fps,
                         const Rigid3& first_believed, bool overwrite);

}  // namespace cadinspect
