// RoboCam coverage planning per iteration (issue 5; the paper: 0.35 s per iteration).
// Sample A (sim/mesh_screens.h): for each screen, plane C from its top face and the
// planning loop with the CAD-based inspect hook (an ideal arm); it prints, per screen,
// the poses, the final coverage, and the planning time per iteration (window selection,
// ray cast, pose) apart from the hook's time.
// Usage: coverage_bench
#include <cstdio>

#include "cadinspect/plan/coverage.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/pore_station.h"
#include "cadinspect/util/memory.h"

using namespace cadinspect;

int main() {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  const MeshScreenModel model = MakeMeshScreenModel(SampleAScreens());
  const Raycaster raycaster(model.assembly);
  const Camera camera = RoboCamCamera();
  CoverageOptions options;
  options.inspectable.metric = InspectableOptions::NormalMetric::kEuclidean;  // the paper's T1 = 0.2
  options.target_coverage = 0.995;
  std::printf("model=sample_a triangles=%zu pores=%zu\n", model.TriangleCount(), model.pores.size());
  double plan_total = 0, hook_total = 0;
  int poses = 0;
  for (int part = 0; part < static_cast<int>(model.assembly.parts.size()); ++part) {
    CoverageScreen screen;
    screen.part = part;
    screen.triangles = *model.top_triangles[static_cast<std::size_t>(part)];
    const PlaneC plane_c = ProjectToPlaneC(raycaster, screen, options.plane_c);
    const CoveragePlan plan = PlanCoverage(plane_c, raycaster, camera, options);
    std::printf("screen=%s plane_c=%dx%d screen_px=%d poses=%zu coverage=%.4f plan_s_per_iteration=%.4f "
                "hook_s_per_iteration=%.4f stop=%s\n",
                model.assembly.parts[static_cast<std::size_t>(part)].name.c_str(), plane_c.width(), plane_c.height(),
                plane_c.screen_pixels, plan.poses.size(), plan.final_coverage,
                plan.plan_seconds / std::max<std::size_t>(1, plan.poses.size()),
                plan.inspect_seconds / std::max<std::size_t>(1, plan.poses.size()), ToString(plan.stop).c_str());
    plan_total += plan.plan_seconds;
    hook_total += plan.inspect_seconds;
    poses += static_cast<int>(plan.poses.size());
  }
  std::printf("all: poses=%d plan_s_per_iteration=%.4f hook_s_per_iteration=%.4f\n", poses, plan_total / poses,
              hook_total / poses);
  return 0;
}
