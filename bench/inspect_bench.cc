// Assembly inspection time per view (issues 3 and 17: <= 33 ms on 2 cores for a
// 1920x1080 image with 10 elements, image decoding excluded). The view is simulated
// once (sample assembly with 10 elements, believed pose 1.5 px off); the benchmark times
// AssemblyInspector::InspectImages on that one view, decisions included, for both
// decision rules side by side: the paper's (Canny, pose refinement, edgelets, filtering,
// matching, Shape Context, fusion) and the a contrario one (contrast-invariant evidence,
// pose refinement, support and chance levels, hidden context, the element poses fitted
// within tolerance and the decisions). Median of N runs after warm-up; the paper's rule
// also with the pose refinement off.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "cadinspect/inspect/assembly/assembly_inspection.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/parallel.h"
#include "cadinspect/util/memory.h"

using namespace cadinspect;

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double TimeViews(const AssemblyInspector& inspector, const SimulatedViews& sim, int runs, int warmup) {
  const View& view = sim.views.views[0];
  const std::vector<ViewInput> inputs = {{view.id, sim.images[0], sim.views.CameraOf(view), view.cam_from_world}};
  std::vector<double> times;
  for (int i = 0; i < warmup + runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    const auto result = inspector.InspectImages("bench", inputs);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (result.elements.empty()) std::abort();
    for (const auto& e : result.elements)
      if (e.decision != Decision::kOk && i == 0)
        std::fprintf(stderr, "warning: %s is %s %s: %s\n", e.name.c_str(), ToString(e.decision).c_str(), e.reason.c_str(),
                     e.explanation.c_str());
    if (i >= warmup) times.push_back(seconds);
  }
  return Median(times);
}

// The per-view stage alone (evidence, pose refinement, edgelets, support, hidden context).
double TimeViewStage(const AssemblyInspector& inspector, const SimulatedViews& sim, int runs, int warmup) {
  const View& view = sim.views.views[0];
  std::vector<double> times;
  for (int i = 0; i < warmup + runs; ++i) {
    const auto start = std::chrono::steady_clock::now();
    const auto result = inspector.InspectView(view.id, sim.images[0], sim.views.CameraOf(view), view.cam_from_world, nullptr);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (result.empty()) std::abort();
    if (i >= warmup) times.push_back(seconds);
  }
  return Median(times);
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int runs = 15, warmup = 3, threads = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: inspect_bench [--runs N] [--threads N]\n");
      return 2;
    }
  }
  ThreadLimit limit(threads);
  SampleAssemblyOptions sample;
  sample.elements = 10;
  sample.cover = true;
  const Assembly nominal = MakeSampleAssembly(sample);
  const TrueScene scene = MakeTrueScene(nominal, {});
  OrbitOptions orbit;
  orbit.count = 1;
  const Camera camera = Camera::Pinhole(1920, 1080, 2400, 2400, 959.5, 539.5);
  const ViewSet planned = MakeOrbitViews(nominal, camera, orbit);
  StationOptions station;
  station.tracking_error_px = 1.5;
  const SimulatedViews sim = SimulateViews(nominal, scene, planned, station);

  AssemblyInspectionOptions acontrario;
  const AssemblyInspector new_rule(nominal, acontrario);
  AssemblyInspectionOptions paper;
  paper.decision = DecisionRule::kPaper;
  const AssemblyInspector paper_rule(nominal, paper);
  AssemblyInspectionOptions paper_plain = paper;
  paper_plain.refine.enabled = false;
  const AssemblyInspector paper_no_refine(nominal, paper_plain);
  const double t_new = TimeViews(new_rule, sim, runs, warmup);
  const double t_new_view = TimeViewStage(new_rule, sim, runs, warmup);
  const double t_paper = TimeViews(paper_rule, sim, runs, warmup);
  const double t_plain = TimeViews(paper_no_refine, sim, runs, warmup);
  std::printf("image=1920x1080 elements=%zu parts=%zu triangles=%zu\n", nominal.InspectedPartIndices().size(),
              nominal.parts.size(), nominal.TriangleCount());
  std::printf("acontrario_view_median_s=%.4f\n", t_new);
  std::printf("acontrario_view_stage_median_s=%.4f\n", t_new_view);
  {
    std::vector<double> evidence_times, canny_times;
    for (int i = 0; i < warmup + runs; ++i) {
      auto start = std::chrono::steady_clock::now();
      const GradientEvidence evidence = ComputeGradientEvidence(sim.images[0], acontrario.evidence);
      const double e = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      start = std::chrono::steady_clock::now();
      const ImageEdges edges = DetectEdges(sim.images[0], paper.canny);
      const double c = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (evidence.edges.empty() || edges.edges.empty()) std::abort();
      if (i >= warmup) {
        evidence_times.push_back(e);
        canny_times.push_back(c);
      }
    }
    std::printf("acontrario_evidence_median_s=%.4f\n", Median(evidence_times));
    std::printf("paper_canny_median_s=%.4f\n", Median(canny_times));
  }
  std::printf("paper_view_median_s=%.4f\n", t_paper);
  std::printf("paper_view_no_refine_median_s=%.4f\n", t_plain);
  std::printf("acontrario_over_paper=%.2f\n", t_new / t_paper);
  return 0;
}
