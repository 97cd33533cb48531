#include "cadinspect/geometry/segmentation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// A 40 x 40 mm plate in z = 0 (normal +z) joined along its x = 40 edge to a cylindrical
// strip (axis along y) whose normal turns from crease_deg to crease_deg + bend_deg away
// from +z towards +x. The two share the edge's vertices (one connected mesh).
Mesh PlateWithStrip(double crease_deg, double bend_deg, double radius = 40, int n = 16) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Triangle> triangles;
  auto plate_index = [&](int i, int j) { return static_cast<std::uint32_t>(i * (n + 1) + j); };
  for (int i = 0; i <= n; ++i)      // x
    for (int j = 0; j <= n; ++j)    // y
      vertices.emplace_back(40.0f * i / n, 40.0f * j / n, 0.0f);
  const Eigen::Vector3d n0(std::sin(crease_deg * kDeg), 0, std::cos(crease_deg * kDeg));
  const Eigen::Vector3d centre = Eigen::Vector3d(40, 0, 0) - radius * n0;
  const std::uint32_t strip_base = static_cast<std::uint32_t>(vertices.size());
  auto strip_index = [&](int i, int j) {  // i = 0 is the plate's last column
    return i == 0 ? plate_index(n, j) : strip_base + static_cast<std::uint32_t>((i - 1) * (n + 1) + j);
  };
  for (int i = 1; i <= n; ++i) {
    const double theta = (crease_deg + bend_deg * i / n) * kDeg;
    const Eigen::Vector3d normal(std::sin(theta), 0, std::cos(theta));
    for (int j = 0; j <= n; ++j) {
      const Eigen::Vector3d p = centre + radius * normal + Eigen::Vector3d(0, 40.0 * j / n, 0);
      vertices.push_back(p.cast<float>());
    }
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      // Counter-clockwise seen from +z (plate) and from outside (strip).
      triangles.push_back({plate_index(i, j), plate_index(i + 1, j), plate_index(i + 1, j + 1)});
      triangles.push_back({plate_index(i, j), plate_index(i + 1, j + 1), plate_index(i, j + 1)});
      triangles.push_back({strip_index(i, j), strip_index(i + 1, j), strip_index(i + 1, j + 1)});
      triangles.push_back({strip_index(i, j), strip_index(i + 1, j + 1), strip_index(i, j + 1)});
    }
  return Mesh::FromIndexed(std::move(vertices), std::move(triangles), "plate_with_strip");
}

TEST(SegmentationTest, BoxGivesSixFaces) {
  const Mesh box = MakeBox({10, 20, 30}, {0, 0, 0});
  for (const auto reference : {SegmentationOptions::Reference::kRunningMean, SegmentationOptions::Reference::kSeed,
                               SegmentationOptions::Reference::kNeighbour}) {
    SegmentationOptions options;
    options.reference = reference;
    const SegmentationResult result = SegmentMesh(box, options);
    ASSERT_EQ(result.regions.size(), 6u);
    double total = 0;
    for (const MeshRegion& region : result.regions) {
      total += region.area_mm2;
      // Each region is one flat face: its triangles' normals equal its mean normal.
      for (const int t : region.triangles)
        EXPECT_GT(box.face_normals()[t].cast<double>().dot(region.mean_normal), 1 - 1e-9);
    }
    EXPECT_NEAR(total, box.area(), 1e-6);
    // Largest seed first: a 20 x 30 face.
    EXPECT_NEAR(result.regions[0].area_mm2, 600, 1e-6);
    for (std::size_t t = 0; t < box.triangle_count(); ++t) {
      const int r = result.region_of_triangle[t];
      ASSERT_GE(r, 0);
      EXPECT_TRUE(std::binary_search(result.regions[r].triangles.begin(), result.regions[r].triangles.end(),
                                     static_cast<int>(t)));
    }
  }
}

TEST(SegmentationTest, CylinderGivesSideAndTwoCaps) {
  const Mesh cylinder = MakeCylinder(10, 30, 32);
  SegmentationOptions options;
  options.reference = SegmentationOptions::Reference::kNeighbour;
  options.max_angle_deg = 60;  // well above the 11.25 degrees between side facets, below the 90 at the rims
  const SegmentationResult result = SegmentMesh(cylinder, options);
  ASSERT_EQ(result.regions.size(), 3u);
  int caps = 0;
  for (const MeshRegion& region : result.regions) {
    if (std::abs(std::abs(region.mean_normal.z()) - 1) < 1e-6) {
      ++caps;
      EXPECT_NEAR(region.area_mm2, 0.5 * 32 * 100 * std::sin(2 * std::numbers::pi / 32), 1e-3);
    } else {
      EXPECT_NEAR(region.mean_normal.norm(), 0.0, 1e-9);  // a whole side: the normals cancel
      EXPECT_EQ(region.triangles.size(), 64u);
    }
  }
  EXPECT_EQ(caps, 2);

  // Compared with the running mean, the side's normals spread beyond any angle < 180:
  // the side splits into several regions.
  options.reference = SegmentationOptions::Reference::kRunningMean;
  EXPECT_GT(SegmentMesh(cylinder, options).regions.size(), 3u);
}

TEST(SegmentationTest, PlateAndCurvedStripGiveTwoRegions) {
  // Crease 45 degrees, the strip bends by 35 degrees more.
  const Mesh mesh = PlateWithStrip(45, 35);
  for (const auto reference :
       {SegmentationOptions::Reference::kRunningMean, SegmentationOptions::Reference::kNeighbour}) {
    SegmentationOptions options;
    options.reference = reference;
    options.max_angle_deg = 25;
    const SegmentationResult result = SegmentMesh(mesh, options);
    ASSERT_EQ(result.regions.size(), 2u) << static_cast<int>(reference);
    // The plate (1600 mm^2) first; the strip's mean normal at the middle of its bend.
    EXPECT_NEAR(result.regions[0].area_mm2, 1600, 1e-3);
    EXPECT_GT(result.regions[0].mean_normal.z(), 1 - 1e-9);
    const double mid = (45 + 17.5) * kDeg;
    EXPECT_GT(result.regions[1].mean_normal.dot(Eigen::Vector3d(std::sin(mid), 0, std::cos(mid))), 0.999);
    EXPECT_EQ(result.regions[0].triangles.size(), result.regions[1].triangles.size());
  }
  // Against the seed's normal, 15 degrees cannot hold a 35 degree bend (facet normals
  // spanning 32.8 degrees), wherever the seed lies on the strip.
  SegmentationOptions options;
  options.reference = SegmentationOptions::Reference::kSeed;
  options.max_angle_deg = 15;
  EXPECT_GT(SegmentMesh(mesh, options).regions.size(), 2u);
}

TEST(SegmentationTest, SmallRegionsAreMergedOrDropped) {
  // With the seed's normal and 20 degrees the strip (35 degree bend) splits into two
  // pieces; the smaller piece is merged into its neighbour or dropped.
  const Mesh mesh = PlateWithStrip(45, 35);
  SegmentationOptions options;
  options.reference = SegmentationOptions::Reference::kSeed;
  options.max_angle_deg = 20;
  const SegmentationResult grown = SegmentMesh(mesh, options);
  ASSERT_GE(grown.regions.size(), 3u);
  double smallest = 1e30;
  for (const MeshRegion& region : grown.regions) smallest = std::min(smallest, region.area_mm2);
  options.min_region_area_mm2 = smallest + 1e-6;
  options.small_regions = SegmentationOptions::SmallRegions::kMerge;
  const SegmentationResult merged = SegmentMesh(mesh, options);
  EXPECT_EQ(merged.regions.size(), grown.regions.size() - 1);
  EXPECT_EQ(merged.merged_regions, 1);
  for (const int r : merged.region_of_triangle) EXPECT_GE(r, 0);
  options.small_regions = SegmentationOptions::SmallRegions::kDrop;
  const SegmentationResult dropped = SegmentMesh(mesh, options);
  EXPECT_EQ(dropped.regions.size(), grown.regions.size() - 1);
  EXPECT_EQ(dropped.dropped_regions, 1);
  EXPECT_NEAR(dropped.dropped_area_mm2, smallest, 1e-6);
  int unassigned = 0;
  for (const int r : dropped.region_of_triangle) unassigned += r < 0;
  EXPECT_GT(unassigned, 0);
}

TEST(SegmentationTest, AdjacencyOfABox) {
  const Mesh box = MakeBox({1, 1, 1}, {0, 0, 0});
  const TriangleAdjacency adjacency = BuildTriangleAdjacency(box);
  for (std::size_t t = 0; t < box.triangle_count(); ++t)
    EXPECT_EQ(adjacency.offsets[t + 1] - adjacency.offsets[t], 3);  // closed manifold
}

TEST(SegmentationTest, BadOptionsNameTheField) {
  SegmentationOptions options;
  options.max_angle_deg = 200;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("max_angle_deg"), std::string::npos);
  }
}

}  // namespace
}  // namespace cadinspect
