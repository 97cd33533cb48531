// Model-based PnP recovers known poses from simulated captures; rectification on SE(3)
// cancels a locally constant arm error; the 2D mask error measures pose quality.
#include <gtest/gtest.h>

#include "cadinspect/testing/testing.h"

#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "cadinspect/localize/model_pnp.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

using testing::kDeg;

Eigen::Vector3d Centre(const Rigid3& cam_from_world) { return cam_from_world.Inverse().translation(); }
double CentreErrorMm(const Rigid3& a, const Rigid3& b) { return (Centre(a) - Centre(b)).norm(); }
double AngleErrorDeg(const Rigid3& a, const Rigid3& b) { return a.RotationAngleTo(b) / kDeg; }

// A pose error of `mm` and `deg` in a direction drawn from `index`, applied in the camera frame.
Rigid3 Perturb(const Rigid3& cam_from_world, double mm, double deg, int index) {
  const Eigen::Vector3d t = Eigen::Vector3d(std::cos(index * 1.3), std::sin(index * 2.1), std::cos(index * 0.7 + 1))
                                .normalized() * mm;
  const Eigen::Vector3d axis =
      Eigen::Vector3d(std::sin(index * 0.9 + 2), std::cos(index * 1.7), std::sin(index * 2.9 + 0.5)).normalized();
  return Rigid3(Eigen::AngleAxisd(deg * kDeg, axis).toRotationMatrix(), t) * cam_from_world;
}

struct SampleScene {
  Assembly assembly = MakeSampleAssembly({});
  Camera camera = DefaultInspectionCamera();
  ViewSet views = MakeOrbitViews(assembly, camera);
  Raycaster raycaster{assembly};
  TrueScene truth = MakeTrueScene(assembly, {});
  SimCamera sim_camera{truth, camera, SimCameraOptions{}};  // noise 0.01, 8-bit
};

const SampleScene& Scene() {
  static const SampleScene scene;
  return scene;
}

TEST(ModelPnpTest, RecoversAKnownPoseFromAPerturbedPlan) {
  const SampleScene& scene = Scene();
  for (std::size_t v = 0; v < scene.views.views.size(); ++v) {
    const Rigid3& exact = scene.views.views[v].cam_from_world;
    const cv::Mat captured = scene.sim_camera.Capture(exact, v);
    const Rigid3 planned = Perturb(exact, 5.0, 2.0, static_cast<int>(v));
    ASSERT_GT(CentreErrorMm(planned, exact), 4.0);
    const ModelPnpResult result = EstimatePoseModelPnp(captured, scene.camera, planned, scene.raycaster);
    ASSERT_TRUE(result.success) << "view " << v << ": " << ToString(result.stop) << " " << result.message;
    const double mm = CentreErrorMm(result.cam_from_world, exact);
    const double deg = AngleErrorDeg(result.cam_from_world, exact);
    std::printf("view %zu: %.4f mm, %.5f deg, %d inliers of %d matches, rms %.3f px, %d rounds (%s)\n", v, mm,
                deg, result.inliers, result.matches, result.rms_reprojection_px, result.rounds,
                ToString(result.stop).c_str());
    EXPECT_LT(mm, 0.5) << "view " << v;
    EXPECT_LT(deg, 0.05) << "view " << v;
    EXPECT_GE(result.inliers, 50);
    EXPECT_LT(result.rms_reprojection_px, 1.0);
  }
}

// RoboCam's own case: a backlit mesh screen (Sample B, ~5,800 pores, some clogged in
// the true screen) seen from d_co = 200 mm, the reference rendered backlit from the CAD.
TEST(ModelPnpTest, RecoversAKnownPoseOfABacklitMeshScreen) {
  const MeshScreenModel nominal = MakeMeshScreenModel(SampleBScreens());
  const MeshScreenModel truth = MakeMeshScreenModel(SampleBScreens(), ChooseCloggedPores(nominal, {}));
  const Raycaster nominal_raycaster(nominal.assembly), true_raycaster(truth.assembly);
  const Camera camera = DefaultInspectionCamera();
  SimCameraOptions sensor;
  sensor.blur_sigma_px = 0.7;
  const Rigid3 exact = Rigid3::LookAt({5, 3, 200}, {0, 0, 0}, {0, 1, 0});
  const cv::Mat captured = ApplySensor(RenderBacklit(true_raycaster, camera, exact), sensor, 0);
  const Rigid3 planned = Perturb(exact, 5.0, 2.0, 3);
  for (ModelPnpMethod method : {ModelPnpMethod::kKeyframe, ModelPnpMethod::kRenderRounds}) {
    ModelPnpOptions options;
    options.method = method;
    const ModelPnpResult result =
        EstimatePoseModelPnp(captured, camera, planned, nominal_raycaster, options,
                             [&](const Rigid3& pose) { return RenderBacklit(nominal_raycaster, camera, pose); });
    if (!result.success) {
      ADD_FAILURE() << ToString(method) << ": " << ToString(result.stop) << " " << result.message;
      continue;
    }
    const double mm = CentreErrorMm(result.cam_from_world, exact);
    const double deg = AngleErrorDeg(result.cam_from_world, exact);
    std::printf("screen, %s: %.4f mm, %.5f deg, %d inliers of %d matches, rms %.3f px, %d rounds\n",
                ToString(method).c_str(), mm, deg, result.inliers, result.matches, result.rms_reprojection_px,
                result.rounds);
    EXPECT_LT(mm, 0.5) << ToString(method);
    EXPECT_LT(deg, 0.05) << ToString(method);
  }
}

// RoboCam's second estimate: the rectified capture is taken near the planned pose, so
// the keyframe built there for the first estimate (kept by the cache) is aligned where
// it is and no feature is detected on that capture; with or without the cache the
// answer is the same.
TEST(ModelPnpTest, KeyframeCacheServesTheRectifiedCapture) {
  const MeshScreenModel nominal = MakeMeshScreenModel(SampleBScreens());
  const Raycaster raycaster(nominal.assembly);
  const Camera camera = DefaultInspectionCamera();
  SimCameraOptions sensor;
  sensor.blur_sigma_px = 0.7;
  const auto reference = [&](const Rigid3& pose) { return RenderBacklit(raycaster, camera, pose); };
  const Rigid3 planned = Rigid3::LookAt({4, -2, 200}, {0, 0, 0}, {0, 1, 0});
  const Rigid3 far_off = Perturb(planned, 6.0, 2.0, 5);    // where the arm went first
  const Rigid3 near_plan = Perturb(planned, 0.6, 0.1, 8);  // where it went when rectified
  const cv::Mat first = ApplySensor(RenderBacklit(raycaster, camera, far_off), sensor, 1);
  const cv::Mat second = ApplySensor(RenderBacklit(raycaster, camera, near_plan), sensor, 2);
  ModelPnpCache cache;
  const ModelPnpResult a = EstimatePoseModelPnp(first, camera, planned, raycaster, {}, reference, &cache);
  ASSERT_TRUE(a.success) << ToString(a.stop) << " " << a.message;
  EXPECT_GT(a.captured_keypoints, 100) << "6 mm and 2 degrees off: the features are matched";
  EXPECT_LT(CentreErrorMm(a.cam_from_world, far_off), 0.3);
  EXPECT_EQ(cache.keyframes(), 1);
  const ModelPnpResult b = EstimatePoseModelPnp(second, camera, planned, raycaster, {}, reference, &cache);
  ASSERT_TRUE(b.success) << ToString(b.stop) << " " << b.message;
  EXPECT_EQ(cache.keyframes(), 1) << "the planned pose's keyframe was reused";
  EXPECT_EQ(b.captured_keypoints, 0) << "near the plan the keyframe is aligned without features";
  EXPECT_LT(CentreErrorMm(b.cam_from_world, near_plan), 0.1);
  EXPECT_LT(AngleErrorDeg(b.cam_from_world, near_plan), 0.02);
  const ModelPnpResult b_alone = EstimatePoseModelPnp(second, camera, planned, raycaster, {}, reference);
  EXPECT_EQ(b.cam_from_world.ToRowMajor(), b_alone.cam_from_world.ToRowMajor());
  // Another start pose is another keyframe.
  EstimatePoseModelPnp(second, camera, near_plan, raycaster, {}, reference, &cache);
  EXPECT_EQ(cache.keyframes(), 2);
}

TEST(ModelPnpTest, IsDeterministic) {
  const SampleScene& scene = Scene();
  const Rigid3& exact = scene.views.views[1].cam_from_world;
  const cv::Mat captured = scene.sim_camera.Capture(exact, 7);
  const Rigid3 planned = Perturb(exact, 4.0, 1.5, 11);
  const ModelPnpResult a = EstimatePoseModelPnp(captured, scene.camera, planned, scene.raycaster);
  const ModelPnpResult b = EstimatePoseModelPnp(captured, scene.camera, planned, scene.raycaster);
  ASSERT_TRUE(a.success);
  EXPECT_EQ(a.cam_from_world.ToRowMajor(), b.cam_from_world.ToRowMajor());
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.matches, b.matches);
  // And whatever OpenCV's thread count (AKAZE and the matcher run in parallel).
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const ModelPnpResult c = EstimatePoseModelPnp(captured, scene.camera, planned, scene.raycaster);
  cv::setNumThreads(threads);
  EXPECT_EQ(a.cam_from_world.ToRowMajor(), c.cam_from_world.ToRowMajor());
}

TEST(ModelPnpTest, BlankImageFailsWithAReason) {
  const SampleScene& scene = Scene();
  const cv::Mat blank(scene.camera.height(), scene.camera.width(), CV_8U, cv::Scalar(128));
  const ModelPnpResult result =
      EstimatePoseModelPnp(blank, scene.camera, scene.views.views[0].cam_from_world, scene.raycaster);
  EXPECT_FALSE(result.success);
  EXPECT_EQ(result.stop, ModelPnpStop::kTooFewFeatures) << ToString(result.stop);
  EXPECT_FALSE(result.message.empty());
  EXPECT_EQ(result.cam_from_world.ToRowMajor(), scene.views.views[0].cam_from_world.ToRowMajor());
}

TEST(ModelPnpTest, CadOutOfViewAndTelecentricCameraAreValues) {
  const SampleScene& scene = Scene();
  const cv::Mat captured = scene.sim_camera.Capture(scene.views.views[0].cam_from_world, 0);
  // Looking away from the assembly.
  const Rigid3 away = Rigid3::LookAt({0, 0, 500}, {0, 0, 1000}, {0, 1, 0});
  EXPECT_EQ(EstimatePoseModelPnp(captured, scene.camera, away, scene.raycaster).stop, ModelPnpStop::kEmptyRender);
  const Camera telecentric = Camera::Telecentric(1280, 960, 5, 5, 639.5, 479.5);
  const ModelPnpResult result =
      EstimatePoseModelPnp(captured, telecentric, scene.views.views[0].cam_from_world, scene.raycaster);
  EXPECT_FALSE(result.success);
  EXPECT_EQ(result.stop, ModelPnpStop::kUnsupportedCamera);
}

TEST(ModelPnpTest, OptionsCheckNamesTheField) {
  ModelPnpOptions options;
  options.ratio = 1.5;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "ratio");
  }
  for (auto [field, bad] : std::vector<std::pair<std::string, std::function<void(ModelPnpOptions*)>>>{
           {"akaze_scale", [](ModelPnpOptions* o) { o->akaze_scale = 0; }},
           {"track_cell_px", [](ModelPnpOptions* o) { o->track_cell_px = 2; }},
           {"track_pyramid_levels", [](ModelPnpOptions* o) { o->track_pyramid_levels = -1; }},
           {"converged_px", [](ModelPnpOptions* o) { o->converged_px = -1; }},
           {"refine_patch_radius_px", [](ModelPnpOptions* o) { o->refine_patch_radius_px = 0; }}}) {
    options = {};
    bad(&options);
    try {
      options.Check();
      ADD_FAILURE() << field;
    } catch (const InputError& error) {
      EXPECT_EQ(error.key(), field);
    }
  }
  // The paper's rounds can keep AKAZE's positions.
  options = {};
  options.method = ModelPnpMethod::kRenderRounds;
  options.refine_patch_radius_px = 0;
  EXPECT_NO_THROW(options.Check());
  EXPECT_EQ(ParseModelPnpMethod("render_rounds"), ModelPnpMethod::kRenderRounds);
  EXPECT_EQ(ParseModelPnpMethod(ToString(ModelPnpMethod::kKeyframe)), ModelPnpMethod::kKeyframe);
  EXPECT_THROW(ParseModelPnpMethod("fast"), InputError);
  options = {};
  options.akaze.octaves = 0;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "akaze.octaves");
  }
}

// --- Rectification -----------------------------------------------------------------

TEST(RectifiedTargetTest, CancelsAConstantErrorInTheWorldOrTheCameraFrame) {
  const Rigid3 planned = Rigid3::LookAt({100, -50, 300}, {0, 0, 0}, {0, 0, 1}).Inverse();  // world_from_cam
  const Rigid3 error(Eigen::AngleAxisd(0.8 * kDeg, Eigen::Vector3d(0.3, 1, -0.2).normalized()).toRotationMatrix(),
                     Eigen::Vector3d(12, -7, 15));
  // World-frame error: reached = E * commanded.
  {
    const Rigid3 reached = error * planned;
    const Rigid3 command = RectifiedTarget(planned, reached);
    const Rigid3 reached_again = error * command;
    EXPECT_LT(reached_again.TranslationDistanceTo(planned), 1e-9);
    EXPECT_LT(reached_again.RotationAngleTo(planned), 1e-12);
  }
  // Camera-frame error: reached = commanded * E.
  {
    const Rigid3 reached = planned * error;
    const Rigid3 reached_again = RectifiedTarget(planned, reached) * error;
    EXPECT_LT(reached_again.TranslationDistanceTo(planned), 1e-9);
    EXPECT_LT(reached_again.RotationAngleTo(planned), 1e-12);
  }
  // Both sides (L * commanded * R): exact to second order (22 mm x 1 deg ~ 0.4 mm).
  {
    const Rigid3 left = Rigid3::Translation({15, -10, 12});
    const Rigid3 right = Rigid3::AxisAngle(Eigen::Vector3d(0.2, 0.9, 0.4).normalized(), 1.0 * kDeg);
    const Rigid3 reached = left * planned * right;
    const Rigid3 reached_again = left * RectifiedTarget(planned, reached) * right;
    EXPECT_LT(reached_again.TranslationDistanceTo(planned), 0.5);
    EXPECT_LT(reached_again.RotationAngleTo(planned), 1e-9);  // rotations of a translation and a turn commute
  }
  // The same formula on cam_from_world poses.
  {
    const Rigid3 reached = error * planned;
    const Rigid3 command_cam_from_world = RectifiedTarget(planned.Inverse(), reached.Inverse());
    EXPECT_LT((error * command_cam_from_world.Inverse()).TranslationDistanceTo(planned), 1e-9);
  }
}

TEST(RectifiedTargetTest, ShrinksTheSimulatedArmsError) {
  const SimPositioner arm(PositionerErrorOptions{});
  const SampleScene& scene = Scene();
  for (std::size_t v = 0; v < scene.views.views.size(); ++v) {
    const Rigid3 planned = scene.views.views[v].cam_from_world.Inverse();  // world_from_cam
    const Rigid3 reached = arm.Reach(planned);
    const double before = reached.TranslationDistanceTo(planned);
    const Rigid3 reached_again = arm.Reach(RectifiedTarget(planned, reached));
    const double after = reached_again.TranslationDistanceTo(planned);
    std::printf("view %zu: arm error %.2f mm -> %.3f mm, %.3f -> %.4f deg\n", v, before, after,
                reached.RotationAngleTo(planned) / kDeg, reached_again.RotationAngleTo(planned) / kDeg);
    EXPECT_GT(before, 9.0);
    EXPECT_LT(after, 0.15 * before);
    EXPECT_LT(reached_again.RotationAngleTo(planned), 0.5 * reached.RotationAngleTo(planned));
  }
}

// The two-domain loop of §4.2 on the simulated arm: capture where the arm went, estimate
// it by model-based PnP, command the rectified target, capture again, estimate again.
TEST(RectifiedTargetTest, TwoDomainRectificationOnTheSimulatedArm) {
  const SampleScene& scene = Scene();
  const SimPositioner arm(PositionerErrorOptions{});
  for (std::size_t v = 0; v < scene.views.views.size(); ++v) {
    const Rigid3& planned = scene.views.views[v].cam_from_world;
    const Rigid3 first = arm.Reach(planned.Inverse()).Inverse();  // cam_from_world where it went
    const ModelPnpResult estimate1 =
        EstimatePoseModelPnp(scene.sim_camera.Capture(first, 2 * v), scene.camera, planned, scene.raycaster);
    ASSERT_TRUE(estimate1.success) << ToString(estimate1.stop) << " " << estimate1.message;
    EXPECT_LT(CentreErrorMm(estimate1.cam_from_world, first), 0.5);
    const Rigid3 command = RectifiedTarget(planned.Inverse(), estimate1.cam_from_world.Inverse());
    const Rigid3 second = arm.Reach(command).Inverse();
    const ModelPnpResult estimate2 =
        EstimatePoseModelPnp(scene.sim_camera.Capture(second, 2 * v + 1), scene.camera, planned, scene.raycaster);
    ASSERT_TRUE(estimate2.success) << ToString(estimate2.stop) << " " << estimate2.message;
    // Physical domain: the second capture is much nearer the plan; digital domain: its
    // estimate is the reference pose.
    const MaskError mask_planned = PartMaskErrorAtPose(scene.raycaster, scene.camera, planned,
                                                       Render(scene.raycaster, scene.camera, second).part_id);
    const MaskError mask_estimated = PartMaskErrorAtPose(scene.raycaster, scene.camera, estimate2.cam_from_world,
                                                         Render(scene.raycaster, scene.camera, second).part_id);
    std::printf("view %zu: first %.2f mm off plan, second %.2f mm; estimate %.3f mm; mask error %.4f (plan) %.5f (estimate)\n",
                v, CentreErrorMm(first, planned), CentreErrorMm(second, planned),
                CentreErrorMm(estimate2.cam_from_world, second), mask_planned.error, mask_estimated.error);
    EXPECT_LT(CentreErrorMm(second, planned), 0.25 * CentreErrorMm(first, planned));
    EXPECT_LT(CentreErrorMm(estimate2.cam_from_world, second), 0.5);
    EXPECT_LT(AngleErrorDeg(estimate2.cam_from_world, second), 0.05);
    EXPECT_LT(mask_estimated.error, mask_planned.error);
    EXPECT_LT(mask_estimated.error, 0.002);
  }
}

// --- Mask error ---------------------------------------------------------------------

TEST(MaskErrorTest, PartMasks) {
  cv::Mat a(4, 4, CV_32S, cv::Scalar(-1)), b(4, 4, CV_32S, cv::Scalar(-1));
  EXPECT_EQ(PartMaskError(a, b).error, 0.0);
  EXPECT_EQ(PartMaskError(a, b).denominator, 0);
  a(cv::Rect(0, 0, 2, 2)) = 1;  // 4 pixels of part 1
  b(cv::Rect(1, 0, 2, 2)) = 1;  // shifted by one: union 6, unmatched 4
  const MaskError error = PartMaskError(a, b);
  EXPECT_EQ(error.denominator, 6);
  EXPECT_EQ(error.unmatched, 4);
  b(cv::Rect(1, 0, 1, 2)) = 2;  // overlap with another part: unmatched too
  EXPECT_EQ(PartMaskError(a, b).unmatched, 4 + 2 - 0);
}

TEST(MaskErrorTest, GrowsWithThePoseError) {
  const SampleScene& scene = Scene();
  const Rigid3& exact = scene.views.views[0].cam_from_world;
  const cv::Mat reference = Render(scene.raycaster, scene.camera, exact).part_id;
  EXPECT_EQ(PartMaskErrorAtPose(scene.raycaster, scene.camera, exact, reference).unmatched, 0);
  const double small = PartMaskErrorAtPose(scene.raycaster, scene.camera, Perturb(exact, 1, 0.1, 1), reference).error;
  const double large = PartMaskErrorAtPose(scene.raycaster, scene.camera, Perturb(exact, 10, 1, 1), reference).error;
  EXPECT_GT(small, 0.0);
  EXPECT_GT(large, 2 * small);
  // The paper's grey-level form: a capture against its own render is nearly all matched.
  const cv::Mat captured = scene.sim_camera.Capture(exact, 0);
  const cv::Mat rendered = Render(scene.raycaster, scene.camera, exact).shaded;
  const double grey_exact = GreyMaskError(captured, rendered).error;
  const double grey_off =
      GreyMaskError(captured, Render(scene.raycaster, scene.camera, Perturb(exact, 10, 1, 1)).shaded).error;
  EXPECT_LT(grey_exact, 0.002);
  EXPECT_GT(grey_off, 10 * grey_exact + 0.01);
}

}  // namespace
}  // namespace cadinspect
