#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/localize/detect_parts.h"
#include "cadinspect/sim/depth_camera.h"
#include "cadinspect/sim/table_scene.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

double AngleDeg(const Rigid3& a, const Rigid3& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180.0 / kPi;
}

std::vector<NamedMesh> Meshes(const std::vector<TableModel>& models) {
  std::vector<NamedMesh> out;
  for (const TableModel& m : models) out.push_back({m.name, m.mesh});
  return out;
}

// The depth camera behind the table, 1.1 m from its centre, looking down at 40 degrees.
Rigid3 DepthCamFromWorld() {
  const Eigen::Vector3d eye(0, -850, 700);
  return Rigid3::LookAt(eye, Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ());
}

const ModelDatabase& SampleDatabase() {
  static const ModelDatabase db = BuildModelDatabase(Meshes(LocateSampleModels()));
  return db;
}

PointCloud SceneCloud(const TableScene& scene, std::uint64_t seed, DepthCameraOptions o = {}) {
  o.seed = seed;
  const SimDepthCamera camera(scene.assembly, KinectOneDepthCamera(), o);
  const Rigid3 cam_from_world = DepthCamFromWorld();
  return DepthToCloud(camera.Capture(cam_from_world), camera.camera(), cam_from_world.Inverse());
}

TEST(PointCloudTest, PlaneRemovalLeavesOnlyTheObject) {
  const std::vector<TableModel> models = LocateSampleModels();
  TablePlacement p;
  p.model = 1;
  const TableScene scene = MakeTableScene(models, {p});
  const PointCloud cloud = SceneCloud(scene, 1);
  const PlaneFit plane = FitPlaneRansac(CropToBox(cloud, DetectionOptions{}.crop), PlaneOptions{});
  ASSERT_TRUE(plane.found);
  EXPECT_GT(plane.normal.z(), 0.9999);
  EXPECT_NEAR(plane.offset, 0.0, 1.0);  // the table top is z = 0
  const PointCloud above = AbovePlane(cloud, plane, 6.0);
  ASSERT_GT(above.size(), 200u);
  // Everything left lies on the part (within its box, grown by 3.5 sigma of the noise at
  // this range, 8 mm), nothing on the table.
  Eigen::AlignedBox3d box = models[1].mesh->bounding_box();
  box.min() -= Eigen::Vector3d::Constant(8);
  box.max() += Eigen::Vector3d::Constant(8);
  int outside = 0;
  for (const Eigen::Vector3f& q : above.points) outside += !box.contains(q.cast<double>());
  EXPECT_EQ(outside, 0) << "of " << above.size();
}

TEST(PointCloudTest, ClustersAreSeparatedAndSmallOnesDropped) {
  PointCloud cloud;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      cloud.points.emplace_back(i * 2.0f, j * 2.0f, 0.0f);          // 400 points
      if (i < 15) cloud.points.emplace_back(100 + i * 2.0f, j * 2.0f, 0.0f);  // 300 points, 62 mm away
    }
  for (int i = 0; i < 5; ++i) cloud.points.emplace_back(300.0f + 50 * i, 300.0f, 0.0f);  // lone noise
  ClusterOptions options;
  options.tolerance_mm = 5;
  options.min_points = 10;
  const auto clusters = EuclideanClusters(cloud, options);
  ASSERT_EQ(clusters.size(), 2u);
  EXPECT_EQ(clusters[0].size(), 400u);
  EXPECT_EQ(clusters[1].size(), 300u);
  // Touching blobs (2 mm apart) are one cluster.
  PointCloud touching = cloud;
  for (auto& q : touching.points)
    if (q.x() >= 100 && q.x() < 200) q.x() -= 60;
  EXPECT_EQ(EuclideanClusters(touching, options).size(), 1u);
  options.min_points = 0;
  EXPECT_THROW(options.Check(), InputError);
}

TEST(PointCloudTest, VoxelDownsampleKeepsOnePointPerVoxelEvenOverARoom) {
  // 50 points inside each of 3 voxels of 3 mm, the corners 9 m apart: 27e9 voxels between
  // them, more than PCL's grid indexes (alone it would return all 150 points).
  PointCloud cloud;
  const Eigen::Vector3f corners[] = {{0.5f, 0.5f, 0.5f}, {9000.5f, 9000.5f, 9000.5f}, {4500.5f, 12.5f, 9000.5f}};
  for (const Eigen::Vector3f& c : corners)
    for (int i = 0; i < 50; ++i) cloud.points.push_back(c + Eigen::Vector3f(0.04f * (i % 5), 0.04f * (i / 5 % 5), 0.1f * (i / 25)));
  const PointCloud down = VoxelDownsample(cloud, 3.0);
  ASSERT_EQ(down.size(), 3u);
  for (const Eigen::Vector3f& c : corners) {
    int near = 0;
    for (const Eigen::Vector3f& p : down.points) near += (p - c).norm() < 0.3f;
    EXPECT_EQ(near, 1) << c.transpose();
  }
  // A small cloud: the same voxels as one grid (the 3 x 3 grid points 2 mm apart fall in
  // 2 x 2 voxels of 3 mm).
  PointCloud small;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) small.points.emplace_back(0.5f + 2.0f * i, 0.5f + 2.0f * j, 0.5f);
  EXPECT_EQ(VoxelDownsample(small, 3.0).size(), 4u);
}

// Both implementations of each, ours (the default) and PCL's (SacIaOptions::pcl,
// IcpOptions::pcl).
class RegistrationTest : public ::testing::TestWithParam<bool> {};

TEST_P(RegistrationTest, SacIaAndIcpRecoverAKnownPoseWithinTheirBasin) {
  const bool pcl = GetParam();
  SacIaOptions sac_options;
  sac_options.pcl = pcl;
  IcpOptions icp_options;
  icp_options.pcl = pcl;
  const ModelDatabase& db = SampleDatabase();
  // A view of part A moved by a known pose; SAC-IA from its FPFH and ICP recover it.
  const ModelView& view = db.views[5];
  for (const double angle_deg : {20.0, 90.0, 170.0}) {
    const Rigid3 moved = Rigid3(Eigen::AngleAxisd(angle_deg * kPi / 180, Eigen::Vector3d(0.3, -0.2, 1).normalized()).toRotationMatrix(),
                                Eigen::Vector3d(120, -40, 30));
    const PointCloud target = view.cloud.Transformed(moved);
    const Registration sac = SacIa(view.cloud, view.fpfh, target, view.fpfh, sac_options);
    ASSERT_TRUE(sac.converged) << angle_deg;
    const Registration icp = Icp(view.cloud, target, sac.target_from_source, icp_options);
    EXPECT_LT((icp.target_from_source.translation() - moved.translation()).norm(), 0.5) << angle_deg;
    EXPECT_LT(AngleDeg(icp.target_from_source, moved), 0.5) << angle_deg;
    EXPECT_GT(icp.inlier_fraction, 0.99);
  }
  // ICP alone converges from a small offset, not from a half turn (why SAC-IA comes first).
  const Rigid3 near = Rigid3(Eigen::AngleAxisd(8 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(6, -4, 3));
  const Registration small = Icp(view.cloud, view.cloud.Transformed(near), Rigid3::Identity(), icp_options);
  EXPECT_LT((small.target_from_source.translation() - near.translation()).norm(), 0.5);
  const Rigid3 far = Rigid3(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(0, 0, 0));
  const Registration lost = Icp(view.cloud, view.cloud.Transformed(far), Rigid3::Identity(), icp_options);
  EXPECT_GT(AngleDeg(lost.target_from_source, far), 10.0);
  // Point to point as well (the reverse ICP's), from nearer: its basin is smaller.
  icp_options.point_to_plane = false;
  const Rigid3 nearer = Rigid3(Eigen::AngleAxisd(2 * kPi / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(2, -1, 1));
  const Registration points = Icp(view.cloud, view.cloud.Transformed(nearer), Rigid3::Identity(), icp_options);
  EXPECT_LT((points.target_from_source.translation() - nearer.translation()).norm(), 0.5);
  EXPECT_LT(AngleDeg(points.target_from_source, nearer), 0.5);
}

// Our ICP iterates as PCL's does (nearest pairs within the distance, the same linearised
// point-to-plane step, Kabsch point to point): from the same start both end at the same
// pose, also where that is a wrong local minimum.
TEST(PointCloudTest, OurIcpEndsWherePclsDoes) {
  const ModelView& view = SampleDatabase().views[5];
  for (const bool to_plane : {true, false}) {
    for (const double angle_deg : {4.0, 8.0, 30.0}) {
      const Rigid3 start = Rigid3(Eigen::AngleAxisd(angle_deg * kPi / 180, Eigen::Vector3d(0.2, 0.1, 1).normalized()).toRotationMatrix(),
                                  Eigen::Vector3d(6, -4, 3));
      IcpOptions options;
      options.point_to_plane = to_plane;
      const Registration ours = Icp(view.cloud, view.cloud.Transformed(start), Rigid3::Identity(), options);
      options.pcl = true;
      const Registration pcl = Icp(view.cloud, view.cloud.Transformed(start), Rigid3::Identity(), options);
      EXPECT_LT(ours.target_from_source.TranslationDistanceTo(pcl.target_from_source), 0.05) << to_plane << " " << angle_deg;
      EXPECT_LT(AngleDeg(ours.target_from_source, pcl.target_from_source), 0.05) << to_plane << " " << angle_deg;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(OursAndPcls, RegistrationTest, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& info) { return info.param ? "Pcl" : "Ours"; });

// Our SAC-IA draws from a generator of its own per call: the same seed gives the same
// pose, on any thread, concurrently with other calls; another seed may not.
TEST(PointCloudTest, OurSacIaIsTheSameOnEveryThread) {
  const ModelDatabase& db = SampleDatabase();
  const ModelView& view = db.views[5];
  const Rigid3 moved = Rigid3(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(50, 0, 0));
  const PointCloud target = view.cloud.Transformed(moved);
  SacIaOptions options;
  options.seed = 7;
  const Registration alone = SacIa(view.cloud, view.fpfh, target, view.fpfh, options);
  std::vector<Registration> together(8);
  tbb::parallel_for(std::size_t{0}, together.size(),
                    [&](std::size_t i) { together[i] = SacIa(view.cloud, view.fpfh, target, view.fpfh, options); });
  for (const Registration& r : together) EXPECT_EQ(r.target_from_source.matrix(), alone.target_from_source.matrix());
}

TEST(ModelDatabaseTest, RoundTripAndDamagedFilesAreRefused) {
  const ModelDatabase& db = SampleDatabase();
  EXPECT_EQ(db.models.size(), 2u);
  EXPECT_GT(db.views.size(), 70u);  // 42 icosphere views per model, a few may be empty
  testing::TempDir dir;
  const std::filesystem::path path = dir.path() / "models.db";
  WriteModelDatabase(db, path);
  const ModelDatabase back = ReadModelDatabase(path);
  ASSERT_EQ(back.views.size(), db.views.size());
  for (std::size_t v = 0; v < db.views.size(); v += 17) {
    EXPECT_EQ(back.views[v].model, db.views[v].model);
    ASSERT_EQ(back.views[v].cloud.size(), db.views[v].cloud.size());
    EXPECT_EQ(back.views[v].cloud.points.back(), db.views[v].cloud.points.back());
    EXPECT_EQ(back.views[v].fpfh.back(), db.views[v].fpfh.back());
    EXPECT_EQ(back.views[v].vfh, db.views[v].vfh);
    EXPECT_TRUE(back.views[v].cam_from_model.matrix().isApprox(db.views[v].cam_from_model.matrix(), 1e-12));
  }
  EXPECT_NO_THROW(CheckModels(back, Meshes(LocateSampleModels()), path));
  // Other meshes: refused.
  std::vector<NamedMesh> other = Meshes(LocateSampleModels());
  other[1].mesh = std::make_shared<const Mesh>(MakeBox(Eigen::Vector3d(10, 10, 10), Eigen::Vector3d::Zero()));
  EXPECT_THROW(CheckModels(back, other, path), InputError);
  // A flipped byte, a truncated file, another file: refused with the file's name.
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto write = [&](const std::string& b) {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
  };
  std::string flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x5a;
  write(flipped);
  try {
    ReadModelDatabase(path);
    ADD_FAILURE() << "a damaged database was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("models.db"), std::string::npos) << e.what();
  }
  write(bytes.substr(0, bytes.size() / 3));
  EXPECT_THROW(ReadModelDatabase(path), InputError);
  write("solid cube\n");
  EXPECT_THROW(ReadModelDatabase(path), InputError);
  EXPECT_THROW(ReadModelDatabase(dir.path() / "absent.db"), InputError);
}

// Every model from every side: upright at eight turns and fallen on each of four sides,
// seen by the depth camera; the detection names it and finds its pose.
TEST(DetectPartsTest, RecognisesEveryModelFromEverySide) {
  const std::vector<TableModel> models = LocateSampleModels();
  const ModelDatabase& db = SampleDatabase();
  const Eigen::Vector3d viewpoint = DepthCamFromWorld().Inverse().translation();
  int cases = 0, right = 0, half_turns = 0, unrecognised = 0;
  double worst_mm = 0, worst_deg = 0;
  for (int m = 0; m < 2; ++m)
    for (int k = 0; k < 12; ++k) {
      TablePlacement p;
      p.model = m;
      p.x_mm = -60 + 10 * k;
      p.y_mm = 40 - 7 * k;
      if (k < 8) {
        p.angle_rad = k * kPi / 4 + 0.1;
      } else {
        p.resting = Resting::kFallen;
        p.side = k - 8;
        p.angle_rad = 0.4 * k;
      }
      const TableScene scene = MakeTableScene(models, {p});
      const DetectionResult r = DetectParts(SceneCloud(scene, 10 + k), db, Meshes(models), viewpoint);
      ++cases;
      ASSERT_FALSE(r.objects.empty()) << "model " << m << " case " << k;
      EXPECT_EQ(r.objects.size(), 1u) << "model " << m << " case " << k;
      const DetectedObject& o = r.objects[0];
      const double mm = (o.world_from_object.translation() - scene.world_from_object[0].translation()).norm();
      const double deg = AngleDeg(o.world_from_object, scene.world_from_object[0]);
      std::printf("model %d case %d: %zu objects, %s %s, %.2f mm, %.2f deg (%s)\n", m, k, r.objects.size(), o.recognised ? "recognised" : "NOT",
                  o.name.c_str(), mm, deg, o.message.c_str());
      for (std::size_t i = 1; i < r.objects.size(); ++i)
        std::printf("   also: %s %s, %d points (%s)\n", r.objects[i].recognised ? "recognised" : "NOT", r.objects[i].name.c_str(),
                    r.objects[i].points, r.objects[i].message.c_str());
      // A half turn about the table's normal is what the depth camera cannot tell apart
      // when the features that break the symmetry (part B's ear and notch) hide behind
      // the part; the eye-in-hand camera's top view measures the angle (its own tests).
      const Eigen::Matrix3d relative = scene.world_from_object[0].rotation().transpose() * o.world_from_object.rotation();
      const Eigen::AngleAxisd turn(relative);
      const bool half_turn_about_vertical =
          std::abs(turn.angle() - kPi) < 5 * kPi / 180 &&
          std::abs((scene.world_from_object[0].rotation() * turn.axis()).z()) > 0.99;
      if (!o.recognised) {
        ++unrecognised;  // a clear "not recognised" is an answer; a wrong one is not
        continue;
      }
      EXPECT_EQ(o.model, m) << "case " << k << ": recognised as the wrong model";
      if (o.model != m) continue;
      ++right;
      worst_mm = std::max(worst_mm, mm);
      if (half_turn_about_vertical) {
        ++half_turns;
      } else {
        worst_deg = std::max(worst_deg, deg);
      }
    }
  ::testing::Test::RecordProperty("half_turns", half_turns);
  ::testing::Test::RecordProperty("unrecognised", unrecognised);
  std::printf("%d of %d right, %d not recognised; worst %.2f mm, %.2f deg; %d half turns about the vertical\n", right,
              cases, unrecognised, worst_mm, worst_deg, half_turns);
  // Every answer right, and at least 9 in 10 views answered.
  EXPECT_EQ(right + unrecognised, cases);
  EXPECT_GE(right, 0.9 * cases);
  EXPECT_LT(worst_mm, 5.0);   // the rough stage's target (issue: <= 5 mm)
  EXPECT_LT(worst_deg, 8.0);  // rough: the 2D stage starts from it
}

TEST(DetectPartsTest, AnUnknownObjectIsNotRecognised) {
  std::vector<TableModel> models = LocateSampleModels();
  TableModel can;
  can.name = "can";
  can.mesh = std::make_shared<const Mesh>(MakeCylinder(30, 90, 48));
  models.push_back(can);
  TablePlacement p;
  p.model = 2;
  const TableScene scene = MakeTableScene(models, {p});
  models.pop_back();
  const DetectionResult r = DetectParts(SceneCloud(scene, 3), SampleDatabase(), Meshes(models),
                                        DepthCamFromWorld().Inverse().translation());
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_FALSE(r.objects[0].recognised) << r.objects[0].name << ": " << r.objects[0].message;
  EXPECT_NE(r.objects[0].message.find("not recognised"), std::string::npos);
}

// A box's faces that a sensor above sees (top and four sides), points every 3 mm, its
// footprint centred on (x, y), from height z0 to z1 above the table.
void AddBox(PointCloud* cloud, double x, double y, double side, double z0, double z1) {
  const double h = side / 2;
  for (double a = -h; a <= h; a += 3)
    for (double b = -h; b <= h; b += 3) cloud->points.emplace_back(static_cast<float>(x + a), static_cast<float>(y + b), static_cast<float>(z1));
  for (double z = z0; z <= z1; z += 3)
    for (double a = -h; a <= h; a += 3) {
      cloud->points.emplace_back(static_cast<float>(x + a), static_cast<float>(y - h), static_cast<float>(z));
      cloud->points.emplace_back(static_cast<float>(x + a), static_cast<float>(y + h), static_cast<float>(z));
      cloud->points.emplace_back(static_cast<float>(x - h), static_cast<float>(y + a), static_cast<float>(z));
      cloud->points.emplace_back(static_cast<float>(x + h), static_cast<float>(y + a), static_cast<float>(z));
    }
}

// Issue 19: what cannot be one of the parts is reported unknown, with the reason, and
// never matched: a box 300 mm tall (taller than either model's diameter), one floating
// 100 mm above the table, one standing across the work area's side (the crop box, x up
// to 350 mm). The crop, clusters and table are DetectParts' own.
TEST(DetectPartsTest, WhatCannotBeAPartIsUnknownWithItsReason) {
  PointCloud cloud;
  for (double x = -400; x <= 400; x += 4)
    for (double y = -300; y <= 300; y += 4) cloud.points.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.0f);
  AddBox(&cloud, -200, 0, 60, 7, 300);  // too tall
  AddBox(&cloud, 0, 100, 60, 100, 140);  // floating
  AddBox(&cloud, 345, -100, 60, 7, 50);  // across x = 350
  const DetectionResult r = DetectParts(cloud, SampleDatabase(), Meshes(LocateSampleModels()), Eigen::Vector3d(0, -850, 700));
  ASSERT_EQ(r.objects.size(), 3u);
  std::map<std::string, const DetectedObject*> by_outcome;
  for (const DetectedObject& o : r.objects) {
    EXPECT_FALSE(o.recognised) << o.message;
    EXPECT_EQ(o.model, -1) << o.outcome << ": no model was fitted";
    EXPECT_EQ(o.message.rfind("unknown: " + o.outcome, 0), 0u) << o.message;
    by_outcome[o.outcome] = &o;
  }
  ASSERT_TRUE(by_outcome.count("too tall"));
  EXPECT_NEAR(by_outcome["too tall"]->centroid.x(), -200, 5);
  ASSERT_TRUE(by_outcome.count("floating"));
  EXPECT_NEAR(by_outcome["floating"]->centroid.y(), 100, 5);
  ASSERT_TRUE(by_outcome.count("cut by the work area"));
  EXPECT_GT(by_outcome["cut by the work area"]->centroid.x(), 300);
  // With the gates off, the same clusters are matched (a 60 mm box may then fit a part
  // well enough to be taken for one: what the gates are for); the floating one, fitted or
  // not, does not rest on the table.
  DetectionOptions open;
  open.work_area_edge_mm = 0;
  open.max_float_mm = 0;
  open.max_height_mm = -1;
  const DetectionResult matched = DetectParts(cloud, SampleDatabase(), Meshes(LocateSampleModels()), Eigen::Vector3d(0, -850, 700), open);
  ASSERT_EQ(matched.objects.size(), 3u);
  for (const DetectedObject& o : matched.objects) {
    EXPECT_GE(o.model, 0) << o.message;
    if (std::abs(o.centroid.y() - 100) < 5) {
      EXPECT_FALSE(o.recognised) << o.message;
      EXPECT_TRUE(o.outcome == "not resting" || o.outcome == "poor fit") << o.outcome;
    }
  }
}

// The depth sensor as it is (issue 19: real depth reads 3-13 mm farther, printed plastic
// worst, with holes at edges and flying pixels at steps): the parts read 10 mm farther
// than they are (the table 3 mm), two pixels of every edge lost, a third of the edge
// pixels flying. Each part is still found with its model, on the table, its pose that
// much farther along the line of sight at most and within the stage's 5 mm across it.
TEST(DetectPartsTest, FindsThePartsThroughTheSensorsBiasHolesAndFlyingPixels) {
  const std::vector<TableModel> models = LocateSampleModels();
  RandomTableOptions random;
  random.seed = 11;
  const TableScene scene = MakeTableScene(models, RandomPlacements(models, random));
  DepthCameraOptions real;
  real.bias_mm = 3;
  for (std::size_t p = 1; p < scene.assembly.parts.size(); ++p) real.part_bias_mm[scene.assembly.parts[p].name] = 10;
  real.edge_dropout_px = 2;
  real.flying_pixel_share = 0.33;
  const Eigen::Vector3d viewpoint = DepthCamFromWorld().Inverse().translation();
  const DetectionResult r = DetectParts(SceneCloud(scene, 11, real), SampleDatabase(), Meshes(models), viewpoint);
  for (std::size_t i = 0; i < scene.world_from_object.size(); ++i) {
    const Rigid3& exact = scene.world_from_object[i];
    const DetectedObject* found = nullptr;
    for (const DetectedObject& o : r.objects)
      if (o.recognised && (o.world_from_object.translation() - exact.translation()).norm() < 30) found = &o;
    std::string all;
    for (const DetectedObject& o : r.objects) all += "\n  " + o.outcome + ": " + o.message;
    ASSERT_NE(found, nullptr) << "object " << i << " not found among" << all;
    EXPECT_EQ(found->model, scene.model_of_object[i]) << found->message;
    const Eigen::Vector3d error = found->world_from_object.translation() - exact.translation();
    const Eigen::Vector3d sight = (exact.translation() - viewpoint).normalized();
    EXPECT_LT(std::abs(error.dot(sight)), 10 + 5) << found->message;
    EXPECT_LT((error - error.dot(sight) * sight).norm(), 5) << found->message;
  }
  for (const DetectedObject& o : r.objects) EXPECT_TRUE(o.recognised || o.model < 0 || o.outcome != "recognised");
}

// Free space: a 60 mm box 600 mm in front of the sensor. Where the scene is the box's own
// front face, nothing is seen through it; where the box is absent and the sensor sees a
// wall 300 mm behind, all of it is; a wall in front of it (an occluder) hides it but is
// no evidence against it.
TEST(DetectPartsTest, FreeSpaceSeesThroughAModelThatIsNotThere) {
  Assembly alone;
  alone.name = "box";
  Part part;
  part.name = "box";
  part.mesh = std::make_shared<const Mesh>(MakeCenteredBox(Eigen::Vector3d(60, 60, 60)));
  part.mesh_source = "<box>";
  alone.AddPart(part);
  const Raycaster model(alone);
  const Eigen::Vector3d viewpoint(0, 0, 0);
  const Rigid3 world_from_object = Rigid3::Translation({0, 0, 630});  // its front face at z = 600
  const auto wall = [](double z, double half) {
    PointCloud c;
    for (double x = -half; x <= half; x += 1)
      for (double y = -half; y <= half; y += 1) c.points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    return c;
  };
  EXPECT_LT(SeenThroughShare(model, world_from_object, viewpoint, wall(600, 30), 25, 8), 0.01);   // the box's front face
  EXPECT_LT(SeenThroughShare(model, world_from_object, viewpoint, wall(615, 30), 25, 8), 0.01);   // read 15 mm farther: within the tolerance
  EXPECT_GT(SeenThroughShare(model, world_from_object, viewpoint, wall(900, 60), 25, 8), 0.99);   // through it: not there
  EXPECT_LT(SeenThroughShare(model, world_from_object, viewpoint, wall(400, 60), 25, 8), 0.01);   // an occluder in front
  // A pose 5 mm beside the true one grazes past the outline to the wall behind: the 8 mm
  // margin keeps those pixels out.
  PointCloud beside = wall(600, 30);
  for (const Eigen::Vector3f& p : wall(900, 80).points)
    if (std::abs(p.x()) > 46 || std::abs(p.y()) > 46) beside.points.push_back(p);  // the wall behind, around the box's shadow
  EXPECT_LT(SeenThroughShare(model, Rigid3::Translation({5, 0, 630}), viewpoint, beside, 25, 8), 0.05);
  EXPECT_GT(SeenThroughShare(model, Rigid3::Translation({5, 0, 630}), viewpoint, beside, 25, 0), 0.02);
}

TEST(DetectPartsTest, SameAnswerWhateverTheThreadCount) {
  const std::vector<TableModel> models = LocateSampleModels();
  RandomTableOptions random;
  random.seed = 5;
  const TableScene scene = MakeTableScene(models, RandomPlacements(models, random));
  const PointCloud cloud = SceneCloud(scene, 5);
  const Eigen::Vector3d viewpoint = DepthCamFromWorld().Inverse().translation();
  const auto run = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    return DetectParts(cloud, SampleDatabase(), Meshes(models), viewpoint);
  };
  const DetectionResult one = run(1), two = run(2);
  ASSERT_EQ(one.objects.size(), two.objects.size());
  ASSERT_EQ(one.objects.size(), 2u);
  for (std::size_t i = 0; i < one.objects.size(); ++i) {
    EXPECT_EQ(one.objects[i].model, two.objects[i].model);
    EXPECT_EQ(one.objects[i].world_from_object.matrix(), two.objects[i].world_from_object.matrix());
  }
}

}  // namespace
}  // namespace cadinspect
