#include "cadinspect/lens/simulate.h"

#include <chrono>
#include <cstdio>

#include "cadinspect/util/error.h"

namespace cadinspect {

void LensSimulationOptions::Check() const {
  station.Check();
  samples.Check();
  inspection.Check();
  if (lenses < 1) throw InputError("<lens simulation>", "lenses", "expected at least 1");
  if (keep_images_lenses < 0) {
    throw InputError("<lens simulation>", "keep_images_lenses", "expected >= 0");
  }
}

std::string ToString(LensSampleKind kind) {
  switch (kind) {
    case LensSampleKind::kClean: return "clean";
    case LensSampleKind::kBelow: return "below";
    case LensSampleKind::kAbove: return "above";
  }
  return "?";
}

std::vector<LensPoseGeometry> PrepareLensPoses(const LensStation& station, const LensSetup& setup) {
  std::vector<LensPoseGeometry> geometry;
  for (const ViewPose& view : setup.plan.views) geometry.push_back(station.Prepare(view));
  return geometry;
}

std::vector<LensPoseSetup> MakeLensPoseSetups(const LensSetup& setup,
                                              const std::vector<LensPoseGeometry>& geometry) {
  std::vector<LensPoseSetup> setups;
  for (std::size_t p = 0; p < geometry.size(); ++p) {
    setups.push_back(MakeLensPoseSetup(static_cast<int>(p), geometry[p], setup.covered.at(p),
                                       setup.plan.owner, setup.lens.elements, setup.sensor));
  }
  return setups;
}

std::vector<SimulatedLens> SimulateLenses(const LensSetup& setup, const LensGuideline& guideline,
                                          const LensSimulationOptions& options,
                                          const std::function<void(const SimulatedLens&)>& progress) {
  options.Check();
  LensStation station(setup.lens, setup.sensor, options.station);
  const std::vector<LensPoseGeometry> geometry = PrepareLensPoses(station, setup);
  const std::vector<LensPoseSetup> setups = MakeLensPoseSetups(setup, geometry);
  const LensSampleKind kinds[] = {LensSampleKind::kClean, LensSampleKind::kBelow, LensSampleKind::kAbove};
  std::vector<SimulatedLens> lenses;
  int kept = 0;
  for (int i = 0; i < options.lenses; ++i) {
    SimulatedLens lens;
    char name[32];
    std::snprintf(name, sizeof(name), "lens_%03d", i);
    lens.name = name;
    lens.kind = kinds[i % 3];
    lens.truth = SampleLensDefects(setup.lens, guideline, lens.kind, LensDefectSeed(options.seed, i), options.samples);
    LensStationOptions station_options = options.station;
    station_options.seed = LensNoiseSeed(options.station.seed, i);
    LensStation lens_station(setup.lens, setup.sensor, station_options);
    LensInspectionOptions inspection = options.inspection;
    inspection.keep_images = !lens.truth.empty() && kept < options.keep_images_lenses;
    if (inspection.keep_images) ++kept;
    std::vector<LensPoseResult> poses;
    for (std::size_t p = 0; p < setups.size(); ++p) {
      const auto start = std::chrono::steady_clock::now();
      const LensPoseImages images = lens_station.Acquire(geometry[p], lens.truth, static_cast<int>(p));
      lens.acquire_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      poses.push_back(InspectLensPose(setups[p], images, setup.sensor, guideline, inspection));
    }
    lens.result = JudgeLens(std::move(poses), guideline);
    lens.evaluation = EvaluateLens(lens.result, lens.truth, guideline);
    if (progress) progress(lens);
    lenses.push_back(std::move(lens));
  }
  return lenses;
}

}  // namespace cadinspect
