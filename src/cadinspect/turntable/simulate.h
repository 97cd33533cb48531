// Simulated turntable sequences (issue 7's test parts) written as sequence folders
// (turntable/sequence.h) with their truth, so that inspection reads them exactly as it
// reads recorded ones.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "cadinspect/sim/turntable.h"
#include "cadinspect/turntable/sequence.h"

namespace cadinspect {

struct TurntableSimulationOptions {
  TurntableStationOptions station;  // camera, lights, alpha (angle_step_deg), noise
  double calibration_step_deg = 10.0;  // the board turns this much between its images
  TurntableBoard board;
  // Where the robot puts the part: uniform within these of the table's centre (mm) at
  // any angle; the pose guess it reports is off the truth by up to these (mm, degrees).
  double placement_mm = 3.0;
  double guess_error_mm = 10.0;
  double guess_error_deg = 15.0;
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<options>", field, ...)
};

// Renders and writes one part ("scratches", "dent" or "clean": TurntableSampleDefects)
// into `folder` (which must be empty or absent): calibration/, frames/, part.stl,
// turntable.json, truth.json. Returns the sequence as ReadTurntableSequence would.
TurntableSequence SimulateTurntableSequence(const std::filesystem::path& folder, const std::string& part,
                                            const TurntableSimulationOptions& options = {});

}  // namespace cadinspect
