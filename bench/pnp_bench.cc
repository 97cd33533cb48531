// Model-based PnP per image and stage (issue 20) on Sample A, as the pores command uses
// it: the RoboCam coverage plan of every screen (an ideal arm), then for each planned
// pose the simulated station's capture through the arm's error, the pose estimate from
// the planned pose, the rectified capture and its estimate again from the planned pose.
// Each method named by --method runs on the very same captures; it prints per method the
// seconds per image (both estimates) and per stage, the pose error against the
// simulator's truth, and the mask error (§5.2.1) of the rectified capture against the
// reference rendered at its estimate, which RoboCam reports as its pose-quality figure.
// Usage: pnp_bench [--images N] [--method render_rounds|keyframe ...] [--seed S]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "cadinspect/inspect/pores/robocam.h"
#include "cadinspect/localize/model_pnp.h"
#include "cadinspect/plan/coverage.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/pore_station.h"
#include "cadinspect/util/memory.h"

using namespace cadinspect;

namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
Eigen::Vector3d Centre(const Rigid3& cam_from_world) { return cam_from_world.Inverse().translation(); }

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();
  int images = 12;
  std::uint64_t seed = 4242;
  std::vector<std::string> methods;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--images") && i + 1 < argc) images = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--method") && i + 1 < argc) methods.push_back(argv[++i]);
    else {
      std::fprintf(stderr, "usage: pnp_bench [--images N] [--method render_rounds|keyframe ...] [--seed S]\n");
      return 2;
    }
  }
  if (methods.empty()) methods = {"render_rounds", "keyframe"};
  // The pores command's mold and arm (--sample a --singles 260 --clusters 10
  // --cluster-size 6 --rotation-error 4 8 --seed 4242).
  const MeshScreenModel nominal = MakeMeshScreenModel(SampleAScreens(seed));
  CloggingOptions clogging;
  clogging.singles = 260;
  clogging.clusters = 10;
  clogging.cluster_size = 6;
  clogging.seed = seed;
  const MeshScreenModel printed = MakeMeshScreenModel(SampleAScreens(seed), ChooseCloggedPores(nominal, clogging));
  const Camera camera = RoboCamCamera();
  PoreStationOptions station_options;
  station_options.positioner.min_rotation_error_deg = 4;
  station_options.positioner.max_rotation_error_deg = 8;
  station_options.seed = seed;
  const PoreStation station(printed, camera, station_options);
  const Raycaster raycaster(nominal.assembly);
  const RoboCamOptions robocam;
  const auto reference = [&](const Rigid3& pose) { return RenderBacklit(raycaster, camera, pose, robocam.light); };

  // Planned poses: the coverage plan of each screen, taken in turn until `images`.
  std::vector<Rigid3> planned;
  for (int part = 0; part < static_cast<int>(nominal.assembly.parts.size()); ++part) {
    CoverageScreen screen;
    screen.part = part;
    for (int t : *nominal.top_triangles[static_cast<std::size_t>(part)])
      if (nominal.PoreOfTriangle(part, t) >= 0) screen.triangles.push_back(t);
    const PlaneC plane_c = ProjectToPlaneC(raycaster, screen, robocam.coverage.plane_c);
    const CoveragePlan plan = PlanCoverage(plane_c, raycaster, camera, robocam.coverage);
    for (const CoveragePose& pose : plan.poses) planned.push_back(pose.cam_from_world);
  }
  // Spread the images over the screens.
  std::vector<Rigid3> chosen;
  for (int i = 0; i < images && i < static_cast<int>(planned.size()); ++i)
    chosen.push_back(planned[static_cast<std::size_t>(i) * planned.size() / static_cast<std::size_t>(images)]);
  std::printf("model=sample_a triangles=%zu planned_poses=%zu images=%zu camera=%dx%d\n", nominal.TriangleCount(),
              planned.size(), chosen.size(), camera.width(), camera.height());
  std::vector<PoreCapture> first;
  for (const Rigid3& p : chosen) first.push_back(station.Capture(p));

  for (const std::string& method : methods) {
    ModelPnpOptions options = robocam.pnp;
    if (method == "render_rounds") options.method = ModelPnpMethod::kRenderRounds;
    else if (method == "keyframe") options.method = ModelPnpMethod::kKeyframe;
    else {
      std::fprintf(stderr, "pnp_bench: unknown --method \"%s\" (expected render_rounds or keyframe)\n", method.c_str());
      return 2;
    }
    std::map<std::string, double> stages;
    double seconds = 0, worst_seconds = 0, mask_sum = 0, mask_worst = 0, mask_floor_sum = 0, mm_worst = 0,
           deg_worst = 0;
    int ok = 0;
    for (std::size_t i = 0; i < chosen.size(); ++i) {
      ModelPnpCache cache;
      const Clock::time_point start = Clock::now();
      ModelPnpResult a = EstimatePoseModelPnp(first[i].image, camera, chosen[i], raycaster, options, reference, &cache);
      double image_seconds = Since(start);
      for (const auto& [stage, s] : a.seconds) stages[stage] += s;
      if (!a.success) {
        std::printf("  %s image %zu: first estimate failed: %s (%s)\n", method.c_str(), i, ToString(a.stop).c_str(),
                    a.message.c_str());
        seconds += image_seconds;
        continue;
      }
      const Rigid3 commanded =
          RectifiedTarget(chosen[i].Inverse(), a.cam_from_world.Inverse()).Inverse();
      const PoreCapture second = station.Capture(commanded);
      const Clock::time_point start2 = Clock::now();
      ModelPnpResult b = EstimatePoseModelPnp(second.image, camera, chosen[i], raycaster, options, reference, &cache);
      image_seconds += Since(start2);
      for (const auto& [stage, s] : b.seconds) stages[stage] += s;
      seconds += image_seconds;
      worst_seconds = std::max(worst_seconds, image_seconds);
      if (!b.success) {
        std::printf("  %s image %zu: rectified estimate failed: %s (%s)\n", method.c_str(), i,
                    ToString(b.stop).c_str(), b.message.c_str());
        continue;
      }
      ++ok;
      const double mm = (Centre(b.cam_from_world) - Centre(second.exact_cam_from_world)).norm();
      const double deg = b.cam_from_world.RotationAngleTo(second.exact_cam_from_world) * 180 / std::numbers::pi;
      const double mask = GreyMaskError(second.image, reference(b.cam_from_world)).error;
      const double mask_floor = GreyMaskError(second.image, reference(second.exact_cam_from_world)).error;
      std::printf("  %s image %zu: %.2f s (first %s %d rounds, rectified %s %d rounds); error %.3f mm %.4f deg; "
                  "mask error %.4f (at the true pose %.4f); planned to reached after rectification %.3f mm\n    first: %s\n    rectified: %s\n",
                  method.c_str(), i, image_seconds, ToString(a.stop).c_str(), a.rounds, ToString(b.stop).c_str(),
                  b.rounds, mm, deg, mask, mask_floor,
                  (Centre(chosen[i]) - Centre(second.exact_cam_from_world)).norm(), a.message.c_str(), b.message.c_str());
      mask_sum += mask;
      mask_floor_sum += mask_floor;
      mask_worst = std::max(mask_worst, mask);
      mm_worst = std::max(mm_worst, mm);
      deg_worst = std::max(deg_worst, deg);
    }
    const double n = static_cast<double>(chosen.size());
    std::printf("method=%s images=%zu located=%d s_per_image=%.3f worst_s=%.3f max_error_mm=%.3f max_error_deg=%.4f "
                "mean_mask_error=%.4f worst_mask_error=%.4f mean_mask_error_at_truth=%.4f\n",
                method.c_str(), chosen.size(), ok, seconds / n, worst_seconds, mm_worst, deg_worst,
                ok ? mask_sum / ok : 0.0, mask_worst, ok ? mask_floor_sum / ok : 0.0);
    std::printf("  stages s_per_image:");
    for (const auto& [stage, s] : stages) std::printf(" %s=%.3f", stage.c_str(), s / n);
    std::printf("\n");
  }
  return 0;
}
