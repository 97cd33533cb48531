#include "cadinspect/lens/lens_setup.h"

#include <chrono>

#include "cadinspect/util/error.h"

namespace cadinspect {

void LensSetupOptions::Check() const {
  lens.Check();
  sensor.Check();
  constraints.Check();
  plan.Check();
}

LensSetup PlanLens(const LensSetupOptions& options, const LensGuideline& guideline,
                   const FuzzyResolutionSystem& rules) {
  options.Check();
  CheckLensGuideline(guideline);
  const auto start = std::chrono::steady_clock::now();
  LensSetup setup;
  setup.lens = MakeFreeformLens(options.lens);
  setup.sensor = options.sensor;
  for (int z = 0; z < kLensZoneCount; ++z) {
    setup.zone_resolution[z] = EvaluateFuzzyResolution(rules, guideline, static_cast<LensZone>(z));
    if (!(setup.zone_resolution[z].mm_per_px > 0)) {
      throw InputError(rules.source, "rules",
                       "expected a rule firing for zone " + ToString(static_cast<LensZone>(z)) +
                           " and its smallest defect (" + setup.zone_resolution[z].note + ")");
    }
  }
  for (const LensElement& element : setup.lens.elements) {
    setup.required_mm_per_px.push_back(setup.zone_resolution[static_cast<int>(element.zone)].mm_per_px);
  }
  setup.model = std::make_unique<LensPlanningModel>(setup.lens.mesh, setup.lens.elements,
                                                    setup.required_mm_per_px, options.sensor,
                                                    options.constraints);
  setup.plan = PlanLensViews(*setup.model, options.plan);
  for (const ViewPose& view : setup.plan.views) setup.covered.push_back(setup.model->Covered(view));
  setup.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return setup;
}

}  // namespace cadinspect
