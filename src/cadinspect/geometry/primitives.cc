#include "cadinspect/geometry/primitives.h"

#include <cmath>
#include <map>
#include <numbers>

#include "cadinspect/util/check.h"

namespace cadinspect {
namespace {

using Vec3f = Eigen::Vector3f;

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

bool InsideTriangle(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                    const Eigen::Vector2d& c) {
  return Cross2(a, b, p) >= 0 && Cross2(b, c, p) >= 0 && Cross2(c, a, p) >= 0;
}

}  // namespace

Mesh MakeBox(const Eigen::Vector3d& size, const Eigen::Vector3d& min_corner) {
  CADINSPECT_CHECK(size.minCoeff() > 0) << "box size must be positive";
  std::vector<Vec3f> v;
  for (int i = 0; i < 8; ++i) {
    v.push_back((min_corner + Eigen::Vector3d((i & 1) ? size.x() : 0, (i & 2) ? size.y() : 0,
                                              (i & 4) ? size.z() : 0))
                    .cast<float>());
  }
  // Faces as quads (outward, CCW seen from outside).
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  std::vector<Triangle> t;
  for (const auto& q : quads) {
    t.push_back({static_cast<std::uint32_t>(q[0]), static_cast<std::uint32_t>(q[1]),
                 static_cast<std::uint32_t>(q[2])});
    t.push_back({static_cast<std::uint32_t>(q[0]), static_cast<std::uint32_t>(q[2]),
                 static_cast<std::uint32_t>(q[3])});
  }
  return Mesh::FromIndexed(std::move(v), std::move(t), "box");
}

Mesh MakeCenteredBox(const Eigen::Vector3d& size) { return MakeBox(size, -0.5 * size); }

std::vector<Eigen::Vector2d> RegularPolygon(int corners, double radius) {
  CADINSPECT_CHECK_GE(corners, 3);
  std::vector<Eigen::Vector2d> polygon;
  for (int i = 0; i < corners; ++i) {
    const double a = 2.0 * std::numbers::pi * i / corners;
    polygon.emplace_back(radius * std::cos(a), radius * std::sin(a));
  }
  return polygon;
}

std::vector<Triangle> TriangulatePolygon(const std::vector<Eigen::Vector2d>& polygon) {
  const std::size_t n = polygon.size();
  CADINSPECT_CHECK_GE(n, 3u);
  std::vector<std::uint32_t> remaining(n);
  for (std::size_t i = 0; i < n; ++i) remaining[i] = static_cast<std::uint32_t>(i);
  std::vector<Triangle> triangles;
  std::size_t guard = 0;
  while (remaining.size() > 3) {
    CADINSPECT_CHECK(guard++ < 4 * n * n) << "polygon is not simple or not counter-clockwise";
    const std::size_t m = remaining.size();
    bool clipped = false;
    for (std::size_t i = 0; i < m; ++i) {
      const auto ia = remaining[(i + m - 1) % m], ib = remaining[i], ic = remaining[(i + 1) % m];
      const auto &a = polygon[ia], &b = polygon[ib], &c = polygon[ic];
      if (Cross2(a, b, c) <= 1e-12) continue;  // reflex or flat corner
      bool ear = true;
      for (auto j : remaining) {
        if (j == ia || j == ib || j == ic) continue;
        if (InsideTriangle(polygon[j], a, b, c)) {
          ear = false;
          break;
        }
      }
      if (!ear) continue;
      triangles.push_back({ia, ib, ic});
      remaining.erase(remaining.begin() + static_cast<std::ptrdiff_t>(i));
      clipped = true;
      break;
    }
    CADINSPECT_CHECK(clipped) << "polygon is not simple or not counter-clockwise";
  }
  triangles.push_back({remaining[0], remaining[1], remaining[2]});
  return triangles;
}

Mesh MakePrism(const std::vector<Eigen::Vector2d>& polygon, double height) {
  CADINSPECT_CHECK_GT(height, 0.0);
  const auto n = static_cast<std::uint32_t>(polygon.size());
  std::vector<Vec3f> v;
  for (const auto& p : polygon) v.emplace_back(float(p.x()), float(p.y()), 0.0f);
  for (const auto& p : polygon) v.emplace_back(float(p.x()), float(p.y()), float(height));
  std::vector<Triangle> t;
  for (const auto& cap : TriangulatePolygon(polygon)) {
    t.push_back({cap[0], cap[2], cap[1]});              // bottom faces -z
    t.push_back({cap[0] + n, cap[1] + n, cap[2] + n});  // top faces +z
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t j = (i + 1) % n;
    t.push_back({i, j, j + n});
    t.push_back({i, j + n, i + n});
  }
  return Mesh::FromIndexed(std::move(v), std::move(t), "prism");
}

Mesh MakeCylinder(double radius, double height, int segments, double z0) {
  CADINSPECT_CHECK(radius > 0 && height > 0);
  const auto polygon = RegularPolygon(segments, radius);
  Mesh prism = MakePrism(polygon, height);
  if (z0 == 0.0) return prism;
  return prism.Transformed(Rigid3::Translation({0, 0, z0}));
}

Mesh MakeTube(double outer_radius, double inner_radius, double height, int segments) {
  CADINSPECT_CHECK(outer_radius > inner_radius && inner_radius > 0 && height > 0);
  CADINSPECT_CHECK_GE(segments, 3);
  const auto n = static_cast<std::uint32_t>(segments);
  std::vector<Vec3f> v;
  // rings: outer bottom, outer top, inner bottom, inner top
  for (int ring = 0; ring < 4; ++ring) {
    const double r = ring < 2 ? outer_radius : inner_radius;
    const double z = (ring % 2) ? height : 0.0;
    for (int i = 0; i < segments; ++i) {
      const double a = 2.0 * std::numbers::pi * i / segments;
      v.emplace_back(float(r * std::cos(a)), float(r * std::sin(a)), float(z));
    }
  }
  std::vector<Triangle> t;
  auto ob = [&](std::uint32_t i) { return i % n; };
  auto ot = [&](std::uint32_t i) { return n + i % n; };
  auto ib = [&](std::uint32_t i) { return 2 * n + i % n; };
  auto it = [&](std::uint32_t i) { return 3 * n + i % n; };
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t j = i + 1;
    t.push_back({ob(i), ob(j), ot(j)});  // outer wall, outward
    t.push_back({ob(i), ot(j), ot(i)});
    t.push_back({ib(i), it(j), ib(j)});  // inner wall, facing the axis
    t.push_back({ib(i), it(i), it(j)});
    t.push_back({ot(i), ot(j), it(j)});  // top ring, +z
    t.push_back({ot(i), it(j), it(i)});
    t.push_back({ob(i), ib(j), ob(j)});  // bottom ring, -z
    t.push_back({ob(i), ib(i), ib(j)});
  }
  return Mesh::FromIndexed(std::move(v), std::move(t), "tube");
}

Mesh MakeIcosphere(double radius, int subdivisions) {
  CADINSPECT_CHECK(radius > 0 && subdivisions >= 0 && subdivisions <= 8);
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, phi, 0}, {1, phi, 0},  {-1, -phi, 0}, {1, -phi, 0},
                                    {0, -1, phi}, {0, 1, phi},  {0, -1, -phi}, {0, 1, -phi},
                                    {phi, 0, -1}, {phi, 0, 1},  {-phi, 0, -1}, {-phi, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Triangle> t = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                             {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                             {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                             {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> midpoints;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const auto index = static_cast<std::uint32_t>(v.size() - 1);
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<Triangle> finer;
    finer.reserve(t.size() * 4);
    for (const auto& tri : t) {
      const auto ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                 ca = midpoint(tri[2], tri[0]);
      finer.push_back({tri[0], ab, ca});
      finer.push_back({tri[1], bc, ab});
      finer.push_back({tri[2], ca, bc});
      finer.push_back({ab, bc, ca});
    }
    t = std::move(finer);
  }
  std::vector<Vec3f> vf;
  vf.reserve(v.size());
  for (const auto& p : v) vf.push_back((radius * p).cast<float>());
  return Mesh::FromIndexed(std::move(vf), std::move(t), "icosphere");
}

}  // namespace cadinspect
