#include "cadinspect/locate/locate_scoring.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/geometry/primitives.h"
#include "cadinspect/locate/recorded_scene.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// A w x d x h box mesh centred on its bounding box.
std::shared_ptr<const Mesh> BoxMesh(double w, double d, double h) {
  return std::make_shared<const Mesh>(MakeCenteredBox(Eigen::Vector3d(w, d, h)));
}

TEST(LocateScoringTest, DiameterAndAddSOfAnalyticCases) {
  const auto box = BoxMesh(30, 40, 120);
  // The farthest vertices are opposite corners: sqrt(30^2 + 40^2 + 120^2) = 130.
  EXPECT_NEAR(ModelDiameterMm(*box), 130.0, 1e-4);
  const std::vector<Eigen::Vector3f> points = SampleSurface(*box, 2.0).points;
  const Rigid3 truth = Rigid3::Translation({10, -20, 500});
  EXPECT_NEAR(AddSDistanceMm(points, truth, truth), 0.0, 1e-6);
  // A box turned half a turn about its long axis is itself: no error but the sampling's
  // (the points 2 mm apart land between the unturned ones: about half the spacing).
  const Rigid3 turned = truth * Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), std::numbers::pi);
  EXPECT_LT(AddSDistanceMm(points, turned, truth), 1.5);
  // Moved 10 mm across its 30 mm side: the points on the two faces across the motion (half
  // the area) land 10 mm from the surface, those on the other faces slide along them and
  // only the third beyond the far edge leaves (about 5 mm on average): 5 + 0.5 x 1/3 x 5
  // = 5.8 mm, less where the nearest surface is another face.
  const double moved = AddSDistanceMm(points, truth * Rigid3::Translation({10, 0, 0}), truth);
  EXPECT_GT(moved, 4.0);
  EXPECT_LT(moved, 7.0);
}

TEST(LocateScoringTest, FoundMissedAndFalseRecognitions) {
  const std::vector<NamedMesh> meshes = {{"cube", BoxMesh(85, 85, 85)}, {"bar", BoxMesh(20, 20, 100)}};
  const Rigid3 cube_pose = Rigid3::Translation({0, 0, 500}), bar_pose = Rigid3::Translation({150, 0, 500});
  const std::vector<LocateTruthObject> truth = {{"cube.stl", cube_pose}, {"models/bar.stl", bar_pose}};
  // The cube 3 mm off (under 10 % of its 147 mm diameter); the bar 30 mm off (over 10 %
  // of 102 mm); a cube where there is none.
  const std::vector<LocatedForScoring> located = {{"cube", cube_pose * Rigid3::Translation({3, 0, 0})},
                                                  {"bar", bar_pose * Rigid3::Translation({0, 30, 0})},
                                                  {"cube", Rigid3::Translation({-300, 0, 800})}};
  const LocateScore score = ScoreLocate(truth, located, meshes);
  ASSERT_EQ(score.objects.size(), 2u);
  EXPECT_TRUE(score.objects[0].found);
  EXPECT_EQ(score.objects[0].located, 0);
  EXPECT_NEAR(score.objects[0].diameter_mm, 85 * std::sqrt(3.0), 1e-3);
  EXPECT_FALSE(score.objects[1].found);
  EXPECT_GT(score.objects[1].add_s_mm, 10.2);
  EXPECT_EQ(score.found(), 1);
  EXPECT_EQ(score.false_recognitions, 2);  // the bar 30 mm off matches nothing, nor does the third
  // A model the truth names but nobody gave is an input error.
  EXPECT_THROW(ScoreLocate({{"gear.stl", cube_pose}}, located, meshes), InputError);
}

TEST(LocateScoringTest, TruthFileErrorsNameTheKey) {
  testing::TempDir dir;
  const auto write = [&](const std::string& text) {
    const std::filesystem::path path = dir.path() / "truth.json";
    std::ofstream(path) << text;
    return path;
  };
  EXPECT_THROW(ReadLocateTruth(write(R"({"format": "cadinspect.other/1", "objects": []})")), InputError);
  try {
    ReadLocateTruth(write(R"({"format": "cadinspect.locate_truth/1", "objects": [{"model": "a.stl"}]})"));
    ADD_FAILURE() << "a pose-less object was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cam_from_object"), std::string::npos) << e.what();
  }
  const auto objects = ReadLocateTruth(write(
      R"({"format": "cadinspect.locate_truth/1", "objects": [{"model": "a.stl", "cam_from_object": [1,0,0,1, 0,1,0,2, 0,0,1,3, 0,0,0,1]}]})"));
  ASSERT_EQ(objects.size(), 1u);
  EXPECT_EQ(TruthModelName(objects[0].model), "a");
  EXPECT_NEAR(objects[0].sensor_from_object.translation().z(), 3.0, 1e-12);
}

// Issue 19 on the real depth frames of ../shared/data/locate-real-dev (ViSP's RGB-D
// sequence: an 85 mm cube and a printed dragon among a stomach model, a keyboard, a
// notebook, a monitor and a marker board): each modelled object found within ADD-S of 10
// % of its diameter, nothing else recognised as a model. As `cadinspect locate --depth
// --intrinsics --model cube.stl --model dragon.stl` runs it, without the sensor's pose.
TEST(LocateScoringTest, RealDepthFramesFindTheCubeAndTheDragonAndNothingElse) {
  CADINSPECT_REQUIRE_SHARED("locate-real-dev");
  const std::filesystem::path root = testing::SharedData("locate-real-dev");
  int scenes = 0;
  for (const auto& entry : std::filesystem::directory_iterator(root)) {
    const std::filesystem::path scene = entry.path();
    if (!std::filesystem::exists(scene / "truth.json") || !std::filesystem::exists(scene / "depth.png")) continue;
    SCOPED_TRACE(scene.string());
    ++scenes;
    std::vector<NamedMesh> meshes;
    for (const auto& file : std::filesystem::directory_iterator(scene))
      if (file.path().extension() == ".stl") meshes.push_back({file.path().stem().string(), ReadMesh(file.path())});
    std::sort(meshes.begin(), meshes.end(), [](const NamedMesh& a, const NamedMesh& b) { return a.name < b.name; });
    const ModelDatabase database = BuildModelDatabase(meshes);
    const DepthCameraFile sensor = ReadDepthCameraJson(scene / "camera.json");
    const RecordedLocateResult r =
        LocateInRecordedScene(ReadDepthPng(scene / "depth.png", sensor), std::nullopt, database, meshes);
    ASSERT_TRUE(r.table.found) << r.table.message;
    std::vector<LocatedForScoring> located;
    for (std::size_t i = 0; i < r.detection.objects.size(); ++i) {
      const DetectedObject& d = r.detection.objects[i];
      if (d.recognised) located.push_back({d.name, r.sensor_from_object[i]});
      // Every cluster has its outcome and a reason.
      EXPECT_FALSE(d.outcome.empty());
      EXPECT_FALSE(d.message.empty());
    }
    const LocateScore score = ScoreLocate(ReadLocateTruth(scene / "truth.json"), located, meshes);
    for (const ScoredObject& o : score.objects)
      EXPECT_TRUE(o.found) << o.model << ": ADD-S " << o.add_s_mm << " mm of " << o.diameter_mm << " mm";
    EXPECT_EQ(score.false_recognitions, 0);
  }
  EXPECT_GT(scenes, 0) << "no scene in " << root;
}

}  // namespace
}  // namespace cadinspect
