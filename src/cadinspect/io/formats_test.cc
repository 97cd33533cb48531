// FORMATS.md: round trips of every file, and rejection of malformed files with errors
// that name the file and the key.
#include <gtest/gtest.h>

#include <fstream>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/dataset.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

// Expects an InputError whose message names the file and the key.
template <typename F>
void ExpectInputError(F&& f, const std::string& file_part, const std::string& key_part) {
  try {
    f();
    FAIL() << "expected an InputError naming " << file_part << " and " << key_part;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(file_part), std::string::npos) << e.what();
    EXPECT_NE(e.key().find(key_part), std::string::npos) << "key was '" << e.key() << "': " << e.what();
  }
}

Assembly TwoPartAssembly() {
  Assembly assembly;
  assembly.name = "two";
  auto box = std::make_shared<const Mesh>(MakeCenteredBox({10, 20, 30}));
  Part a;
  a.name = "base";
  a.mesh = box;
  a.mesh_source = "box.stl";
  assembly.AddPart(a);
  Part b = a;
  b.name = "bracket_1";
  b.inspect = true;
  b.world_from_part = Rigid3(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix(),
                             Eigen::Vector3d(120, -40, 5.5));
  b.material.albedo = 0.33;
  assembly.AddPart(b);
  return assembly;
}

ViewSet SomeViews() {
  ViewSet set;
  set.cameras["inspection"] = Camera::Pinhole(64, 48, 80, 81, 31.5, 23.5, {-0.1, 0.01, 1e-3, -2e-3, 0});
  set.cameras["tele"] = Camera::Telecentric(32, 24, 2.5, 2.5, 15.5, 11.5);
  View v;
  v.id = "v00";
  v.camera = "inspection";
  v.image = "images/v00.png";
  v.cam_from_world = Rigid3::LookAt({100, 50, 300}, {0, 0, 0}, {0, 0, 1});
  set.views.push_back(v);
  v.id = "t00";
  v.camera = "tele";
  v.image = "images/t00.png";
  v.cam_from_world = Rigid3::LookAt({0, 0, 300}, {0, 0, 0}, {0, 1, 0});
  set.views.push_back(v);
  return set;
}

std::vector<cv::Mat> ImagesFor(const ViewSet& set) {
  std::vector<cv::Mat> images;
  for (const View& view : set.views) {
    const Camera& camera = set.CameraOf(view);
    cv::Mat image(camera.height(), camera.width(), CV_8U);
    cv::randu(image, 0, 255);
    images.push_back(image);
  }
  return images;
}

void ExpectPoseEqual(const Rigid3& a, const Rigid3& b) {
  EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(FormatsTest, DatasetRoundTripIsEqual) {
  TempDir dir;
  const Assembly assembly = TwoPartAssembly();
  const ViewSet views = SomeViews();
  const std::vector<cv::Mat> images = ImagesFor(views);
  Truth truth;
  truth.parts["bracket_1"] = {PartState::kMisplaced, "moved 6 mm along +x"};
  truth.cam_from_world["v00"] = views.views[0].cam_from_world;
  truth.reprojection_error_px["v00"] = 1.25;
  WriteDataset(dir.path() / "ds", assembly, views, images, truth, false);

  DatasetReadOptions options;
  options.read_truth = true;
  const Dataset read = ReadDataset(dir.path() / "ds", options);
  ASSERT_EQ(read.assembly.parts.size(), 2u);
  EXPECT_EQ(read.assembly.name, "two");
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(read.assembly.parts[i].name, assembly.parts[i].name);
    EXPECT_EQ(read.assembly.parts[i].inspect, assembly.parts[i].inspect);
    ExpectPoseEqual(read.assembly.parts[i].world_from_part, assembly.parts[i].world_from_part);
    EXPECT_EQ(read.assembly.parts[i].mesh->triangle_count(), 12u);
    EXPECT_NEAR(read.assembly.parts[i].mesh->area(), assembly.parts[i].mesh->area(), 1e-3);
  }
  // Parts that share a mesh share it again after reading (one file, one Mesh).
  EXPECT_EQ(read.assembly.parts[0].mesh.get(), read.assembly.parts[1].mesh.get());
  EXPECT_DOUBLE_EQ(read.assembly.parts[1].material.albedo, 0.33);
  ASSERT_EQ(read.views.views.size(), 2u);
  EXPECT_EQ(read.views.cameras.at("inspection"), views.cameras.at("inspection"));
  EXPECT_EQ(read.views.cameras.at("tele"), views.cameras.at("tele"));
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(read.views.views[i].id, views.views[i].id);
    EXPECT_EQ(read.views.views[i].image, views.views[i].image);
    ExpectPoseEqual(read.views.views[i].cam_from_world, views.views[i].cam_from_world);
    const cv::Mat image = read.LoadImage(read.views.views[i]);
    EXPECT_EQ(cv::countNonZero(image != images[i]), 0);
  }
  ASSERT_TRUE(read.truth.has_value());
  EXPECT_EQ(read.truth->parts.at("bracket_1").state, PartState::kMisplaced);
  EXPECT_EQ(read.truth->parts.at("bracket_1").note, "moved 6 mm along +x");
  ExpectPoseEqual(read.truth->cam_from_world.at("v00"), views.views[0].cam_from_world);
  EXPECT_DOUBLE_EQ(read.truth->reprojection_error_px.at("v00"), 1.25);
}

TEST(FormatsTest, WriteDatasetRefusesToOverwriteWithoutAsking) {
  TempDir dir;
  const fs::path folder = dir.path() / "ds";
  WriteText(folder / "precious.txt", "user data");
  const ViewSet views = SomeViews();
  EXPECT_THROW(WriteDataset(folder, TwoPartAssembly(), views, ImagesFor(views), std::nullopt, false), InputError);
  EXPECT_TRUE(fs::exists(folder / "precious.txt"));
  WriteDataset(folder, TwoPartAssembly(), views, ImagesFor(views), std::nullopt, true);
  EXPECT_FALSE(fs::exists(folder / "precious.txt"));
  EXPECT_TRUE(fs::exists(folder / "views.json"));
  // Nothing is left of the staging folder.
  for (const auto& entry : fs::directory_iterator(dir.path()))
    EXPECT_EQ(entry.path().filename().string().find(".writing"), std::string::npos);
}

// The three forms a camera file takes: a bare camera block, calibrate's camera.json and a
// views.json; and the bracketed view ids both ways.
TEST(FormatsTest, CameraFilesAndBracketedViewIds) {
  testing::TempDir dir;
  const Camera camera = Camera::Pinhole(640, 480, 500, 501, 319.5, 239.5, {-0.1, 0.02, 0, 0, 0});
  WriteJsonFile(dir.path() / "bare.json", CameraToJson(camera));
  WriteJsonFile(dir.path() / "calibrated.json",
                Json{{"format", kCameraCalibrationFormat}, {"camera", CameraToJson(camera)}, {"rms_px", 0.1}});
  ViewSet views;
  views.cameras["a"] = camera;
  views.cameras["b"] = Camera::Pinhole(320, 240, 250, 250, 159.5, 119.5);
  WriteJsonFile(dir.path() / "views.json", ViewsToJson(views));
  EXPECT_EQ(ReadCameraFile(dir.path() / "bare.json"), camera);
  EXPECT_EQ(ReadCameraFile(dir.path() / "calibrated.json"), camera);
  EXPECT_EQ(ReadCameraFile(dir.path() / "views.json", "a"), camera);
  testing::ExpectInputErrorKey([&] { ReadCameraFile(dir.path() / "views.json"); }, "cameras");
  testing::ExpectInputErrorKey([&] { ReadCameraFile(dir.path() / "views.json", "c"); }, "cameras.c");
  EXPECT_EQ(BracketedViewId("v03", 0, 1), "v03");
  EXPECT_EQ(BracketedViewId("v03", 1, 3), "v03_e2");
  EXPECT_EQ(BracketBase(BracketedViewId("v03", 1, 3)), "v03");
  EXPECT_EQ(BracketBase("frame_0005"), "");
  EXPECT_EQ(BracketBase("v03_e"), "");
  EXPECT_EQ(BracketBase("_e2"), "");
}

TEST(FormatsTest, ReadsTheFormatsMdExamples) {
  TempDir dir;
  WriteText(dir.path() / "views.json", R"({
  "format": "cadinspect.views/1",
  "cameras": {"inspection": {"model": "pinhole", "width": 1280, "height": 960,
      "fx": 1800.0, "fy": 1800.0, "cx": 639.5, "cy": 479.5, "distortion": [0, 0, 0, 0, 0]}},
  "views": [{"id": "v00", "camera": "inspection", "image": "images/v00.png",
      "cam_from_world": [1,0,0,0, 0,-1,0,0, 0,0,-1,600, 0,0,0,1], "extra_key": 7}]
})");
  const ViewSet views = ReadViewsJson(dir.path() / "views.json");
  ASSERT_EQ(views.views.size(), 1u);
  EXPECT_DOUBLE_EQ(views.views[0].cam_from_world.translation().z(), 600);
  EXPECT_DOUBLE_EQ(views.views[0].cam_from_world.rotation()(1, 1), -1);
  EXPECT_EQ(views.cameras.at("inspection").width(), 1280);

  WriteText(dir.path() / "truth.json", R"({"format": "cadinspect.truth/1",
    "parts": {"bracket_1": {"state": "present"}, "bracket_2": {"state": "missing"},
              "clip_1": {"state": "misplaced", "note": "moved 6 mm along +x"},
              "bolt_3": {"state": "wrong_part", "note": "a shorter bolt"}},
    "cam_from_world": {"v00": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]},
    "reprojection_error_px": {"v00": 1.2}})");
  const Truth truth = ReadTruthJson(dir.path() / "truth.json");
  EXPECT_EQ(truth.parts.size(), 4u);
  EXPECT_EQ(truth.parts.at("bolt_3").state, PartState::kWrongPart);
  EXPECT_TRUE(IsDefective(truth.parts.at("bracket_2").state));
  EXPECT_FALSE(IsDefective(truth.parts.at("bracket_1").state));
}

// --- rejection ---------------------------------------------------------------------

class MalformedAssemblyTest : public ::testing::Test {
 protected:
  void SetUp() override { WriteStlBinary(MakeCenteredBox({1, 1, 1}), dir_.path() / "meshes" / "box.stl"); }
  fs::path Write(const std::string& parts_json) {
    const fs::path path = dir_.path() / "assembly.json";
    WriteText(path, R"({"format": "cadinspect.assembly/1", "name": "a", "units": "mm", "parts": )" + parts_json + "}");
    return path;
  }
  TempDir dir_;
};

TEST_F(MalformedAssemblyTest, Valid) {
  const Assembly a = ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])"));
  EXPECT_EQ(a.parts.size(), 1u);
}

TEST_F(MalformedAssemblyTest, BadJson) {
  const fs::path path = dir_.path() / "assembly.json";
  WriteText(path, R"({"format": "cadinspect.assembly/1", "parts": [ )");
  ExpectInputError([&] { ReadAssemblyJson(path); }, "assembly.json", "");
}

TEST_F(MalformedAssemblyTest, NonOrthonormalRotation) {
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0.01,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].world_from_part");
}

TEST_F(MalformedAssemblyTest, ReflectionAndBadLastRow) {
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].world_from_part");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].world_from_part");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0], "inspect": true}])")); },
                   "assembly.json", "parts[0].world_from_part");
}

TEST_F(MalformedAssemblyTest, PathLeavingTheFolder) {
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "../box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].mesh");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "/etc/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].mesh");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/../../x.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].mesh");
}

TEST_F(MalformedAssemblyTest, MissingKeyAndWrongType) {
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}])")); },
                   "assembly.json", "parts[0].inspect");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": "yes"}])")); },
                   "assembly.json", "parts[0].inspect");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"({"p": 1})")); }, "assembly.json", "parts");
}

TEST_F(MalformedAssemblyTest, DuplicateOrInvalidNames) {
  const std::string part = R"({"name": "p", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true})";
  ExpectInputError([&] { ReadAssemblyJson(Write("[" + part + "," + part + "]")); }, "assembly.json", "parts[1].name");
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "a b", "mesh": "meshes/box.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "assembly.json", "parts[0].name");
}

TEST_F(MalformedAssemblyTest, UnreadableMeshNamesPartAndFile) {
  WriteText(dir_.path() / "meshes" / "bad.stl", "this is not an STL file at all");
  try {
    ReadAssemblyJson(Write(R"([{"name": "bracket_7", "mesh": "meshes/bad.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])"));
    FAIL();
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bracket_7"), std::string::npos) << what;
    EXPECT_NE(what.find("bad.stl"), std::string::npos) << what;
    EXPECT_EQ(e.key(), "parts[0].mesh");
  }
  ExpectInputError([&] { ReadAssemblyJson(Write(R"([{"name": "p", "mesh": "meshes/none.stl",
      "world_from_part": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "inspect": true}])")); },
                   "none.stl", "parts[0].mesh");
}

TEST_F(MalformedAssemblyTest, WrongFormatAndUnits) {
  const fs::path path = dir_.path() / "assembly.json";
  WriteText(path, R"({"format": "cadinspect.assembly/2", "parts": []})");
  ExpectInputError([&] { ReadAssemblyJson(path); }, "assembly.json", "format");
  WriteText(path, R"({"format": "cadinspect.assembly/1", "units": "inch", "parts": []})");
  ExpectInputError([&] { ReadAssemblyJson(path); }, "assembly.json", "units");
}

class MalformedViewsTest : public ::testing::Test {
 protected:
  fs::path Write(const std::string& camera, const std::string& view) {
    const fs::path path = dir_.path() / "views.json";
    WriteText(path, R"({"format": "cadinspect.views/1", "cameras": {"c": )" + camera + R"(}, "views": [)" + view + "]}");
    return path;
  }
  const std::string good_camera_ = R"({"model": "pinhole", "width": 8, "height": 6, "fx": 10,
      "fy": 10, "cx": 3.5, "cy": 2.5, "distortion": [0,0,0,0,0]})";
  const std::string good_view_ = R"({"id": "v00", "camera": "c", "image": "images/v00.png",
      "cam_from_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})";
  TempDir dir_;
};

TEST_F(MalformedViewsTest, Valid) { EXPECT_EQ(ReadViewsJson(Write(good_camera_, good_view_)).views.size(), 1u); }

TEST_F(MalformedViewsTest, BadCamera) {
  ExpectInputError([&] { ReadViewsJson(Write(R"({"model": "fisheye", "width": 8, "height": 6, "fx": 10,
      "fy": 10, "cx": 3.5, "cy": 2.5, "distortion": [0,0,0,0,0]})", good_view_)); }, "views.json", "cameras.c.model");
  ExpectInputError([&] { ReadViewsJson(Write(R"({"model": "pinhole", "width": 8, "height": 6, "fx": -10,
      "fy": 10, "cx": 3.5, "cy": 2.5, "distortion": [0,0,0,0,0]})", good_view_)); }, "views.json", "cameras.c.fx");
  ExpectInputError([&] { ReadViewsJson(Write(R"({"model": "pinhole", "width": 8, "height": 6, "fx": 10,
      "fy": 10, "cx": 3.5, "cy": 2.5, "distortion": [0,0,0,0]})", good_view_)); }, "views.json", "cameras.c.distortion");
  ExpectInputError([&] { ReadViewsJson(Write(R"({"model": "pinhole", "width": 8.5, "height": 6, "fx": 10,
      "fy": 10, "cx": 3.5, "cy": 2.5, "distortion": [0,0,0,0,0]})", good_view_)); }, "views.json", "cameras.c.width");
  ExpectInputError([&] { ReadViewsJson(Write(R"({"model": "telecentric", "width": 8, "height": 6, "fx": 10,
      "fy": 10, "cx": 3.5, "cy": 2.5, "distortion": [0.1,0,0,0,0]})", good_view_)); }, "views.json", "cameras.c.distortion");
}

TEST_F(MalformedViewsTest, BadView) {
  ExpectInputError([&] { ReadViewsJson(Write(good_camera_, R"({"id": "v00", "camera": "nope", "image": "images/v00.png",
      "cam_from_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})")); }, "views.json", "views[0].camera");
  ExpectInputError([&] { ReadViewsJson(Write(good_camera_, R"({"id": "v00", "camera": "c", "image": "../v00.png",
      "cam_from_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})")); }, "views.json", "views[0].image");
  ExpectInputError([&] { ReadViewsJson(Write(good_camera_, R"({"id": "v00", "camera": "c", "image": "images/v00.png",
      "cam_from_world": [1,0,0,0, 0,0.9,0,0, 0,0,1,0, 0,0,0,1]})")); }, "views.json", "views[0].cam_from_world");
  ExpectInputError([&] { ReadViewsJson(Write(good_camera_, R"({"id": "v00", "camera": "c",
      "cam_from_world": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]})")); }, "views.json", "views[0].image");
  ExpectInputError([&] { ReadViewsJson(Write(good_camera_, good_view_ + "," + good_view_)); }, "views.json", "views[1].id");
}

TEST(FormatsTest, WrongImageSizeNamesViewsJsonAndKey) {
  TempDir dir;
  const ViewSet views = SomeViews();
  std::vector<cv::Mat> images = ImagesFor(views);
  WriteDataset(dir.path() / "ds", TwoPartAssembly(), views, images, std::nullopt, false);
  WriteImage(dir.path() / "ds" / "images" / "t00.png", cv::Mat(10, 10, CV_8U, cv::Scalar(5)));
  ExpectInputError([&] { ReadDataset(dir.path() / "ds"); }, "views.json", "views[1].image");
}

TEST(FormatsTest, TruthMustCoverInspectedPartsAndKnownStates) {
  TempDir dir;
  const ViewSet views = SomeViews();
  Truth truth;  // no entry for bracket_1
  WriteDataset(dir.path() / "ds", TwoPartAssembly(), views, ImagesFor(views), truth, false);
  DatasetReadOptions options;
  options.read_truth = true;
  ExpectInputError([&] { ReadDataset(dir.path() / "ds", options); }, "truth.json", "parts.bracket_1");
  WriteText(dir.path() / "ds" / "truth.json",
            R"({"format": "cadinspect.truth/1", "parts": {"bracket_1": {"state": "broken"}}})");
  ExpectInputError([&] { ReadDataset(dir.path() / "ds", options); }, "truth.json", "parts.bracket_1.state");
}

TEST(FormatsTest, NpyRoundTrip) {
  TempDir dir;
  cv::Mat depth(7, 5, CV_32F), ids(7, 5, CV_32S), normals(7, 5, CV_32FC3);
  cv::randu(depth, 0, 1000);
  cv::randu(ids, -1, 20);
  cv::randu(normals, -1, 1);
  for (const cv::Mat& m : {depth, ids, normals}) {
    WriteNpy(dir.path() / "a.npy", m);
    const cv::Mat back = ReadNpy(dir.path() / "a.npy");
    ASSERT_EQ(back.type(), m.type());
    ASSERT_EQ(back.size(), m.size());
    EXPECT_EQ(std::memcmp(back.data, m.data, m.total() * m.elemSize()), 0);
  }
  // The header is numpy's: magic, version 1.0, 64-byte aligned.
  const std::string bytes = ReadFileToString(dir.path() / "a.npy");
  EXPECT_EQ(bytes.substr(1, 5), "NUMPY");
  const std::size_t header = 10 + (static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8));
  EXPECT_EQ(header % 64, 0u);
  EXPECT_NE(bytes.find("'shape': (7, 5, 3)"), std::string::npos);
}

// --- data we did not make -------------------------------------------------------------

TEST(SharedDataTest, ReadsEveryShippedDataset) {
  CADINSPECT_REQUIRE_SHARED("blender-dev");
  int read = 0;
  for (const char* group : {"blender-dev", "real-dev"}) {
    const fs::path root = testing::SharedData(group);
    if (!fs::exists(root)) continue;
    for (const auto& entry : fs::directory_iterator(root)) {
      if (!fs::exists(entry.path() / "views.json")) continue;
      DatasetReadOptions options;
      options.read_truth = true;
      const Dataset dataset = ReadDataset(entry.path(), options);
      EXPECT_FALSE(dataset.assembly.parts.empty()) << entry.path();
      EXPECT_FALSE(dataset.views.views.empty()) << entry.path();
      ASSERT_TRUE(dataset.truth.has_value()) << entry.path();
      for (int index : dataset.assembly.InspectedPartIndices())
        EXPECT_TRUE(dataset.truth->parts.count(dataset.assembly.parts[static_cast<std::size_t>(index)].name));
      ++read;
    }
  }
  EXPECT_GE(read, 12);
}

}  // namespace
}  // namespace cadinspect
