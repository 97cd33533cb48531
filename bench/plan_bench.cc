// Viewpoint planning time (the target: <= 10 s on 2 cores for an assembly of
// 30 elements with 500 candidates each). The sample assembly with 30 elements (on a
// larger plate, 8 x 4 slots, so that they do not crowd each other) and the default
// inspection camera; each element gets 50 longitudes (0..360 in 7.2 degree steps) x 10
// colatitudes (7..70 degrees, no pole) = 500 candidates. The benchmark times
// PlanInspection end to end (candidates, scoring, offers, cross-scoring, greedy cover,
// GLPK optimum, path) and reports the median wall time of N runs after warm-up. With
// --stages it also times the first two stages (candidates and their scores) on their own,
// with the planner's own calls, and attributes the rest of the CPU time to the later stages.
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "cadinspect/plan/planner.h"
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

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double CpuNow() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Stages 1-2 of PlanInspection with the same calls: the ray caster, the edgelet models,
// the candidates (with their accessibility rays) and the scoring of every accessible one.
// Prints wall and process CPU time per stage; returns the CPU time of them all.
double TimeStages(const Assembly& assembly, const Camera& camera, const PlanOptions& options) {
  const double cpu_start = CpuNow();
  double t = Now(), cpu = CpuNow();
  auto report = [&](const char* stage, const char* extra = "") {
    std::printf("stage_%s_s=%.3f cpu_s=%.3f%s\n", stage, Now() - t, CpuNow() - cpu, extra);
    t = Now();
    cpu = CpuNow();
  };
  const Raycaster raycaster(assembly);
  report("raycaster");
  const ViewEvaluator evaluator(assembly, raycaster, options.scoring);
  report("edgelet_models");
  std::vector<Candidate> candidates;
  for (int part : assembly.InspectedPartIndices())
    for (Candidate& c : MakeCandidates(assembly, raycaster, part, camera, options.candidates))
      if (c.accessible) candidates.push_back(std::move(c));
  report("candidates");
  std::vector<ViewFigures> figures(candidates.size());
  tbb::parallel_for(std::size_t{0}, candidates.size(), [&](std::size_t j) {
    figures[j] = evaluator.Evaluate(candidates[j].element, camera, candidates[j].cam_from_world);
  });
  const double per_candidate_ms = 1e3 * (CpuNow() - cpu) / static_cast<double>(std::max<std::size_t>(1, candidates.size()));
  char extra[96];
  std::snprintf(extra, sizeof extra, " evaluations=%zu cpu_per_evaluation_ms=%.3f", candidates.size(), per_candidate_ms);
  report("scoring", extra);
  return CpuNow() - cpu_start;
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int runs = 5, warmup = 1, threads = 0, elements = 30;
  bool stages = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--warmup") && i + 1 < argc) warmup = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--elements") && i + 1 < argc) elements = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--stages")) stages = true;
    else {
      std::fprintf(stderr, "usage: plan_bench [--runs N] [--warmup N] [--threads N] [--elements N] [--stages]\n");
      return 2;
    }
  }
  if (runs < 1 || warmup < 0 || elements < 1 || elements > 31) {
    std::fprintf(stderr, "plan_bench: expected --runs >= 1, --warmup >= 0, --elements 1..31\n");
    return 2;
  }
  ThreadLimit limit(threads);
  SampleAssemblyOptions sample;
  sample.elements = elements;
  sample.slots_x = 8;
  sample.slots_y = 4;
  sample.plate_length_mm = 480;
  sample.plate_width_mm = 320;
  sample.cover = true;
  const Assembly assembly = MakeSampleAssembly(sample);
  const Camera camera = DefaultInspectionCamera();
  PlanOptions options;
  options.candidates.longitude_min_deg = 0;
  options.candidates.longitude_max_deg = 360;
  options.candidates.longitude_step_deg = 7.2;  // 50 longitudes
  options.candidates.colatitude_min_deg = 7;
  options.candidates.colatitude_max_deg = 70;
  options.candidates.colatitude_step_deg = 7;  // 10 colatitudes, none at the pole

  std::vector<double> times, cpu_times;
  PlanResult result;
  for (int i = 0; i < warmup + runs; ++i) {
    const double start = Now(), cpu = CpuNow();
    result = PlanInspection(assembly, camera, options);
    const double seconds = Now() - start, cpu_seconds = CpuNow() - cpu;
    if (result.elements.empty()) std::abort();
    if (i >= warmup) {
      times.push_back(seconds);
      cpu_times.push_back(cpu_seconds);
    }
  }
  int accessible = 0, inspectable = 0, good = 0;
  for (const ElementPlan& e : result.elements) {
    inspectable += e.inspectable;
    good += e.good_candidates;
    for (const ScoredCandidate& s : e.candidates) accessible += s.candidate.accessible;
  }
  const std::size_t per_element = result.elements.empty() ? 0 : result.elements[0].candidates.size();
  std::printf("camera=%dx%d elements=%zu parts=%zu triangles=%zu threads=%d\n", camera.width(), camera.height(),
              result.elements.size(), assembly.parts.size(), assembly.TriangleCount(),
              static_cast<int>(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  std::printf("candidates=%d (%zu per element) accessible=%d good=%d inspectable_elements=%d\n",
              result.candidate_count(), per_element, accessible, good, inspectable);
  std::printf("offered_views=%d chosen_views=%d ilp_views=%s ilp_status=\"%s\" complete=%d path_mm=%.0f\n",
              result.offered_views, result.greedy_views,
              result.ilp_views ? std::to_string(*result.ilp_views).c_str() : "none", result.ilp_status.c_str(),
              result.complete ? 1 : 0, result.path.length_mm);
  std::printf("plan_runs=%d plan_median_s=%.3f plan_min_s=%.3f plan_max_s=%.3f plan_cpu_median_s=%.3f\n", runs,
              Median(times), *std::min_element(times.begin(), times.end()),
              *std::max_element(times.begin(), times.end()), Median(cpu_times));
  if (stages) {
    const double cpu_stages = TimeStages(assembly, camera, options);
    // Offers, cross-scoring of the offers for the other elements, cover, ILP and path.
    std::printf("stage_rest_cpu_s=%.3f (plan CPU median minus the stages above)\n", Median(cpu_times) - cpu_stages);
  }
  return 0;
}
