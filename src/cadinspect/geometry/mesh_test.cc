#include "cadinspect/geometry/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

using V = Eigen::Vector3f;

// Two triangles of the unit square sharing the diagonal.
std::vector<V> SquareSoup() { return {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 0}, {1, 1, 0}, {0, 1, 0}}; }

template <typename F>
void ExpectInputErrorFromSource(F&& build, const std::string& source) {
  try {
    build();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), source);
    EXPECT_NE(std::string(error.what()).find(source), std::string::npos);
  }
}

TEST(Mesh, SoupWeldsExactCorners) {
  const Mesh mesh = Mesh::FromSoup(SquareSoup(), "square");
  EXPECT_EQ(mesh.vertex_count(), 4u);
  EXPECT_EQ(mesh.triangle_count(), 2u);
  EXPECT_NEAR(mesh.area(), 1.0, 1e-12);
  EXPECT_EQ(mesh.CountBoundaryEdges(), 4u);
  EXPECT_EQ(mesh.dropped_degenerate(), 0u);
  for (const auto& n : mesh.face_normals()) EXPECT_TRUE(n.isApprox(V(0, 0, 1)));
  EXPECT_TRUE(mesh.bounding_box().max().isApprox(Eigen::Vector3d(1, 1, 0)));
}

TEST(Mesh, SoupWeldsSignedZero) {
  std::vector<V> soup = SquareSoup();
  soup[3] = V(-0.0f, 0.0f, -0.0f);
  EXPECT_EQ(Mesh::FromSoup(soup, "square").vertex_count(), 4u);
}

TEST(Mesh, ExactWeldKeepsNearCornersApart) {
  std::vector<V> soup = SquareSoup();
  soup[4] = V(1.0001f, 1, 0);
  EXPECT_EQ(Mesh::FromSoup(soup, "square").vertex_count(), 5u);
}

TEST(Mesh, WeldWithTolerance) {
  std::vector<V> soup = SquareSoup();
  soup[4] = V(1.0001f, 1.00005f, 0);
  MeshBuildOptions options;
  options.weld_tolerance_mm = 1e-3;
  const Mesh mesh = Mesh::FromSoup(soup, "square", options);
  EXPECT_EQ(mesh.vertex_count(), 4u);
  EXPECT_EQ(mesh.CountBoundaryEdges(), 4u);
  // Across a cell border: the neighbouring cells are searched.
  soup = SquareSoup();
  soup[0] = V(0.00099f, 0, 0);
  soup[3] = V(0.00101f, 0, 0);  // 2e-5 apart, on either side of x = 1e-3
  EXPECT_EQ(Mesh::FromSoup(soup, "square", options).vertex_count(), 4u);
  // Farther than the tolerance: kept apart.
  soup = SquareSoup();
  soup[4] = V(1.01f, 1, 0);
  EXPECT_EQ(Mesh::FromSoup(soup, "square", options).vertex_count(), 5u);
}

TEST(Mesh, WeldWithToleranceMergesEqualPointsInACrowdedCell) {
  // Two corners in one weld cell but farther apart than the tolerance; a third corner
  // equal to the second must be welded to it.
  MeshBuildOptions options;
  options.weld_tolerance_mm = 1.0;
  const std::vector<V> soup = {{0.05f, 0.05f, 0.05f}, {10, 0, 0}, {0, 10, 0},
                               {0.95f, 0.95f, 0.95f}, {0, 10, 0}, {10, 0, 0},
                               {0.95f, 0.95f, 0.95f}, {10, 0, 0}, {0, 0, 10}};
  const Mesh mesh = Mesh::FromSoup(soup, "crowded", options);
  EXPECT_EQ(mesh.vertex_count(), 5u);
}

TEST(Mesh, DropsDegenerateTriangles) {
  std::vector<V> vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {5, 5, 5}};
  std::vector<Triangle> triangles = {
      {0, 1, 2},  // kept
      {0, 0, 1},  // repeated index
      {0, 1, 3},  // collinear: zero area
  };
  const Mesh mesh = Mesh::FromIndexed(vertices, triangles, "mixed");
  EXPECT_EQ(mesh.triangle_count(), 1u);
  EXPECT_EQ(mesh.dropped_degenerate(), 2u);
  EXPECT_EQ(mesh.vertex_count(), 3u);  // unreferenced vertices 3 and 4 dropped
  // A larger area threshold drops small triangles too.
  MeshBuildOptions options;
  options.min_triangle_area_mm2 = 1.0;
  std::vector<V> two = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {10, 0, 0}, {0, 10, 0}};
  const Mesh big = Mesh::FromIndexed(two, {{0, 1, 2}, {0, 3, 4}}, "sizes", options);
  EXPECT_EQ(big.triangle_count(), 1u);
  EXPECT_NEAR(big.area(), 50.0, 1e-9);
}

TEST(Mesh, FromIndexedErrors) {
  const std::vector<V> vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  ExpectInputErrorFromSource([&] { Mesh::FromIndexed(vertices, {{0, 1, 3}}, "out_of_range.obj"); },
                         "out_of_range.obj");
  ExpectInputErrorFromSource([&] { Mesh::FromIndexed(vertices, {}, "empty.obj"); }, "empty.obj");
  ExpectInputErrorFromSource([&] { Mesh::FromIndexed(vertices, {{0, 0, 1}, {1, 2, 2}}, "flat.obj"); },
                         "flat.obj");
  std::vector<V> bad = vertices;
  bad[1].x() = std::numeric_limits<float>::infinity();
  ExpectInputErrorFromSource([&] { Mesh::FromIndexed(bad, {{0, 1, 2}}, "infinite.obj"); },
                         "infinite.obj");
  std::vector<V> soup = SquareSoup();
  soup[2].y() = std::nanf("");
  ExpectInputErrorFromSource([&] { Mesh::FromSoup(soup, "nan.stl"); }, "nan.stl");
  soup.pop_back();
  EXPECT_THROW(Mesh::FromSoup(soup, "short.stl"), InternalError);
}

TEST(Mesh, TetrahedronVolumeAndTransform) {
  const std::vector<V> vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const Mesh tetra =
      Mesh::FromIndexed(vertices, {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}, "tetra");
  EXPECT_EQ(tetra.CountBoundaryEdges(), 0u);
  EXPECT_NEAR(tetra.SignedVolume(), 1.0 / 6.0, 1e-9);
  const Rigid3 moved = Rigid3::Translation({10, -5, 3}) * Rigid3::AxisAngle({1, 1, 1}, 1.0);
  const Mesh placed = tetra.Transformed(moved);
  EXPECT_NEAR(placed.SignedVolume(), 1.0 / 6.0, 1e-5);
  EXPECT_NEAR(placed.area(), tetra.area(), 1e-5);
  EXPECT_TRUE(placed.vertices()[0].isApprox(V(10, -5, 3)));
  const Mesh merged = MergeMeshes({{&tetra, Rigid3::Identity()}, {&tetra, moved}}, "two");
  EXPECT_EQ(merged.triangle_count(), 8u);
  EXPECT_EQ(merged.vertex_count(), 8u);
  EXPECT_NEAR(merged.SignedVolume(), 2.0 / 6.0, 1e-5);
}

}  // namespace
}  // namespace cadinspect
