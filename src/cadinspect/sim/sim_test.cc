// The simulated station: sample models, the true scene, the camera's sensor model, the
// robot's error model and whole datasets written and read back.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <set>

#include <cmath>
#include <numbers>

#include "cadinspect/io/dataset.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/sim_positioner.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/parallel.h"

namespace cadinspect {
namespace {

using testing::TempDir;

TEST(SampleModelsTest, DeterministicAndDifferentPerSeed) {
  const Assembly a = MakeSampleAssembly({});
  const Assembly b = MakeSampleAssembly({});
  SampleAssemblyOptions other;
  other.seed = 2;
  const Assembly c = MakeSampleAssembly(other);
  ASSERT_EQ(a.parts.size(), b.parts.size());
  bool any_different = false;
  for (std::size_t i = 0; i < a.parts.size(); ++i) {
    EXPECT_EQ(a.parts[i].name, b.parts[i].name);
    EXPECT_EQ(a.parts[i].world_from_part.matrix(), b.parts[i].world_from_part.matrix());
    EXPECT_EQ(a.parts[i].mesh->vertices(), b.parts[i].mesh->vertices());
    if (i < c.parts.size() && (a.parts[i].name != c.parts[i].name ||
                               a.parts[i].world_from_part.matrix() != c.parts[i].world_from_part.matrix()))
      any_different = true;
  }
  EXPECT_TRUE(any_different);
}

TEST(SampleModelsTest, ElementsAreClosedSolidsOnThePlateWithoutOverlap) {
  SampleAssemblyOptions options;
  options.elements = 10;
  const Assembly assembly = MakeSampleAssembly(options);
  EXPECT_EQ(assembly.InspectedPartIndices().size(), 10u);
  // Every kind appears among the first five elements.
  std::set<ElementKind> kinds;
  std::vector<Eigen::AlignedBox3d> boxes;
  for (int index : assembly.InspectedPartIndices()) {
    const Part& part = assembly.parts[static_cast<std::size_t>(index)];
    ElementKind kind;
    ASSERT_TRUE(ElementKindFromPartName(part.name, &kind)) << part.name;
    kinds.insert(kind);
    EXPECT_GT(part.mesh->SignedVolume(), 0) << part.name;
    Eigen::AlignedBox3d box;
    for (const auto& v : part.mesh->vertices()) box.extend(part.world_from_part * v.cast<double>());
    EXPECT_NEAR(box.min().z(), 0.0, 1e-4) << part.name << " stands on the plate top (z = 0)";
    for (const auto& other : boxes) EXPECT_FALSE(box.intersects(other)) << part.name << " overlaps another element";
    boxes.push_back(box);
  }
  EXPECT_EQ(kinds.size(), 5u);
  EXPECT_GE(assembly.FindPart("base_plate"), 0);
  EXPECT_FALSE(assembly.GetPart("base_plate").inspect);
  EXPECT_FALSE(assembly.GetPart("rib_1").inspect);
}

TEST(SampleModelsTest, WrongVariantDiffersVisibly) {
  for (auto kind : {ElementKind::kLBracket, ElementKind::kUBracket, ElementKind::kBolt, ElementKind::kClip,
                    ElementKind::kStandoff}) {
    const auto nominal = MakeElementMesh(kind, 0);
    const auto wrong = MakeElementMesh(kind, 1);
    const double dz = nominal->bounding_box().max().z() - wrong->bounding_box().max().z();
    EXPECT_GT(dz, 3.0) << ToString(kind) << ": the wrong part is visibly lower";
  }
}

TEST(SampleModelsTest, RejectsBadOptions) {
  SampleAssemblyOptions options;
  options.elements = 20;
  EXPECT_THROW(MakeSampleAssembly(options), InputError);
}

TEST(TrueSceneTest, AppliesDefects) {
  const Assembly nominal = MakeSampleAssembly({});
  const auto indices = nominal.InspectedPartIndices();
  const std::string missing = nominal.parts[static_cast<std::size_t>(indices[0])].name;
  const std::string moved = nominal.parts[static_cast<std::size_t>(indices[1])].name;
  const std::string wrong = nominal.parts[static_cast<std::size_t>(indices[2])].name;
  const auto defects = ParseDefectList({missing + ":missing", moved + ":moved:6,0,0", wrong + ":wrong"}, nominal);
  const TrueScene scene = MakeTrueScene(nominal, defects);
  EXPECT_EQ(scene.assembly.parts.size(), nominal.parts.size() - 1);
  EXPECT_LT(scene.assembly.FindPart(missing), 0);
  const Eigen::Vector3d shift = scene.assembly.GetPart(moved).world_from_part.translation() -
                                nominal.GetPart(moved).world_from_part.translation();
  EXPECT_NEAR(shift.norm(), 6.0, 1e-9);
  EXPECT_NE(scene.assembly.GetPart(wrong).mesh.get(), nominal.GetPart(wrong).mesh.get());
  const Truth truth = scene.PartsTruth(nominal);
  EXPECT_EQ(truth.parts.size(), indices.size());
  EXPECT_EQ(truth.parts.at(missing).state, PartState::kMissing);
  EXPECT_EQ(truth.parts.at(moved).state, PartState::kMisplaced);
  EXPECT_EQ(truth.parts.at(wrong).state, PartState::kWrongPart);
  EXPECT_THROW(ParseDefectList({"nope:missing"}, nominal), InputError);
  EXPECT_THROW(ParseDefectList({moved + ":moved:6,0"}, nominal), InputError);
  EXPECT_THROW(MakeTrueScene(nominal, ParseDefectList({"base_plate:missing"}, nominal)), InputError);
}

TEST(TrueSceneTest, RandomDefectsAreDistinctAndSeeded) {
  const Assembly nominal = MakeSampleAssembly({});
  RandomDefectOptions options;
  options.missing = 2;
  options.misplaced = 2;
  options.wrong_part = 2;
  const auto a = MakeRandomDefects(nominal, options);
  const auto b = MakeRandomDefects(nominal, options);
  ASSERT_EQ(a.size(), 6u);
  std::set<std::string> names;
  for (std::size_t i = 0; i < a.size(); ++i) {
    names.insert(a[i].part);
    EXPECT_EQ(a[i].part, b[i].part);
    EXPECT_EQ(a[i].note, b[i].note);
  }
  EXPECT_EQ(names.size(), 6u);
  for (const auto& d : a) {
    if (d.state != PartState::kMisplaced) continue;
    const double shift = d.part_from_moved.translation().norm();
    const double turn = d.part_from_moved.RotationAngleTo(Rigid3()) * 180 / std::numbers::pi;
    EXPECT_TRUE((shift >= 3 && shift <= 10 && turn < 1e-9) || (shift < 1e-9 && turn >= 10 && turn <= 90));
  }
  options.missing = 9;
  EXPECT_THROW(MakeRandomDefects(nominal, options), InputError);
}

TEST(SimCameraTest, SensorNoiseHasItsSigmaAndIsDeterministicAcrossThreads) {
  cv::Mat clean(200, 300, CV_32F, cv::Scalar(0.5));
  SimCameraOptions options;
  options.noise_sigma = 0.02;
  cv::Mat one, two, other_shot;
  {
    ThreadLimit limit(1);
    one = ApplySensor(clean, options, 3);
  }
  two = ApplySensor(clean, options, 3);
  other_shot = ApplySensor(clean, options, 4);
  EXPECT_EQ(cv::countNonZero(one != two), 0);
  EXPECT_GT(cv::countNonZero(one != other_shot), 1000);
  cv::Scalar mean, stddev;
  cv::meanStdDev(one, mean, stddev);
  EXPECT_NEAR(mean[0], 127.5, 0.5);
  // 8-bit quantisation adds 1/12 LSB^2 of variance.
  EXPECT_NEAR(stddev[0], std::sqrt(std::pow(0.02 * 255, 2) + 1.0 / 12), 0.1);
}

TEST(SimCameraTest, VignettingDarkensCorners) {
  cv::Mat clean(101, 101, CV_32F, cv::Scalar(0.8));
  SimCameraOptions options;
  options.noise_sigma = 0;
  options.vignetting = 0.3;
  const cv::Mat out = ApplySensor(clean, options, 0);
  EXPECT_EQ(out.at<std::uint8_t>(50, 50), 204);
  EXPECT_NEAR(out.at<std::uint8_t>(0, 0), 0.8 * 0.7 * 255, 1.0);
}

TEST(SimCameraTest, SeesTheTrueSceneNotTheCad) {
  const Assembly nominal = MakeSampleAssembly({});
  const std::string missing = nominal.parts[static_cast<std::size_t>(nominal.InspectedPartIndices()[0])].name;
  const TrueScene scene = MakeTrueScene(nominal, ParseDefectList({missing + ":missing"}, nominal));
  const Camera camera = DefaultInspectionCamera();
  const ViewSet views = MakeOrbitViews(nominal, camera);
  const Rigid3& pose = views.views[0].cam_from_world;
  SimCameraOptions options;
  options.noise_sigma = 0;
  const cv::Mat captured = SimCamera(scene, camera, options).RenderClean(pose);
  const Raycaster nominal_raycaster(nominal);
  const RenderBuffers expected = Render(nominal_raycaster, camera, pose);
  // Where the nominal render shows the missing part, the capture differs; elsewhere the
  // shaded images agree exactly (same renderer, same lights).
  const cv::Mat where = expected.part_id == nominal.FindPart(missing);
  ASSERT_GT(cv::countNonZero(where), 100);
  cv::Mat difference;
  cv::absdiff(captured, expected.shaded, difference);
  EXPECT_GT(cv::mean(difference, where)[0], 0.02);
  cv::Mat elsewhere = (expected.part_id != nominal.FindPart(missing));
  cv::Mat near_dilated;
  cv::dilate(where, near_dilated, cv::Mat::ones(9, 9, CV_8U));  // its shadow-free neighbourhood
  elsewhere.setTo(0, near_dilated);
  EXPECT_LT(cv::mean(difference, elsewhere)[0], 1e-6);
}

// --- the robot's error model -------------------------------------------------------------

TEST(SimPositionerTest, ErrorStatisticsWithinTheRoboCamProfile) {
  // Many seeded arms, many targets over a 0.6 x 0.6 x 0.4 m workspace looking down.
  int draws = 0, near_pairs = 0;
  double min_error = 1e9, max_error = 0, max_near_difference = 0, max_cosine = 0, min_angle = 1e9, max_angle = 0;
  double sum = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    PositionerErrorOptions options;
    options.seed = seed;
    const SimPositioner arm(options);
    Random random(seed * 31);
    for (int i = 0; i < 100; ++i) {
      const Eigen::Vector3d target(random.Uniform(-300, 300), random.Uniform(-300, 300), random.Uniform(150, 550));
      const Rigid3 world_from_cam = Rigid3::LookAt(target, target - Eigen::Vector3d(random.Uniform(-50, 50), random.Uniform(-50, 50), 400),
                                                   Eigen::Vector3d::UnitY()).Inverse();
      const Rigid3 reached = arm.Reach(world_from_cam);
      const double error = (reached.translation() - world_from_cam.translation()).norm();
      min_error = std::min(min_error, error);
      max_error = std::max(max_error, error);
      sum += error;
      const double angle = reached.RotationAngleTo(world_from_cam) * 180 / std::numbers::pi;
      min_angle = std::min(min_angle, angle);
      max_angle = std::max(max_angle, angle);
      max_cosine = std::max(max_cosine, PaperOrientationCosineDistance(world_from_cam, reached));
      ++draws;
      // A second target within 5 cm gets an error less than 1 cm apart.
      Eigen::Vector3d offset(random.Normal(), random.Normal(), random.Normal());
      offset = offset.normalized() * random.Uniform(1, 50);
      const Rigid3 near = Rigid3::Translation(offset) * world_from_cam;
      const Rigid3 near_reached = arm.Reach(near);
      const Eigen::Vector3d e1 = reached.translation() - world_from_cam.translation();
      const Eigen::Vector3d e2 = near_reached.translation() - near.translation();
      max_near_difference = std::max(max_near_difference, (e1 - e2).norm());
      ++near_pairs;
      // Repeatable: the same target, the same error.
      EXPECT_EQ(arm.Reach(world_from_cam).matrix(), reached.matrix());
    }
  }
  EXPECT_GE(min_error, 9.0 - 1e-9);
  EXPECT_LE(max_error, 22.0 + 1e-9);
  EXPECT_GT(max_error - min_error, 6.0) << "the error varies with the target";
  const double mean = sum / draws;
  EXPECT_GT(mean, 11.0);
  EXPECT_LT(mean, 20.0);
  EXPECT_LT(max_near_difference, 10.0) << "targets < 5 cm apart differ by < 1 cm";
  EXPECT_GE(min_angle, 0.2 - 1e-6);
  EXPECT_LE(max_angle, 1.0 + 1e-6);
  EXPECT_LE(max_cosine, 0.01) << "the paper's orientation cosine distance";
  EXPECT_EQ(near_pairs, 4000);
}

TEST(SimPositionerTest, DifferentArmsDifferentErrors) {
  PositionerErrorOptions a_options, b_options;
  b_options.seed = a_options.seed + 1;
  const SimPositioner a(a_options), b(b_options);
  const Eigen::Vector3d p(10, 20, 300);
  EXPECT_GT((a.TranslationError(p) - b.TranslationError(p)).norm(), 1e-3);
}

// --- whole datasets -------------------------------------------------------------------------

TEST(StationTest, PerturbationHitsTheRequestedReprojectionError) {
  const Assembly nominal = MakeSampleAssembly({});
  const Camera camera = DefaultInspectionCamera();
  const ViewSet views = MakeOrbitViews(nominal, camera);
  for (double wanted : {0.5, 1.5, 3.0}) {
    const Rigid3 believed = PerturbToReprojectionError(nominal, camera, views.views[1].cam_from_world, wanted, 9);
    EXPECT_NEAR(ReprojectionErrorPx(nominal, camera, believed, views.views[1].cam_from_world), wanted, 0.01 * wanted);
  }
}

TEST(StationTest, OrbitViewsSeeTheWholeAssembly) {
  const Assembly nominal = MakeSampleAssembly({});
  const Camera camera = DefaultInspectionCamera();
  const ViewSet views = MakeOrbitViews(nominal, camera);
  const Raycaster raycaster(nominal);
  for (const View& view : views.views) {
    RenderOptions options;
    options.shaded = false;
    const RenderBuffers buffers = Render(raycaster, camera, view.cam_from_world, options);
    // No part touches the image border and the assembly fills a good part of it.
    const cv::Mat mask = buffers.part_id >= 0;
    EXPECT_EQ(cv::countNonZero(mask.row(0)) + cv::countNonZero(mask.row(mask.rows - 1)) +
                  cv::countNonZero(mask.col(0)) + cv::countNonZero(mask.col(mask.cols - 1)),
              0);
    EXPECT_GT(cv::countNonZero(mask), camera.width() * camera.height() / 8);
  }
}

TEST(StationTest, SimulatedDatasetWrittenAndReadBackEqual) {
  TempDir dir;
  const Assembly nominal = MakeSampleAssembly({});
  RandomDefectOptions defects;
  const TrueScene scene = MakeTrueScene(nominal, MakeRandomDefects(nominal, defects));
  OrbitOptions orbit;
  orbit.count = 3;
  const ViewSet planned = MakeOrbitViews(nominal, Camera::Pinhole(320, 240, 450, 450, 159.5, 119.5), orbit);
  for (PoseSource source : {PoseSource::kTracking, PoseSource::kRobot, PoseSource::kRobotTracked}) {
    StationOptions options;
    options.pose_source = source;
    const SimulatedViews simulated = SimulateViews(nominal, scene, planned, options);
    const auto folder = dir.path() / (source == PoseSource::kRobot          ? "robot"
                                      : source == PoseSource::kRobotTracked ? "robot_tracked"
                                                                            : "tracking");
    WriteDataset(folder, nominal, simulated.views, simulated.images, simulated.truth, false);
    DatasetReadOptions read;
    read.read_truth = true;
    const Dataset dataset = ReadDataset(folder, read);
    ASSERT_EQ(dataset.views.views.size(), 3u);
    ASSERT_TRUE(dataset.truth);
    for (std::size_t i = 0; i < 3; ++i) {
      const View& view = dataset.views.views[i];
      EXPECT_EQ(cv::countNonZero(dataset.LoadImage(view) != simulated.images[i]), 0);
      EXPECT_LT((view.cam_from_world.matrix() - simulated.views.views[i].cam_from_world.matrix()).cwiseAbs().maxCoeff(), 1e-12);
      const Rigid3& exact = dataset.truth->cam_from_world.at(view.id);
      // The stored reprojection error is that of the stored poses.
      EXPECT_NEAR(dataset.truth->reprojection_error_px.at(view.id),
                  ReprojectionErrorPx(dataset.assembly, dataset.views.CameraOf(view), view.cam_from_world, exact), 1e-3);
      if (source == PoseSource::kTracking) {
        EXPECT_NEAR(dataset.truth->reprojection_error_px.at(view.id), options.tracking_error_px, 0.02);
        EXPECT_LT((exact.matrix() - planned.views[i].cam_from_world.matrix()).cwiseAbs().maxCoeff(), 1e-12);
      } else if (source == PoseSource::kRobotTracked) {
        // The arm missed the commanded pose by 9..22 mm; the believed pose is the tracked
        // real one, off by the tracking error only.
        EXPECT_NEAR(dataset.truth->reprojection_error_px.at(view.id), options.tracking_error_px, 0.02);
        const double missed =
            (exact.Inverse().translation() - planned.views[i].cam_from_world.Inverse().translation()).norm();
        EXPECT_GE(missed, 9.0 - 1e-6);
        EXPECT_LE(missed, 22.0 + 1e-6);
      } else {
        // believed = commanded; the camera really is 9..22 mm away from it.
        EXPECT_LT((view.cam_from_world.matrix() - planned.views[i].cam_from_world.matrix()).cwiseAbs().maxCoeff(), 1e-12);
        const double offset = (exact.Inverse().translation() - view.cam_from_world.Inverse().translation()).norm();
        EXPECT_GE(offset, 9.0 - 1e-6);
        EXPECT_LE(offset, 22.0 + 1e-6);
      }
    }
    for (const PartDefect& d : scene.defects) EXPECT_EQ(dataset.truth->parts.at(d.part).state, d.state);
    for (std::size_t i = 0; i < dataset.assembly.parts.size(); ++i)
      EXPECT_EQ(dataset.assembly.parts[i].mesh->triangle_count(), nominal.parts[i].mesh->triangle_count());
  }
}

}  // namespace
}  // namespace cadinspect
