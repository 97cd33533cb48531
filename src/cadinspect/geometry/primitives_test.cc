#include "cadinspect/geometry/primitives.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

// Area of a regular polygon with n corners on a circle of radius r.
double RegularPolygonArea(int n, double r) { return 0.5 * n * r * r * std::sin(2 * kPi / n); }

Eigen::Vector3d Centroid(const Mesh& mesh, std::size_t triangle) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (auto index : mesh.triangles()[triangle]) c += mesh.vertices()[index].cast<double>();
  return c / 3.0;
}

// For a shape star-shaped about `center`: every face normal points away from it.
void ExpectOutwardFrom(const Mesh& mesh, const Eigen::Vector3d& center) {
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i)
    EXPECT_GT(mesh.face_normals()[i].cast<double>().dot(Centroid(mesh, i) - center), 0.0)
        << "triangle " << i;
}

void ExpectClosed(const Mesh& mesh, double volume, double relative_tolerance = 1e-6) {
  EXPECT_EQ(mesh.CountBoundaryEdges(), 0u);
  EXPECT_EQ(mesh.dropped_degenerate(), 0u);
  EXPECT_NEAR(mesh.SignedVolume(), volume, relative_tolerance * volume);
}

TEST(Primitives, Box) {
  const Mesh box = MakeBox({10, 20, 30}, {1, 2, 3});
  EXPECT_EQ(box.vertex_count(), 8u);
  EXPECT_EQ(box.triangle_count(), 12u);
  ExpectClosed(box, 6000.0);
  EXPECT_NEAR(box.area(), 2 * (200.0 + 300.0 + 600.0), 1e-6);
  ExpectOutwardFrom(box, {6, 12, 18});
  EXPECT_TRUE(box.bounding_box().min().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE(box.bounding_box().max().isApprox(Eigen::Vector3d(11, 22, 33)));
  const Mesh centered = MakeCenteredBox({2, 4, 6});
  ExpectClosed(centered, 48.0);
  ExpectOutwardFrom(centered, Eigen::Vector3d::Zero());
  EXPECT_THROW(MakeBox({1, 0, 1}, {0, 0, 0}), InternalError);
}

TEST(Primitives, Cylinder) {
  for (int segments : {3, 7, 64}) {
    const double r = 5.0, h = 12.0;
    const Mesh cylinder = MakeCylinder(r, h, segments);
    ExpectClosed(cylinder, RegularPolygonArea(segments, r) * h);
    ExpectOutwardFrom(cylinder, {0, 0, h / 2});
    EXPECT_EQ(cylinder.vertex_count(), 2u * segments);
    const double side = 2 * r * std::sin(kPi / segments);
    EXPECT_NEAR(cylinder.area(), 2 * RegularPolygonArea(segments, r) + segments * side * h, 1e-4);
  }
  const Mesh raised = MakeCylinder(2.0, 3.0, 16, -10.0);
  ExpectClosed(raised, RegularPolygonArea(16, 2.0) * 3.0);
  EXPECT_NEAR(raised.bounding_box().min().z(), -10.0, 1e-6);
  EXPECT_NEAR(raised.bounding_box().max().z(), -7.0, 1e-6);
  ExpectOutwardFrom(raised, {0, 0, -8.5});
}

TEST(Primitives, Tube) {
  const double outer = 10.0, inner = 6.0, h = 4.0;
  const int segments = 32;
  const Mesh tube = MakeTube(outer, inner, h, segments);
  ExpectClosed(tube, (RegularPolygonArea(segments, outer) - RegularPolygonArea(segments, inner)) * h);
  // Outer wall faces away from the axis, inner wall towards it, caps along +-z.
  for (std::size_t i = 0; i < tube.triangle_count(); ++i) {
    const Eigen::Vector3d c = Centroid(tube, i);
    const Eigen::Vector3d n = tube.face_normals()[i].cast<double>();
    const double radial = n.dot(Eigen::Vector3d(c.x(), c.y(), 0).normalized());
    if (std::abs(n.z()) > 0.5) {
      EXPECT_GT(n.z() * (c.z() - h / 2), 0.0) << "cap " << i;
    } else if (std::hypot(c.x(), c.y()) > (outer + inner) / 2) {
      EXPECT_GT(radial, 0.0) << "outer wall " << i;
    } else {
      EXPECT_LT(radial, 0.0) << "inner wall " << i;
    }
  }
  EXPECT_THROW(MakeTube(5, 6, 1, 8), InternalError);
}

TEST(Primitives, Icosphere) {
  const double r = 7.0;
  double previous_volume = 0;
  for (int s = 0; s <= 3; ++s) {
    const Mesh sphere = MakeIcosphere(r, s);
    EXPECT_EQ(sphere.triangle_count(), 20u * (1u << (2 * s)));
    EXPECT_EQ(sphere.CountBoundaryEdges(), 0u);
    for (const auto& v : sphere.vertices()) EXPECT_NEAR(v.norm(), r, 1e-5);
    ExpectOutwardFrom(sphere, Eigen::Vector3d::Zero());
    const double volume = sphere.SignedVolume();
    EXPECT_GT(volume, previous_volume);  // converges from below
    EXPECT_LT(volume, 4.0 / 3.0 * kPi * r * r * r);
    previous_volume = volume;
  }
  EXPECT_NEAR(previous_volume, 4.0 / 3.0 * kPi * r * r * r, 0.02 * 4.0 / 3.0 * kPi * r * r * r);
}

TEST(Primitives, ConcaveLPrism) {
  // An L of area 3: the 2 x 2 square without its top-right unit square.
  const std::vector<Eigen::Vector2d> l_shape = {{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}};
  const double h = 5.0;
  const Mesh prism = MakePrism(l_shape, h);
  ExpectClosed(prism, 3.0 * h);
  EXPECT_NEAR(prism.area(), 2 * 3.0 + 8.0 * h, 1e-6);  // caps + perimeter 8 times height
  for (std::size_t i = 0; i < prism.triangle_count(); ++i) {
    const Eigen::Vector3d n = prism.face_normals()[i].cast<double>();
    const Eigen::Vector3d c = Centroid(prism, i);
    if (std::abs(n.z()) > 0.5) {
      EXPECT_NEAR(n.z(), c.z() > h / 2 ? 1.0 : -1.0, 1e-6);
    }
  }
  // The cap triangulation covers exactly the polygon.
  const auto caps = TriangulatePolygon(l_shape);
  EXPECT_EQ(caps.size(), l_shape.size() - 2);
  double cap_area = 0;
  for (const auto& t : caps) {
    const Eigen::Vector2d a = l_shape[t[0]], b = l_shape[t[1]], c = l_shape[t[2]];
    const double signed_area = 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
    EXPECT_GT(signed_area, 0.0);
    cap_area += signed_area;
  }
  EXPECT_NEAR(cap_area, 3.0, 1e-12);
}

TEST(Primitives, PrismRejectsClockwisePolygons) {
  const std::vector<Eigen::Vector2d> clockwise = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  EXPECT_THROW(MakePrism(clockwise, 1.0), InternalError);
  EXPECT_THROW(MakePrism({{0, 0}, {1, 0}, {0, 1}}, 0.0), InternalError);
}

TEST(Primitives, RegularPolygon) {
  const auto hexagon = RegularPolygon(6, 2.0);
  ASSERT_EQ(hexagon.size(), 6u);
  EXPECT_TRUE(hexagon[0].isApprox(Eigen::Vector2d(2, 0)));
  for (const auto& p : hexagon) EXPECT_NEAR(p.norm(), 2.0, 1e-12);
  EXPECT_THROW(RegularPolygon(2, 1.0), InternalError);
}

}  // namespace
}  // namespace cadinspect
