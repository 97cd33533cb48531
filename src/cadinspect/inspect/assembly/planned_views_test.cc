// Issue 4's acceptance on the procedural samples: datasets simulated from the plan leave
// no element uninspectable, and their inspection is no worse than the 4-view orbit the
// demo used before planning (same defects, same station). The blender-dev plates and
// more seeds are scored by scripts/evaluate-plan.sh (docs/PLANNING.md).
#include <gtest/gtest.h>

#include "cadinspect/eval/metrics.h"
#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"

namespace cadinspect {
namespace {

// Inspects the views simulated from `planned` and adds the decisions to `confusion`;
// returns the number of uninspectable elements.
int InspectInto(const Assembly& nominal, const TrueScene& scene, const ViewSet& planned, std::uint64_t seed,
                Confusion* confusion) {
  StationOptions station;
  station.seed = seed;
  const SimulatedViews simulated = SimulateViews(nominal, scene, planned, station);
  // The planner's figures were set and measured with the paper's decision rule; this
  // compares views, not rules, so it keeps that rule.
  AssemblyInspectionOptions options;
  options.decision = DecisionRule::kPaper;
  const AssemblyInspector inspector(nominal, options);
  std::vector<ViewInput> inputs;
  for (std::size_t v = 0; v < simulated.views.views.size(); ++v) {
    const View& view = simulated.views.views[v];
    inputs.push_back({view.id, simulated.images[v], simulated.views.CameraOf(view), view.cam_from_world});
  }
  std::vector<ElementResult> elements = inspector.InspectImages(nominal.name, inputs).elements;
  int uninspectable = 0;
  for (ElementResult& element : elements) {
    const PartState state = simulated.truth.parts.at(element.name).state;
    confusion->Add(IsDefective(state), element.decision != Decision::kOk, element.decision == Decision::kUninspectable);
    uninspectable += element.decision == Decision::kUninspectable;
  }
  return uninspectable;
}

TEST(PlannedViewsTest, NoElementUninspectableAndNoWorseThanTheOrbit) {
  Confusion planned_confusion, orbit_confusion;
  for (std::uint64_t sample_seed : {1, 2}) {
    SampleAssemblyOptions sample;
    sample.seed = sample_seed;
    const Assembly nominal = MakeSampleAssembly(sample);
    const PlanResult plan = PlanInspection(nominal, DefaultInspectionCamera());
    ASSERT_TRUE(plan.complete) << nominal.name;
    OrbitOptions orbit;
    orbit.count = 4;
    const ViewSet orbit_views = MakeOrbitViews(nominal, DefaultInspectionCamera(), orbit);
    for (std::uint64_t seed : {1, 2, 3}) {
      RandomDefectOptions defects;
      defects.seed = seed;
      const TrueScene scene = MakeTrueScene(nominal, MakeRandomDefects(nominal, defects));
      EXPECT_EQ(InspectInto(nominal, scene, plan.ToViewSet(), seed, &planned_confusion), 0)
          << nominal.name << " seed " << seed;
      InspectInto(nominal, scene, orbit_views, seed, &orbit_confusion);
    }
  }
  EXPECT_GE(planned_confusion.FScore(), orbit_confusion.FScore())
      << "planned TP " << planned_confusion.tp << " FP " << planned_confusion.fp << " FN " << planned_confusion.fn
      << "; orbit TP " << orbit_confusion.tp << " FP " << orbit_confusion.fp << " FN " << orbit_confusion.fn;
  std::printf("planned F %.3f (TP %d FP %d FN %d), orbit F %.3f (TP %d FP %d FN %d)\n", planned_confusion.FScore(),
              planned_confusion.tp, planned_confusion.fp, planned_confusion.fn, orbit_confusion.FScore(),
              orbit_confusion.tp, orbit_confusion.fp, orbit_confusion.fn);
}

}  // namespace
}  // namespace cadinspect
