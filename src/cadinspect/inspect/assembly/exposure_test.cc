// Bracketed exposures (issue 22, paper 000 §6.1): the same poses taken at a short and a
// long exposure, with one element nearly black and one nearly white. Per element the
// inspection keeps the exposure a person would pick: the long one for the dark element
// (at the short one its edges drown in the noise), the short one for the white element
// (the long one clips it). The paper's rule (fixed Canny thresholds) calls the dark
// element nok from the short exposure alone, and not with the choice; the a contrario
// rule sees it at either, with more of its outline supported at the chosen one.
#include <gtest/gtest.h>

#include <iostream>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"

namespace cadinspect {
namespace {

struct Bracketed {
  std::vector<ViewInput> short_only, both;
  std::string dark, white;
};

Bracketed SimulateBracketed(const Assembly& nominal, double dark_albedo, double white_albedo) {
  TrueScene scene = MakeTrueScene(nominal, {});
  const std::vector<int> inspected = nominal.InspectedPartIndices();
  Bracketed out;
  out.dark = nominal.parts[static_cast<std::size_t>(inspected[0])].name;
  out.white = nominal.parts[static_cast<std::size_t>(inspected[1])].name;
  for (Part& part : scene.assembly.parts) {
    if (part.name == out.dark) part.material.albedo = dark_albedo;
    if (part.name == out.white) part.material.albedo = white_albedo;
  }
  OrbitOptions orbit;
  orbit.count = 3;
  const ViewSet planned = MakeOrbitViews(nominal, DefaultInspectionCamera(), orbit);
  const double exposures[] = {0.35, 3.0};  // e1 short, e2 long
  std::vector<SimulatedViews> shots;
  for (double exposure : exposures) {
    StationOptions station;
    station.seed = 5;  // the same believed poses (tracking errors) at both exposures
    station.tracking_error_px = 1.0;
    station.camera.blur_sigma_px = 0.6;
    station.camera.exposure = exposure;
    shots.push_back(SimulateViews(nominal, scene, planned, station));
  }
  for (std::size_t v = 0; v < planned.views.size(); ++v) {
    for (std::size_t e = 0; e < shots.size(); ++e) {
      const View& view = shots[e].views.views[v];
      ViewInput input{view.id + "_e" + std::to_string(e + 1), shots[e].images[v], shots[e].views.CameraOf(view),
                      view.cam_from_world};
      if (e == 0) out.short_only.push_back(input);
      out.both.push_back(input);
    }
  }
  return out;
}

const ElementResult& Find(const AssemblyInspectionResult& result, const std::string& name) {
  for (const auto& e : result.elements)
    if (e.name == name) return e;
  throw std::runtime_error("no element " + name);
}

TEST(ExposureChoiceTest, EachElementKeepsTheExposureAPersonWouldPick) {
  const Assembly nominal = MakeSampleAssembly({});
  const Bracketed shots = SimulateBracketed(nominal, 0.03, 0.95);
  const AssemblyInspector inspector(nominal);
  const AssemblyInspectionResult both = inspector.InspectImages(nominal.name, shots.both);
  const ElementResult& dark = Find(both, shots.dark);
  const ElementResult& white = Find(both, shots.white);
  ASSERT_EQ(dark.views.size(), shots.both.size());
  for (std::size_t v = 0; v + 1 < shots.both.size(); v += 2) {
    // views v (short) and v + 1 (long) of one pose
    EXPECT_TRUE(dark.views[v].other_exposure_chosen) << shots.both[v].id << ": the dark element takes the long exposure";
    EXPECT_FALSE(dark.views[v + 1].other_exposure_chosen) << shots.both[v + 1].id;
    EXPECT_FALSE(white.views[v].other_exposure_chosen) << shots.both[v].id << ": the white element takes the short exposure";
    EXPECT_TRUE(white.views[v + 1].other_exposure_chosen) << shots.both[v + 1].id;
    EXPECT_GE(dark.views[v].exposure_spread, 0);
  }
  // The dark element under the paper's rule: nok from the short exposure alone, not with the choice.
  AssemblyInspectionOptions paper;
  paper.decision = DecisionRule::kPaper;
  const AssemblyInspector paper_inspector(nominal, paper);
  const ElementResult paper_single = Find(paper_inspector.InspectImages(nominal.name, shots.short_only), shots.dark);
  const ElementResult paper_both = Find(paper_inspector.InspectImages(nominal.name, shots.both), shots.dark);
  const AssemblyInspectionResult single = inspector.InspectImages(nominal.name, shots.short_only);
  std::cout << shots.dark << ": the paper's rule, short exposure alone " << ToString(paper_single.decision)
            << ", bracketed " << ToString(paper_both.decision) << "; ours, short alone "
            << ToString(Find(single, shots.dark).decision) << " (" << Find(single, shots.dark).explanation
            << "), bracketed " << ToString(dark.decision) << " (" << dark.explanation << ")\n";
  EXPECT_EQ(paper_single.decision, Decision::kNok);
  EXPECT_NE(paper_both.decision, Decision::kNok);
  for (const ElementResult& e : both.elements) EXPECT_NE(e.decision, Decision::kNok) << e.name << ": " << e.explanation;
  EXPECT_GT(dark.support.supported * Find(single, shots.dark).support.tested,
            Find(single, shots.dark).support.supported * dark.support.tested)
      << "a larger share of the dark element's outline supported at the chosen exposure";
  // Without the choice every exposure counts as a view.
  AssemblyInspectionOptions every;
  every.choose_exposure = false;
  const AssemblyInspectionResult all = AssemblyInspector(nominal, every).InspectImages(nominal.name, shots.both);
  for (const ElementView& view : Find(all, shots.dark).views) EXPECT_FALSE(view.other_exposure_chosen);
}

}  // namespace
}  // namespace cadinspect
