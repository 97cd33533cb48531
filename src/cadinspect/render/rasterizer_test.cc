// The rasteriser against the ray caster: the same buffers, pixel for pixel, up to the
// choice of triangle for pixel centres on triangle edges.
#include "cadinspect/render/rasterizer.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/error.h"
#include "cadinspect/testing/images.h"
#include "cadinspect/testing/scenes.h"
#include "cadinspect/util/parallel.h"

namespace cadinspect {
namespace {

using Method = RenderOptions::Method;

using testing::MakeScene;
using testing::PlacedMesh;

using testing::BitEqual;

struct Comparison {
  int pixels = 0;
  int hits = 0;            // pixels the ray caster hits
  int id_mismatches = 0;   // pixels whose (part, triangle) differ
  int part_mismatches = 0;
  double max_depth_relative = 0;  // where both give the same triangle
  double max_normal = 0;
  double max_shaded = 0;
};

// Renders with both methods and compares; the raster buffers are returned in *raster.
Comparison CompareMethods(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                          RenderOptions options, RenderBuffers* raster_out = nullptr) {
  options.method = Method::kRayCast;
  const RenderBuffers ray = Render(raycaster, camera, cam_from_world, options);
  options.method = Method::kRaster;
  const RenderBuffers raster = Render(raycaster, camera, cam_from_world, options);
  Comparison c;
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      ++c.pixels;
      const int part = ray.part_id.at<int>(v, u);
      if (part >= 0) ++c.hits;
      if (part != raster.part_id.at<int>(v, u)) ++c.part_mismatches;
      if (part != raster.part_id.at<int>(v, u) ||
          ray.triangle_id.at<int>(v, u) != raster.triangle_id.at<int>(v, u)) {
        ++c.id_mismatches;
        continue;
      }
      c.max_shaded = std::max(c.max_shaded, std::abs(static_cast<double>(ray.shaded.at<float>(v, u)) -
                                                     raster.shaded.at<float>(v, u)));
      if (part < 0) {
        EXPECT_EQ(raster.depth.at<float>(v, u), 0.0f);
        EXPECT_EQ(raster.normal.at<cv::Vec3f>(v, u), cv::Vec3f(0, 0, 0));
        continue;
      }
      const double a = ray.depth.at<float>(v, u), b = raster.depth.at<float>(v, u);
      c.max_depth_relative = std::max(c.max_depth_relative, std::abs(a - b) / std::max(std::abs(a), 1e-9));
      const cv::Vec3f na = ray.normal.at<cv::Vec3f>(v, u), nb = raster.normal.at<cv::Vec3f>(v, u);
      for (int k = 0; k < 3; ++k) c.max_normal = std::max(c.max_normal, std::abs(static_cast<double>(na[k]) - nb[k]));
    }
  }
  if (raster_out) *raster_out = raster;
  return c;
}

void ExpectEquivalent(const Comparison& c, const std::string& where, int min_hits = 1000) {
  EXPECT_GE(c.hits, min_hits) << where;
  EXPECT_LE(c.id_mismatches, 0.001 * c.pixels) << where;
  EXPECT_LE(c.part_mismatches, 0.001 * c.pixels) << where;
  EXPECT_LT(c.max_depth_relative, 1e-3) << where;
  EXPECT_LT(c.max_normal, 1e-4) << where;
  EXPECT_LT(c.max_shaded, 1e-4) << where;
}

// Several boxes, icospheres and tubes at random poses about the origin, on a plate.
Assembly RandomAssembly(unsigned seed, int count) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<PlacedMesh> placed;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d axis = Eigen::Vector3d(unit(random) - 0.5, unit(random) - 0.5, unit(random) - 0.5).normalized();
    const Eigen::Vector3d position(80 * (unit(random) - 0.5), 60 * (unit(random) - 0.5), 30 * unit(random));
    const Rigid3 pose = Rigid3::Translation(position) * Rigid3::AxisAngle(axis, 3.0 * unit(random));
    Material material;
    material.albedo = 0.3 + 0.6 * unit(random);
    material.specular = 0.5 * unit(random);
    switch (i % 3) {
      case 0:
        placed.push_back({MakeCenteredBox(Eigen::Vector3d(5 + 25 * unit(random), 5 + 25 * unit(random),
                                                          5 + 25 * unit(random))),
                          pose, material});
        break;
      case 1:
        placed.push_back({MakeIcosphere(4 + 12 * unit(random), 2 + i % 2), pose, material});
        break;
      default:
        placed.push_back({MakeTube(6 + 8 * unit(random), 3 + 2 * unit(random), 5 + 20 * unit(random), 24 + 8 * (i % 3)),
                          pose, material});
        break;
    }
  }
  placed.push_back({MakeCenteredBox(Eigen::Vector3d(300, 300, 2)), Rigid3::Translation({0, 0, -25})});
  return MakeScene(std::move(placed));
}

RenderOptions LitOptions() {
  RenderOptions options;
  options.shading.directional = {{Eigen::Vector3d(1, 1, -2), 0.5}, {Eigen::Vector3d(-1, 0.3, -1), 0.3}};
  return options;
}

TEST(RasterizerTest, CanRasterizeUndistortedCamerasOnly) {
  EXPECT_TRUE(CanRasterize(Camera::Pinhole(64, 48, 50, 50, 32, 24)));
  EXPECT_TRUE(CanRasterize(Camera::Telecentric(64, 48, 5, 5, 32, 24)));
  EXPECT_FALSE(CanRasterize(Camera::Pinhole(64, 48, 50, 50, 32, 24, {0.01, 0, 0, 0, 0})));
  EXPECT_FALSE(CanRasterize(Camera()));
}

TEST(RasterizerTest, BoxAndSphereEqualRayCasting) {
  const Eigen::Vector3d centre(5, -3, 10);
  const Assembly scene = MakeScene(
      {{MakeCenteredBox(Eigen::Vector3d(40, 30, 20)), Rigid3::AxisAngle(Eigen::Vector3d(1, 2, 3).normalized(), 0.4)},
       {MakeIcosphere(30, 5), Rigid3::Translation(centre + Eigen::Vector3d(60, 0, 0))}});
  const Raycaster raycaster(scene);
  const Camera camera = Camera::Pinhole(400, 300, 350, 350, 199.5, 149.5);
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(60, -40, 180), Eigen::Vector3d(30, 1, 0), Eigen::Vector3d::UnitY());
  ExpectEquivalent(CompareMethods(raycaster, camera, cam_from_world, LitOptions()), "pinhole");
  const Camera telecentric = Camera::Telecentric(400, 300, 3, 3, 200.3, 150.1);
  ExpectEquivalent(CompareMethods(raycaster, telecentric, cam_from_world, LitOptions()), "telecentric");
}

TEST(RasterizerTest, RandomAssembliesEqualRayCastingWithHiddenAndOnlyParts) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const Assembly scene = RandomAssembly(seed, 9);
    const Raycaster raycaster(scene);
    std::mt19937 random(100 + seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const Camera pinhole = Camera::Pinhole(360, 270, 330, 320, 181.2, 133.7);
    const Camera telecentric = Camera::Telecentric(360, 270, 2.5, 2.5, 180.4, 134.6);
    for (int view = 0; view < 3; ++view) {
      const double angle = 2 * 3.14159265358979 * unit(random);
      const Eigen::Vector3d eye(150 * std::cos(angle), 150 * std::sin(angle), 60 + 120 * unit(random));
      const Rigid3 cam_from_world = Rigid3::LookAt(eye, Eigen::Vector3d(0, 0, 5), Eigen::Vector3d::UnitZ());
      RenderOptions options = LitOptions();
      for (int mode = 0; mode < 3; ++mode) {
        options.hidden_parts.clear();
        options.only_parts.clear();
        if (mode == 1) options.hidden_parts = {0, 4};
        if (mode == 2) options.only_parts = {1, 2, 5};
        const std::string where = "seed " + std::to_string(seed) + " view " + std::to_string(view) +
                                  " mode " + std::to_string(mode);
        ExpectEquivalent(CompareMethods(raycaster, pinhole, cam_from_world, options), where + " pinhole", 500);
        ExpectEquivalent(CompareMethods(raycaster, telecentric, cam_from_world, options),
                         where + " telecentric", 500);
      }
    }
  }
}

TEST(RasterizerTest, ShadowsAndMoreThan32PartsEqualRayCasting) {
  const Assembly scene = RandomAssembly(7, 40);
  const Raycaster raycaster(scene);
  const Camera camera = Camera::Pinhole(320, 240, 300, 300, 159.5, 119.5);
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(40, -120, 160), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ());
  RenderOptions options = LitOptions();
  options.shading.shadows = true;
  ExpectEquivalent(CompareMethods(raycaster, camera, cam_from_world, options), "shadows");
  options.hidden_parts = {0, 3, 6, 33, 39};
  ExpectEquivalent(CompareMethods(raycaster, camera, cam_from_world, options), "shadows, hidden");
}

TEST(RasterizerTest, TrianglesCrossingTheNearPlane) {
  // The camera stands inside a large box (every triangle of it passes behind the
  // camera) above a floor plate that extends behind it, next to a sphere.
  const Assembly scene = MakeScene({{MakeCenteredBox(Eigen::Vector3d(400, 400, 300)), Rigid3::Identity()},
                                    {MakeCenteredBox(Eigen::Vector3d(300, 300, 2)), Rigid3::Translation({0, 0, -20})},
                                    {MakeIcosphere(10, 3), Rigid3::Translation({0, 40, -5})}});
  const Raycaster raycaster(scene);
  const Camera camera = Camera::Pinhole(320, 240, 200, 200, 159.5, 119.5);
  for (const Eigen::Vector3d& eye : {Eigen::Vector3d(0, 0, -10), Eigen::Vector3d(3, -20, 0)}) {
    const Rigid3 cam_from_world =
        Rigid3::LookAt(eye, Eigen::Vector3d(0, 40, -15), Eigen::Vector3d::UnitZ());
    RenderBuffers raster;
    const Comparison c = CompareMethods(raycaster, camera, cam_from_world, LitOptions(), &raster);
    ExpectEquivalent(c, "near plane");
    EXPECT_EQ(c.hits, c.pixels);  // inside a closed box: every ray hits
    EXPECT_EQ(cv::countNonZero(raster.part_id < 0), 0);
  }
  // A single triangle with one vertex behind the camera.
  std::vector<Eigen::Vector3f> vertices = {{-20, -10, 30}, {25, -5, 40}, {5, 10, -15}};
  const Assembly one = MakeScene({{Mesh::FromIndexed(vertices, {{0, 1, 2}}, "tri"), Rigid3::Identity()}});
  const Raycaster one_raycaster(one);
  RenderBuffers raster;
  const Comparison c = CompareMethods(one_raycaster, camera, Rigid3::Identity(), LitOptions(), &raster);
  ExpectEquivalent(c, "single triangle");
}

TEST(RasterizerTest, DeterministicAcrossThreadCountsAndTileSizes) {
  const Assembly scene = RandomAssembly(11, 12);
  const Camera camera = Camera::Pinhole(333, 251, 300, 300, 166, 125);
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(70, -50, 120), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ());
  RenderOptions options = LitOptions();
  options.shading.shadows = true;
  options.method = Method::kRaster;
  RenderBuffers reference;
  {
    ThreadLimit limit(1);
    const Raycaster raycaster(scene);
    reference = Render(raycaster, camera, cam_from_world, options);
  }
  for (int threads : {2, 3}) {
    ThreadLimit limit(threads);
    const Raycaster raycaster(scene);
    for (int tile : {32, 8, 64}) {
      options.raster.tile_size = tile;
      const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, options);
      const std::string where = "threads " + std::to_string(threads) + " tile " + std::to_string(tile);
      EXPECT_TRUE(BitEqual(buffers.depth, reference.depth)) << where;
      EXPECT_TRUE(BitEqual(buffers.part_id, reference.part_id)) << where;
      EXPECT_TRUE(BitEqual(buffers.triangle_id, reference.triangle_id)) << where;
      EXPECT_TRUE(BitEqual(buffers.normal, reference.normal)) << where;
      EXPECT_TRUE(BitEqual(buffers.shaded, reference.shaded)) << where;
    }
  }
}

TEST(RasterizerTest, SharedEdgesAreCoveredOnce) {
  // A plate seen straight on, its top face two triangles whose diagonal and outline
  // pass exactly through pixel centres: every pixel centre inside is covered by exactly
  // one triangle, none by neither (watertight) and the outline follows the tie rule.
  const Assembly scene = MakeScene({{MakeCenteredBox(Eigen::Vector3d(20, 20, 2)), Rigid3::Identity()}});
  const Raycaster raycaster(scene);
  const Camera camera = Camera::Telecentric(64, 64, 2, 2, 32, 32);  // edges at u, v = 12 and 52
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(0, 0, 100), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitY());
  RenderOptions options;
  options.method = Method::kRaster;
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, options);
  const cv::Mat mask = buffers.part_id == 0;
  // Half-open coverage of [12, 52] x [12, 52]: 40 x 40 pixels.
  EXPECT_EQ(cv::countNonZero(mask), 40 * 40);
  const cv::Rect box = cv::boundingRect(mask);
  EXPECT_EQ(box.width, 40);
  EXPECT_EQ(box.height, 40);
}

TEST(RasterizerTest, MethodSelectionAndChecks) {
  const Assembly scene = RandomAssembly(5, 4);
  const Raycaster raycaster(scene);
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(30, 20, 150), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitY());
  const Camera distorted = Camera::Pinhole(160, 120, 150, 150, 80, 60, {-0.1, 0.01, 0, 0, 0});
  RenderOptions options;
  options.method = Method::kRaster;
  EXPECT_THROW(Render(raycaster, distorted, cam_from_world, options), InternalError);
  // kAuto ray-casts a distorted camera and rasterises an undistorted one.
  options.method = Method::kAuto;
  const RenderBuffers automatic = Render(raycaster, distorted, cam_from_world, options);
  options.method = Method::kRayCast;
  EXPECT_TRUE(BitEqual(automatic.depth, Render(raycaster, distorted, cam_from_world, options).depth));
  const Camera pinhole = Camera::Pinhole(160, 120, 150, 150, 80, 60);
  options.method = Method::kAuto;
  const RenderBuffers automatic_pinhole = Render(raycaster, pinhole, cam_from_world, options);
  options.method = Method::kRaster;
  EXPECT_TRUE(BitEqual(automatic_pinhole.depth, Render(raycaster, pinhole, cam_from_world, options).depth));
  options.raster.tile_size = 4;
  EXPECT_THROW(Render(raycaster, pinhole, cam_from_world, options), InternalError);
  options.raster.tile_size = 64;
  options.raster.near_mm = 0;
  EXPECT_THROW(Render(raycaster, pinhole, cam_from_world, options), InternalError);
  // An empty scene rasterises to background.
  const Raycaster empty{Assembly{}};
  options.raster.near_mm = 1e-3;
  const RenderBuffers none = Render(empty, pinhole, cam_from_world, options);
  EXPECT_EQ(cv::countNonZero(none.part_id >= 0), 0);
}

}  // namespace
}  // namespace cadinspect
