// Simulated lenses through the whole chain (issue 8): for each lens a set of defects
// (clean, below the limits, or one at or above its zone's limit, in turn), its uniform
// and stripe images from every planned pose on the simulated station, the inspection,
// the decision and its score against the truth. The per-pixel geometry of each pose is
// ray cast once and shared by all lenses (they differ only in their defects).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "cadinspect/lens/lens_inspection.h"
#include "cadinspect/lens/lens_setup.h"
#include "cadinspect/lens/station.h"

namespace cadinspect {

struct LensSimulationOptions {
  LensStationOptions station;
  LensSampleOptions samples;
  LensInspectionOptions inspection;
  int lenses = 6;             // kinds in turn: clean, below, above, clean, ...
  std::uint64_t seed = 1;
  int keep_images_lenses = 3; // the first lenses with defects keep their aspect images

  void Check() const;  // InputError("<lens simulation>", field, ...)
};

struct SimulatedLens {
  std::string name;           // "lens_000"
  LensSampleKind kind = LensSampleKind::kClean;
  std::vector<SimulatedLensDefect> truth;
  LensInspectionResult result;
  LensEvaluation evaluation;
  double acquire_seconds = 0; // simulating the images
};

std::string ToString(LensSampleKind kind);

// The station seed of lens i: each lens has its own noise.
inline std::uint64_t LensNoiseSeed(std::uint64_t station_seed, int lens) {
  return station_seed + 104729ull * static_cast<std::uint64_t>(lens);
}
// The defect seed of lens i.
inline std::uint64_t LensDefectSeed(std::uint64_t seed, int lens) {
  return seed + 7919ull * static_cast<std::uint64_t>(lens);
}

// Prepares every pose of the plan on the station.
std::vector<LensPoseGeometry> PrepareLensPoses(const LensStation& station, const LensSetup& setup);
std::vector<LensPoseSetup> MakeLensPoseSetups(const LensSetup& setup,
                                              const std::vector<LensPoseGeometry>& geometry);

// Runs options.lenses lenses; `progress` is called after each.
std::vector<SimulatedLens> SimulateLenses(const LensSetup& setup, const LensGuideline& guideline,
                                          const LensSimulationOptions& options,
                                          const std::function<void(const SimulatedLens&)>& progress = {});

}  // namespace cadinspect
