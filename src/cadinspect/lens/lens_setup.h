// Planning the inspection of a lens (issue 8): the CAD and its zones, the required
// resolution of every element from the fuzzy system and the guideline (§3.1.1 c), the
// planning model with its constraints, and the plan (GA beside greedy and ILP).
#pragma once

#include <memory>
#include <vector>

#include "cadinspect/inspect/lens/fuzzy_resolution.h"
#include "cadinspect/inspect/lens/guideline.h"
#include "cadinspect/inspect/lens/sensor_planning.h"
#include "cadinspect/inspect/lens/view_planning.h"
#include "cadinspect/lens/lens_model.h"

namespace cadinspect {

struct LensSetupOptions {
  LensModelOptions lens;
  LensSensor sensor;
  ConstraintOptions constraints;
  LensPlanOptions plan;

  void Check() const;
};

struct LensSetup {
  LensModel lens;
  LensSensor sensor;
  // Per zone, the fuzzy system's answer for the guideline's limits there.
  std::array<FuzzyResolutionResult, kLensZoneCount> zone_resolution;
  std::vector<double> required_mm_per_px;  // per element
  std::unique_ptr<LensPlanningModel> model;
  LensPlan plan;
  std::vector<std::vector<int>> covered;   // per plan view, its row of the quality matrix
  double seconds = 0;                      // all of it
};

LensSetup PlanLens(const LensSetupOptions& options, const LensGuideline& guideline,
                   const FuzzyResolutionSystem& rules);

}  // namespace cadinspect
