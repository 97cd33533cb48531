#include "cadinspect/lens/lens_model.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <string>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr char kLensModel[] = "<lens model>";
constexpr int kMaxCellsPerSide = 4000;  // keeps a mistyped grid_mm from exhausting memory

void RequireFinitePositive(double value, const char* field) {
  if (!(std::isfinite(value) && value > 0))
    throw InputError(kLensModel, field, "expected a finite number > 0");
}

void RequireFiniteNonNegative(double value, const char* field) {
  if (!(std::isfinite(value) && value >= 0))
    throw InputError(kLensModel, field, "expected a finite number >= 0");
}

// The partial derivatives of the patch (see the header's equations).
Eigen::Vector3d PartialU(const LensModelOptions& o, double u, double v) {
  const double up = std::max(0.0, u);
  return {0.5 * o.length_mm, 0.5 * o.width_mm * v * (-6.0 * o.taper * std::pow(u, 5)),
          -2.0 * o.bulge_mm * u - 3.0 * o.sweep_mm * up * up};
}

Eigen::Vector3d PartialV(const LensModelOptions& o, double u, double v) {
  return {0.0, 0.5 * o.width_mm * (1.0 - o.taper * std::pow(u, 6)), -2.0 * o.crown_mm * v};
}

// The arc length of a parameter line, by the midpoint rule (fine enough to pick a
// whole number of cells).
template <typename Speed>
double ArcLength(const Speed& speed) {
  constexpr int kSteps = 2000;
  double length = 0;
  for (int i = 0; i < kSteps; ++i) length += speed(-1.0 + 2.0 * (i + 0.5) / kSteps) * 2.0 / kSteps;
  return length;
}

}  // namespace

void LensModelOptions::Check() const {
  RequireFinitePositive(length_mm, "length_mm");
  RequireFinitePositive(width_mm, "width_mm");
  // taper < 1 keeps the ends open (y'_v > 0), which also keeps the normals on the +z side.
  if (!(std::isfinite(taper) && taper >= 0 && taper < 1))
    throw InputError(kLensModel, "taper", "expected 0 <= taper < 1");
  RequireFiniteNonNegative(crown_mm, "crown_mm");
  RequireFiniteNonNegative(bulge_mm, "bulge_mm");
  RequireFiniteNonNegative(sweep_mm, "sweep_mm");
  if (!(std::isfinite(red_u) && red_u > 0 && red_u <= 1))
    throw InputError(kLensModel, "red_u", "expected 0 < red_u <= 1");
  if (!(std::isfinite(red_v) && red_v > 0 && red_v <= 1))
    throw InputError(kLensModel, "red_v", "expected 0 < red_v <= 1");
  if (!(std::isfinite(yellow_scale) && yellow_scale >= 1))
    throw InputError(kLensModel, "yellow_scale", "expected a finite number >= 1");
  RequireFinitePositive(grid_mm, "grid_mm");
  RequireFinitePositive(element_mm, "element_mm");
  const double ratio = element_mm / grid_mm;
  if (ratio < 1 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-6 * ratio)
    throw InputError(kLensModel, "element_mm", "expected a whole multiple of grid_mm");
  if (std::max(length_mm, width_mm) * 2 / grid_mm > kMaxCellsPerSide)
    throw InputError(kLensModel, "grid_mm",
                     "expected at most " + std::to_string(kMaxCellsPerSide) + " cells per side");
}

Eigen::Vector3d LensModel::Point(double u, double v) const {
  const LensModelOptions& o = options;
  const double up = std::max(0.0, u);
  return {0.5 * o.length_mm * u, 0.5 * o.width_mm * v * (1.0 - o.taper * std::pow(u, 6)),
          o.crown_mm * (1.0 - v * v) + o.bulge_mm * (1.0 - u * u) - o.sweep_mm * up * up * up};
}

Eigen::Vector3d LensModel::Normal(double u, double v) const {
  // P_u x P_v has z = L/2 y_v > 0 (taper < 1): it already points to the +z side.
  return PartialU(options, u, v).cross(PartialV(options, u, v)).normalized();
}

LensZone LensModel::ZoneAt(double u, double v) const {
  const double a = u / options.red_u, b = v / options.red_v;
  const double r2 = a * a + b * b;
  if (r2 <= 1) return LensZone::kRed;
  if (r2 <= options.yellow_scale * options.yellow_scale) return LensZone::kYellow;
  return LensZone::kGreen;
}

int LensModel::ElementAt(double u, double v) const {
  CADINSPECT_CHECK(elements_u > 0 && elements_v > 0);
  const int ei = std::clamp(static_cast<int>(std::floor((u + 1) / 2 * elements_u)), 0, elements_u - 1);
  const int ej = std::clamp(static_cast<int>(std::floor((v + 1) / 2 * elements_v)), 0, elements_v - 1);
  return ej * elements_u + ei;
}

LensModel MakeFreeformLens(const LensModelOptions& options) {
  options.Check();
  LensModel lens;
  lens.options = options;
  const LensModelOptions& o = options;

  // Whole elements along each centre line, each a whole number of grid cells; the
  // parameter spacing is uniform, so cells are about grid_mm (longer where the surface
  // is steeper, e.g. in the wrap).
  const int cells_per_element = static_cast<int>(std::lround(o.element_mm / o.grid_mm));
  const double length_u = ArcLength([&](double u) { return PartialU(o, u, 0.0).norm(); });
  const double length_v = ArcLength([&](double v) { return PartialV(o, 0.0, v).norm(); });
  const int elements_u = std::max(1, static_cast<int>(std::lround(length_u / o.element_mm)));
  const int elements_v = std::max(1, static_cast<int>(std::lround(length_v / o.element_mm)));
  const int nu = elements_u * cells_per_element, nv = elements_v * cells_per_element;
  if (std::max(nu, nv) > kMaxCellsPerSide)
    throw InputError(kLensModel, "grid_mm",
                     "expected at most " + std::to_string(kMaxCellsPerSide) + " cells per side");

  auto param = [](int i, int n) { return -1.0 + 2.0 * i / n; };
  std::vector<Eigen::Vector3f> vertices;
  vertices.reserve(static_cast<std::size_t>(nu + 1) * (nv + 1));
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) vertices.push_back(lens.Point(param(i, nu), param(j, nv)).cast<float>());
  auto vertex = [&](int i, int j) { return static_cast<std::uint32_t>(j * (nu + 1) + i); };

  // Cells in raster order (v rows, u fastest), two triangles each, wound (u, then v) so
  // that the right-hand normal is P_u x P_v: the +z side, towards the cameras.
  std::vector<Triangle> triangles;
  triangles.reserve(static_cast<std::size_t>(nu) * nv * 2);
  lens.element_of_triangle.reserve(static_cast<std::size_t>(nu) * nv * 2);
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const std::uint32_t a = vertex(i, j), b = vertex(i + 1, j), c = vertex(i + 1, j + 1),
                          d = vertex(i, j + 1);
      triangles.push_back({a, b, c});
      triangles.push_back({a, c, d});
      const int element = (j / cells_per_element) * elements_u + i / cells_per_element;
      lens.element_of_triangle.push_back(element);
      lens.element_of_triangle.push_back(element);
    }
  }
  auto mesh = std::make_shared<Mesh>(Mesh::FromIndexed(std::move(vertices), triangles, "<freeform lens>"));
  // No cell is degenerate (taper < 1), so triangle i of the mesh is triangle i above.
  CADINSPECT_CHECK_EQ(mesh->triangle_count(), triangles.size());

  const int element_count = elements_u * elements_v;
  std::vector<Eigen::Vector3d> weighted_centre(element_count, Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector3d> weighted_normal(element_count, Eigen::Vector3d::Zero());
  std::vector<double> area(element_count, 0.0);
  const auto& mesh_vertices = mesh->vertices();
  for (std::size_t t = 0; t < mesh->triangles().size(); ++t) {
    const Triangle& tri = mesh->triangles()[t];
    const Eigen::Vector3d p0 = mesh_vertices[tri[0]].cast<double>();
    const Eigen::Vector3d p1 = mesh_vertices[tri[1]].cast<double>();
    const Eigen::Vector3d p2 = mesh_vertices[tri[2]].cast<double>();
    const Eigen::Vector3d cross = (p1 - p0).cross(p2 - p0);  // |cross| = 2 area
    const int e = lens.element_of_triangle[t];
    const double a = 0.5 * cross.norm();
    area[e] += a;
    weighted_centre[e] += a * (p0 + p1 + p2) / 3.0;
    weighted_normal[e] += 0.5 * cross;  // area times the unit normal
  }
  lens.elements_u = elements_u;
  lens.elements_v = elements_v;
  lens.elements.resize(element_count);
  lens.element_uv.resize(element_count);
  for (int ej = 0; ej < elements_v; ++ej) {
    for (int ei = 0; ei < elements_u; ++ei) {
      const int e = ej * elements_u + ei;
      const Eigen::Vector2d uv(-1.0 + 2.0 * (ei + 0.5) / elements_u, -1.0 + 2.0 * (ej + 0.5) / elements_v);
      LensElement& element = lens.elements[e];
      element.area_mm2 = area[e];
      element.centre_in_lens = weighted_centre[e] / area[e];
      element.normal_in_lens = weighted_normal[e].normalized();
      element.zone = lens.ZoneAt(uv.x(), uv.y());
      lens.element_uv[e] = uv;
    }
  }
  lens.mesh = std::move(mesh);
  return lens;
}

}  // namespace cadinspect
