// Pose refinement on the context's edges recovers known pose errors on simulated images.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "cadinspect/localize/edge_pose_refinement.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"

namespace cadinspect {
namespace {

struct Scene {
  Assembly assembly = MakeSampleAssembly({});
  Camera camera = DefaultInspectionCamera();
  ViewSet views = MakeOrbitViews(assembly, camera);
};

// Refines `believed` on the simulated image taken from `exact`; returns the RMS
// reprojection error of the refined pose against the exact one.
double RefinedError(const Scene& scene, const Rigid3& exact, const Rigid3& believed, int levels,
                    const std::vector<PartDefect>& defects = {}, PoseRefinementResult* out = nullptr) {
  const TrueScene truth = MakeTrueScene(scene.assembly, defects);
  SimCameraOptions sensor;
  sensor.blur_sigma_px = 0.6;
  const cv::Mat image = SimCamera(truth, scene.camera, sensor).Capture(exact, 0);
  const Raycaster raycaster(scene.assembly);
  std::vector<std::vector<Edgelet>> edgelets;
  for (const Part& part : scene.assembly.parts) edgelets.push_back(ComputeEdgeletModel(*part.mesh).static_edgelets);
  const CannyOptions canny;
  const FilterOptions filter;
  std::vector<ImageEdges> levels_edges = {DetectEdges(image, canny)};
  cv::Mat level = image;
  for (int l = 1; l < levels; ++l) {
    cv::Mat smaller;
    cv::pyrDown(level, smaller);
    level = smaller;
    levels_edges.push_back(DetectEdges(level, canny));
  }
  std::vector<const ImageEdges*> pyramid;
  for (const auto& e : levels_edges) pyramid.push_back(&e);
  PoseRefinementOptions options;
  options.pyramid_levels = levels;
  options.max_translation_mm = 40;
  options.max_rotation_deg = 5;
  const PoseRefinementResult result = RefinePoseOnEdges(pyramid, scene.camera, believed, scene.assembly,
                                                        raycaster, edgelets, options, filter);
  if (out) *out = result;
  return ReprojectionErrorPx(scene.assembly, scene.camera, result.cam_from_world, exact);
}

TEST(EdgePoseRefinementTest, RecoversTrackingErrorsOf1To3Px) {
  const Scene scene;
  for (std::size_t v = 0; v < scene.views.views.size(); ++v) {
    const Rigid3& exact = scene.views.views[v].cam_from_world;
    for (double error : {1.0, 3.0}) {
      const Rigid3 believed = PerturbToReprojectionError(scene.assembly, scene.camera, exact, error, 100 + v);
      PoseRefinementResult result;
      const double after = RefinedError(scene, exact, believed, 1, {}, &result);
      EXPECT_TRUE(result.refined) << result.stop_reason;
      EXPECT_LT(after, 0.35) << "view " << v << ", " << error << " px before";
    }
  }
}

TEST(EdgePoseRefinementTest, CoarseToFineRecoversARobotsCentimetreErrors) {
  const Scene scene;
  const SimPositioner arm(PositionerErrorOptions{});
  for (std::size_t v = 0; v < scene.views.views.size(); ++v) {
    const Rigid3& commanded = scene.views.views[v].cam_from_world;
    const Rigid3 exact = arm.Reach(commanded.Inverse()).Inverse();
    const double before = ReprojectionErrorPx(scene.assembly, scene.camera, commanded, exact);
    EXPECT_GT(before, 15.0);
    // From 28-61 px to about 2: the context is nearly planar (plate, ribs), so a
    // translation along the optical axis traded for a rotation is weakly observed and
    // the elements' tops keep ~2 px. Enough for the search lines of the inspection.
    // (2.52 px in the worst view since the pyramid's coarse levels are no longer blurred
    // twice: DetectEdges used to blur its input in place.)
    const double after = RefinedError(scene, exact, commanded, 4);
    EXPECT_LT(after, 2.6) << "view " << v << ", " << before << " px before";
    EXPECT_LT(after, 0.1 * before);
  }
}

TEST(EdgePoseRefinementTest, AMissingOrMovedElementDoesNotPullThePose) {
  const Scene scene;
  const Rigid3& exact = scene.views.views[0].cam_from_world;
  const Rigid3 believed = PerturbToReprojectionError(scene.assembly, scene.camera, exact, 2.0, 7);
  std::vector<std::string> items;
  const auto elements = scene.assembly.InspectedPartIndices();
  for (std::size_t i = 0; i < elements.size(); ++i)
    items.push_back(scene.assembly.parts[static_cast<std::size_t>(elements[i])].name + (i % 2 ? ":missing" : ":moved:8,0,0"));
  EXPECT_LT(RefinedError(scene, exact, believed, 1, ParseDefectList(items, scene.assembly)), 0.35);
}

}  // namespace
}  // namespace cadinspect
