#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <numbers>

#include "cadinspect/sim/mesh_screen_files.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

ScreenOptions SmallFlat() {
  ScreenOptions o;
  o.width_mm = o.height_mm = 20;
  o.pitch_mm = 1.1;
  o.pore_sides = 16;
  return o;
}

// Straight down from 100 mm with f = 2000 px: 20 px per mm.
Camera TopCamera() { return Camera::Pinhole(640, 640, 2000, 2000, 319.5, 319.5); }
Rigid3 TopPose(double z_of_top) { return Rigid3::LookAt({0, 0, z_of_top + 100}, {0, 0, z_of_top}, {0, 1, 0}); }

TEST(MeshScreenTest, PoresKeepTheirDesignedAreaCentreAndAxis) {
  const MeshScreenModel m = MakeMeshScreen(SmallFlat());
  ASSERT_GT(m.pores.size(), 150u);
  for (const Pore& p : m.pores) {
    EXPECT_NEAR(p.centre_in_world.z(), 0, 1e-9);
    EXPECT_NEAR(p.axis_in_world.z(), 1, 1e-12);
    EXPECT_NEAR(p.area_mm2, 0.283, 1e-12);
    EXPECT_NEAR(p.diameter_mm, 2 * std::sqrt(0.283 / std::numbers::pi), 1e-12);
    EXPECT_LT(std::abs(p.centre_in_world.x()), 10 - 2);  // inside the solid border
  }
  // Every triangle maps to a pore or to the border, and every pore owns triangles.
  std::vector<int> owned(m.pores.size(), 0);
  const Mesh& mesh = *m.assembly.parts[0].mesh;
  for (std::size_t t = 0; t < mesh.triangles().size(); ++t) {
    const int pore = m.PoreOfTriangle(0, static_cast<int>(t));
    ASSERT_LT(pore, static_cast<int>(m.pores.size()));
    if (pore >= 0) ++owned[static_cast<std::size_t>(pore)];
  }
  // 16 sides: a top and a bottom ring of 24 triangles and 32 wall triangles per pore.
  for (int n : owned) EXPECT_EQ(n, 80);
  // The top face: every triangle on it lies at z = +thickness / 2 and faces +z.
  ASSERT_EQ(m.top_triangles.size(), 1u);
  ASSERT_GT(m.top_triangles[0]->size(), 24 * m.pores.size());
  for (int t : *m.top_triangles[0]) {
    const auto& tri = mesh.triangles()[static_cast<std::size_t>(t)];
    for (auto v : tri) EXPECT_NEAR(mesh.vertices()[v].z(), 0.3f, 1e-5f);
  }
  EXPECT_EQ(m.PoreOfTriangle(0, -1), -1);
  EXPECT_EQ(m.PoreOfTriangle(3, 0), -1);
}

TEST(MeshScreenTest, BacklitOpenAreaIsThePoresDesignedArea) {
  const MeshScreenModel m = MakeMeshScreen(SmallFlat());
  const Raycaster raycaster(m.assembly);
  // Telecentric, 20 px per mm, along the pores' axes: no parallax through the sheet's
  // thickness, so inside the central 18 x 18 mm the bright area in mm^2 is the pores'
  // designed area (from a pinhole camera, oblique rays see less through the thickness).
  const double px_per_mm = 20;
  const Camera camera = Camera::Telecentric(640, 640, px_per_mm, px_per_mm, 319.5, 319.5);
  const cv::Mat image = RenderBacklit(raycaster, camera, TopPose(0.3));
  const int half = static_cast<int>(std::lround(9 * px_per_mm));
  int bright = 0;
  for (int y = 320 - half; y < 320 + half; ++y)
    for (int x = 320 - half; x < 320 + half; ++x) bright += image.at<float>(y, x) > 0.5f;
  double designed = 0;
  for (const Pore& p : m.pores)
    if (std::abs(p.centre_in_world.x()) < 9 && std::abs(p.centre_in_world.y()) < 9) designed += p.area_mm2;
  EXPECT_NEAR(bright / (px_per_mm * px_per_mm), designed, 0.03 * designed);
  // The material is dark, the backlight bright.
  EXPECT_NEAR(image.at<float>(0, 0), BacklightOptions{}.backlight, 1e-6);  // beyond the screen
}

TEST(MeshScreenTest, ACloggedPoreIsSolid) {
  const MeshScreenModel open = MakeMeshScreen(SmallFlat());
  const int pore = static_cast<int>(open.pores.size() / 2);
  const MeshScreenModel clogged = MakeMeshScreen(SmallFlat(), {pore});
  ASSERT_EQ(clogged.pores.size(), open.pores.size());
  // The same pores (ids, centres), the clogged cell is a solid fan (16 triangles).
  EXPECT_EQ(clogged.pores[static_cast<std::size_t>(pore)].centre_in_world, open.pores[static_cast<std::size_t>(pore)].centre_in_world);
  EXPECT_EQ(open.TriangleCount() - clogged.TriangleCount(), 80u - 16u);
  const Camera camera = TopCamera();
  Eigen::Vector2d pixel;
  ASSERT_TRUE(camera.Project(TopPose(0.3) * open.pores[static_cast<std::size_t>(pore)].centre_in_world, &pixel));
  const int x = static_cast<int>(std::lround(pixel.x())), y = static_cast<int>(std::lround(pixel.y()));
  EXPECT_GT(RenderBacklit(Raycaster(open.assembly), camera, TopPose(0.3)).at<float>(y, x), 0.5f);
  EXPECT_LT(RenderBacklit(Raycaster(clogged.assembly), camera, TopPose(0.3)).at<float>(y, x), 0.5f);
}

TEST(MeshScreenTest, CurvedScreensFollowTheirSurface) {
  for (ScreenShape shape : {ScreenShape::kCylinder, ScreenShape::kSaddle}) {
    ScreenOptions o = SmallFlat();
    o.shape = shape;
    o.radius_mm = 30;
    const MeshScreenModel m = MakeMeshScreen(o);
    for (const Pore& p : m.pores) {
      const Eigen::Vector3d c = p.centre_in_world;
      if (shape == ScreenShape::kCylinder) {
        // On the circle of radius 30 about the axis (0, y, -30), the axis radial.
        EXPECT_NEAR((Eigen::Vector2d(c.x(), c.z() + 30)).norm(), 30, 1e-9);
        EXPECT_NEAR(p.axis_in_world.dot(Eigen::Vector3d(c.x(), 0, c.z() + 30).normalized()), 1, 1e-9);
      } else {
        EXPECT_NEAR(c.z(), (c.x() * c.x() - c.y() * c.y()) / 60, 1e-9);
        EXPECT_NEAR(p.axis_in_world.norm(), 1, 1e-12);
      }
    }
  }
}

TEST(MeshScreenTest, SampleAIsAFiveScreenMoldOfAbout13000Pores) {
  const MeshScreenModel a = MakeMeshScreenModel(SampleAScreens());
  EXPECT_EQ(a.assembly.parts.size(), 5u);
  EXPECT_NEAR(static_cast<double>(a.pores.size()), 13000, 1000);
  EXPECT_GT(a.TriangleCount(), 900000u);
  const Eigen::AlignedBox3d box = a.assembly.WorldBoundingBox();
  EXPECT_NEAR(box.sizes().x(), 142, 2);
  EXPECT_NEAR(box.sizes().y(), 142, 2);
  EXPECT_NEAR(box.max().z(), 35.7, 0.01);
  EXPECT_NEAR(box.sizes().z(), 35.7, 1.5);
  int curved = 0;
  for (const ScreenOptions& s : a.screens) curved += s.shape != ScreenShape::kFlat;
  EXPECT_EQ(curved, 4);
  const MeshScreenModel b = MakeMeshScreenModel(SampleBScreens());
  EXPECT_NEAR(static_cast<double>(b.pores.size()), 5800, 300);
}

TEST(MeshScreenTest, CloggingIsSeededWithSinglesAndClusters) {
  const MeshScreenModel m = MakeMeshScreenModel(SampleBScreens());
  CloggingOptions o;
  o.singles = 100;
  o.clusters = 10;
  o.cluster_size = 6;
  const std::set<int> clogged = ChooseCloggedPores(m, o);
  EXPECT_EQ(clogged, ChooseCloggedPores(m, o));
  o.seed = 2;
  EXPECT_NE(clogged, ChooseCloggedPores(m, o));
  EXPECT_GE(clogged.size(), 100u + 10u * 6u - 12u);  // clusters may overlap a little
  EXPECT_LE(clogged.size(), 100u + 10u * 6u);
  // Clustered pores have a clogged neighbour within 2 pitches; singles have none.
  int with_neighbour = 0;
  for (int p : clogged) {
    for (int q : clogged)
      if (q != p && (m.pores[static_cast<std::size_t>(p)].centre_in_world - m.pores[static_cast<std::size_t>(q)].centre_in_world).norm() < 2.0 * 1.1) {
        ++with_neighbour;
        break;
      }
  }
  EXPECT_GE(with_neighbour, 10 * 6 - 12);
  EXPECT_LE(with_neighbour, static_cast<int>(clogged.size()) - 100 + 5);
}

TEST(MeshScreenTest, BadOptionsNameTheField) {
  ScreenOptions o = SmallFlat();
  o.pitch_mm = 0.5;  // the 0.6 mm pore does not fit
  try {
    MakeMeshScreen(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pitch_mm"), std::string::npos) << e.what();
  }
  o = SmallFlat();
  o.pore_sides = 12;
  EXPECT_THROW(MakeMeshScreen(o), InputError);
}

TEST(MeshScreenFilesTest, WrittenAndReadBackTheSamePoresAndCells) {
  testing::TempDir dir;
  ScreenOptions flat = SmallFlat();
  ScreenOptions curved = SmallFlat();
  curved.name = "curved";
  curved.shape = ScreenShape::kCylinder;
  curved.radius_mm = 30;
  curved.world_from_screen = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(40, 0, 0));
  const MeshScreenModel model = MakeMeshScreenModel({flat, curved});
  WriteMeshScreenFiles(model, dir.path() / "mold", {3, 7});
  const MeshScreenFiles read = ReadMeshScreenFiles(dir.path() / "mold" / "pores.json");
  EXPECT_EQ(read.clogged, (std::set<int>{3, 7}));
  ASSERT_EQ(read.model.pores.size(), model.pores.size());
  ASSERT_EQ(read.model.assembly.parts.size(), 2u);
  for (std::size_t i = 0; i < model.pores.size(); ++i) {
    EXPECT_LT((read.model.pores[i].centre_in_world - model.pores[i].centre_in_world).norm(), 1e-9);
    EXPECT_EQ(read.model.pores[i].screen, model.pores[i].screen);
  }
  // Every triangle goes to the pore it was generated for (border triangles may join a
  // pore near them; pore triangles must not change pore).
  for (std::size_t s = 0; s < 2; ++s) {
    ASSERT_EQ(read.model.assembly.parts[s].mesh->triangle_count(), model.assembly.parts[s].mesh->triangle_count());
    int pore_triangles = 0, same = 0;
    for (int t = 0; t < static_cast<int>(model.assembly.parts[s].mesh->triangle_count()); ++t) {
      const int generated = model.PoreOfTriangle(static_cast<int>(s), t);
      if (generated < 0) continue;
      ++pore_triangles;
      same += read.model.PoreOfTriangle(static_cast<int>(s), t) == generated;
    }
    EXPECT_GE(same, 0.99 * pore_triangles) << s;
    // The top faces found from the geometry hold the generated pore-bearing top faces.
    const std::set<int> found(read.model.top_triangles[s]->begin(), read.model.top_triangles[s]->end());
    int generated_top = 0, kept = 0;
    for (int t : *model.top_triangles[s]) {
      if (model.PoreOfTriangle(static_cast<int>(s), t) < 0) continue;
      ++generated_top;
      kept += found.count(t) > 0;
    }
    EXPECT_GE(kept, 0.98 * generated_top) << s;
  }
  // Bad input names the file and the key.
  const std::filesystem::path bad = dir.path() / "mold" / "bad.json";
  std::filesystem::copy_file(dir.path() / "mold" / "pores.json", bad);
  std::string text;
  {
    std::ifstream in(bad);
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto at = text.find("\"screen\": \"curved\"");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("\"screen\": \"curved\"").size(), "\"screen\": \"nope\"");
  { std::ofstream(bad) << text; }
  try {
    ReadMeshScreenFiles(bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("screen"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cadinspect
