#include "cadinspect/sim/mesh_screens.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

// The screen's mid-surface S(u, v) and its unit normal, in the screen frame.
struct Surface {
  ScreenShape shape;
  double radius;
  Eigen::Vector3d Point(double u, double v) const {
    switch (shape) {
      case ScreenShape::kFlat: return {u, v, 0};
      case ScreenShape::kCylinder: return {radius * std::sin(u / radius), v, radius * std::cos(u / radius) - radius};
      case ScreenShape::kSaddle: return {u, v, (u * u - v * v) / (2 * radius)};
    }
    return {u, v, 0};
  }
  Eigen::Vector3d Normal(double u, double v) const {
    switch (shape) {
      case ScreenShape::kFlat: return Eigen::Vector3d::UnitZ();
      case ScreenShape::kCylinder: return {std::sin(u / radius), 0, std::cos(u / radius)};
      case ScreenShape::kSaddle: return Eigen::Vector3d(-u / radius, v / radius, 1).normalized();
    }
    return Eigen::Vector3d::UnitZ();
  }
  // Area scale of the (u, v) parameters at (u, v): sqrt(det g).
  double AreaScale(double u, double v) const {
    if (shape != ScreenShape::kSaddle) return 1.0;
    const double a = u / radius, b = -v / radius;
    return std::sqrt(1 + a * a + b * b);
  }
};

// Cell boundaries along one axis from -half to half: a solid border cell at each end,
// then cells whose widths vary smoothly around the pitch.
std::vector<double> Breaks(double half, const ScreenOptions& o, double phase) {
  std::vector<double> b = {-half};
  double x = -half + o.border_mm;
  const double end = half - o.border_mm;
  b.push_back(x);
  for (;;) {
    const double w = o.pitch_mm * (1 + o.pitch_variation * std::sin(2 * kPi * x / 30.0 + phase));
    if (x + w > end + 1e-9) break;
    x += w;
    b.push_back(x);
  }
  b.push_back(half);  // the leftover joins the far border
  return b;
}

struct Builder {
  const Surface& surface;
  const Rigid3& world_from_screen;
  double half_thickness;
  std::vector<Eigen::Vector3f> corners;
  std::vector<int> triangle_pore;
  std::vector<int> top;

  Eigen::Vector3f At(const Eigen::Vector2d& uv, double side) const {
    const Eigen::Vector3d p = surface.Point(uv.x(), uv.y()) + side * half_thickness * surface.Normal(uv.x(), uv.y());
    return (world_from_screen * p).cast<float>();
  }
  // A triangle of (u, v) points on the top (side +1, counter-clockwise seen from +normal)
  // or the bottom (side -1, reversed).
  void Face(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c, double side, int pore) {
    if (side > 0) top.push_back(static_cast<int>(triangle_pore.size()));
    corners.push_back(At(a, side));
    if (side > 0) {
      corners.push_back(At(b, side));
      corners.push_back(At(c, side));
    } else {
      corners.push_back(At(c, side));
      corners.push_back(At(b, side));
    }
    triangle_pore.push_back(pore);
  }
  // A wall quad between the top and bottom copies of the (u, v) segment a-b.
  void Wall(const Eigen::Vector2d& a, const Eigen::Vector2d& b, int pore) {
    const Eigen::Vector3f at = At(a, 1), bt = At(b, 1), ab = At(a, -1), bb = At(b, -1);
    for (const Eigen::Vector3f& p : {at, ab, bb}) corners.push_back(p);
    triangle_pore.push_back(pore);
    for (const Eigen::Vector3f& p : {at, bb, bt}) corners.push_back(p);
    triangle_pore.push_back(pore);
  }
};

}  // namespace

std::string ToString(ScreenShape shape) {
  switch (shape) {
    case ScreenShape::kFlat: return "flat";
    case ScreenShape::kCylinder: return "cylinder";
    case ScreenShape::kSaddle: return "saddle";
  }
  return "flat";
}

void ScreenOptions::Check() const {
  if (!(width_mm > 0 && height_mm > 0 && width_mm <= 2000 && height_mm <= 2000))
    throw InputError("<options>", "width_mm/height_mm", "expected 0..2000 mm");
  if (!(thickness_mm > 0)) throw InputError("<options>", "thickness_mm", "expected > 0");
  if (!(pore_area_mm2 > 0)) throw InputError("<options>", "pore_area_mm2", "expected > 0");
  if (pore_sides < 8 || pore_sides % 8 != 0) throw InputError("<options>", "pore_sides", "expected a multiple of 8");
  if (!(pitch_mm > 0 && pitch_variation >= 0 && pitch_variation < 0.5 && jitter >= 0))
    throw InputError("<options>", "pitch_mm/pitch_variation/jitter", "expected pitch > 0, variation 0..0.5, jitter >= 0");
  if (!(border_mm > 0 && 2 * border_mm < std::min(width_mm, height_mm)))
    throw InputError("<options>", "border_mm", "expected > 0 and less than half the screen");
  if (!(radius_mm > 0)) throw InputError("<options>", "radius_mm", "expected > 0");
  if (shape == ScreenShape::kCylinder && width_mm / radius_mm > 1.9 * kPi)
    throw InputError("<options>", "width_mm", "expected a cylinder arc shorter than a full turn");
  // The pore must fit its smallest cell, jitter included.
  const double radius = std::sqrt(pore_area_mm2 / (0.5 * pore_sides * std::sin(2 * kPi / pore_sides)));
  const double room = 0.5 * pitch_mm * (1 - pitch_variation) - jitter * pitch_mm;
  if (!(radius < 0.95 * room))
    throw InputError("<options>", "pitch_mm", "expected cells large enough for the pore (pitch, variation, jitter)");
}

int MeshScreenModel::PoreOfTriangle(int part, int triangle) const {
  if (part < 0 || part >= static_cast<int>(triangle_pore.size()) || !triangle_pore[static_cast<std::size_t>(part)])
    return -1;
  const auto& map = *triangle_pore[static_cast<std::size_t>(part)];
  if (triangle < 0 || triangle >= static_cast<int>(map.size())) return -1;
  return map[static_cast<std::size_t>(triangle)];
}

MeshScreenModel MakeMeshScreenModel(const std::vector<ScreenOptions>& screens, const std::set<int>& clogged) {
  MeshScreenModel model;
  model.assembly.name = screens.size() == 1 ? screens[0].name : "mold";
  for (const ScreenOptions& o : screens) {
    o.Check();
    const int screen = static_cast<int>(model.screens.size());
    const Surface surface{o.shape, o.radius_mm};
    Random random(Random::Mix(o.seed * 7919 + 13));
    const std::vector<double> us = Breaks(0.5 * o.width_mm, o, random.Uniform(0, 2 * kPi));
    const std::vector<double> vs = Breaks(0.5 * o.height_mm, o, random.Uniform(0, 2 * kPi));
    Builder builder{surface, o.world_from_screen, 0.5 * o.thickness_mm, {}, {}, {}};
    const int n = o.pore_sides, per_segment = n / 8;
    const double circumradius = std::sqrt(o.pore_area_mm2 / (0.5 * n * std::sin(2 * kPi / n)));
    const std::size_t cu = us.size() - 1, cv = vs.size() - 1;
    for (std::size_t j = 0; j < cv; ++j)
      for (std::size_t i = 0; i < cu; ++i) {
        const double u0 = us[i], u1 = us[i + 1], v0 = vs[j], v1 = vs[j + 1];
        const double um = 0.5 * (u0 + u1), vm = 0.5 * (v0 + v1);
        // Boundary points counter-clockwise from the right side's midpoint.
        const std::array<Eigen::Vector2d, 8> boundary = {Eigen::Vector2d(u1, vm), {u1, v1}, {um, v1}, {u0, v1},
                                                         {u0, vm},                {u0, v0}, {um, v0}, {u1, v0}};
        const bool border = i == 0 || j == 0 || i + 1 == cu || j + 1 == cv;
        int pore = -1;
        Eigen::Vector2d centre(um, vm);
        if (!border) {
          centre += o.jitter * o.pitch_mm * Eigen::Vector2d(random.Uniform(-1, 1), random.Uniform(-1, 1));
          Pore p;
          p.id = static_cast<int>(model.pores.size());
          p.screen = screen;
          p.centre_in_world = o.world_from_screen * surface.Point(centre.x(), centre.y());
          p.axis_in_world = o.world_from_screen.Rotate(surface.Normal(centre.x(), centre.y()));
          p.area_mm2 = o.pore_area_mm2;
          p.diameter_mm = 2 * std::sqrt(o.pore_area_mm2 / kPi);
          model.pores.push_back(p);
          pore = p.id;
        }
        const bool solid = border || clogged.count(pore) > 0;
        if (solid) {
          const Eigen::Vector2d c(um, vm);
          for (int k = 0; k < 8; ++k)
            for (double side : {1.0, -1.0}) builder.Face(c, boundary[k], boundary[(k + 1) % 8], side, pore);
        } else {
          // The pore polygon in (u, v), scaled so that its area on the surface is the designed one.
          const double r = circumradius / std::sqrt(surface.AreaScale(centre.x(), centre.y()));
          std::vector<Eigen::Vector2d> polygon(static_cast<std::size_t>(n));
          for (int k = 0; k < n; ++k) {
            const double a = 2 * kPi * k / n;
            polygon[static_cast<std::size_t>(k)] = centre + r * Eigen::Vector2d(std::cos(a), std::sin(a));
          }
          for (int k = 0; k < 8; ++k) {
            const Eigen::Vector2d& b0 = boundary[k];
            const Eigen::Vector2d& b1 = boundary[(k + 1) % 8];
            for (int m = 0; m < per_segment; ++m) {
              const Eigen::Vector2d& p0 = polygon[static_cast<std::size_t>(k * per_segment + m)];
              const Eigen::Vector2d& p1 = polygon[static_cast<std::size_t>((k * per_segment + m + 1) % n)];
              for (double side : {1.0, -1.0}) builder.Face(b0, p1, p0, side, pore);
            }
            const Eigen::Vector2d& last = polygon[static_cast<std::size_t>(((k + 1) * per_segment) % n)];
            for (double side : {1.0, -1.0}) builder.Face(b0, b1, last, side, pore);
          }
          for (int k = 0; k < n; ++k)
            builder.Wall(polygon[static_cast<std::size_t>((k + 1) % n)], polygon[static_cast<std::size_t>(k)], pore);
        }
        // The sheet's outer edge.
        if (i == 0) {
          builder.Wall(boundary[4], boundary[3], -1);
          builder.Wall(boundary[5], boundary[4], -1);
        }
        if (i + 1 == cu) {
          builder.Wall(boundary[0], boundary[7], -1);
          builder.Wall(boundary[1], boundary[0], -1);
        }
        if (j == 0) {
          builder.Wall(boundary[6], boundary[5], -1);
          builder.Wall(boundary[7], boundary[6], -1);
        }
        if (j + 1 == cv) {
          builder.Wall(boundary[2], boundary[1], -1);
          builder.Wall(boundary[3], boundary[2], -1);
        }
      }
    MeshBuildOptions build;
    build.min_triangle_area_mm2 = 0;  // keep every triangle: triangle_pore follows their order
    auto mesh = std::make_shared<const Mesh>(Mesh::FromSoup(builder.corners, o.name, build));
    CADINSPECT_CHECK(mesh->triangles().size() == builder.triangle_pore.size())
        << "mesh screen " << o.name << ": " << mesh->triangles().size() << " triangles for "
        << builder.triangle_pore.size() << " generated";
    Part part;
    part.name = o.name;
    part.mesh = mesh;
    part.mesh_source = "generated:" + ToString(o.shape);
    part.inspect = true;
    part.material.albedo = 0.3;
    model.assembly.AddPart(std::move(part));
    model.triangle_pore.push_back(std::make_shared<const std::vector<int>>(std::move(builder.triangle_pore)));
    model.top_triangles.push_back(std::make_shared<const std::vector<int>>(std::move(builder.top)));
    model.screens.push_back(o);
  }
  return model;
}

MeshScreenModel MakeMeshScreen(const ScreenOptions& options, const std::set<int>& clogged) {
  return MakeMeshScreenModel({options}, clogged);
}

std::vector<ScreenOptions> SampleAScreens(std::uint64_t seed) {
  // A flat 62 x 62 mm top at z = 35.7 mm (its upper face) and four cylindrical sides
  // (radius 40 mm, arc 84°) curving from its edges down to the table, 142 mm across.
  std::vector<ScreenOptions> out;
  ScreenOptions top;
  top.name = "top";
  top.width_mm = top.height_mm = 62;
  top.pitch_mm = 1.1;
  top.pore_sides = 16;
  top.seed = seed;
  top.world_from_screen = Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 35.7 - 0.5 * top.thickness_mm));
  out.push_back(top);
  const double radius = 40, arc_deg = 84;
  const char* names[] = {"side_east", "side_north", "side_west", "side_south"};
  for (int k = 0; k < 4; ++k) {
    ScreenOptions side = top;
    side.name = names[k];
    side.shape = ScreenShape::kCylinder;
    side.radius_mm = radius;
    side.width_mm = radius * arc_deg * kPi / 180;  // along the arc (u)
    side.height_mm = 62;                           // along the top's edge (v)
    side.seed = seed * 31 + static_cast<std::uint64_t>(k) + 1;
    // Screen frame: the arc's centre line at u = 0 is at 42° down the quarter circle
    // whose centre is 40 mm below the top's edge.
    const Rigid3 about_z = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), k * kPi / 2);
    const Rigid3 centre(Eigen::Matrix3d::Identity(), Eigen::Vector3d(31, 0, 35.7 - 0.5 * top.thickness_mm - radius));
    const Rigid3 tilt = Rigid3::AxisAngle(Eigen::Vector3d::UnitY(), 0.5 * arc_deg * kPi / 180);
    const Rigid3 lift(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, radius));
    side.world_from_screen = about_z * centre * tilt * lift;
    out.push_back(side);
  }
  return out;
}

std::vector<ScreenOptions> SampleBScreens(std::uint64_t seed) {
  ScreenOptions flat;
  flat.name = "flat";
  flat.width_mm = flat.height_mm = 88;
  flat.pitch_mm = 1.1;
  flat.pore_sides = 16;
  flat.seed = seed;
  return {flat};
}

void CloggingOptions::Check() const {
  if (singles < 0 || clusters < 0 || cluster_size < 1)
    throw InputError("<options>", "clogging", "expected singles >= 0, clusters >= 0, cluster_size >= 1");
}

std::set<int> ChooseCloggedPores(const MeshScreenModel& nominal, const CloggingOptions& options) {
  options.Check();
  std::set<int> out;
  const int count = static_cast<int>(nominal.pores.size());
  if (count == 0) return out;
  Random random(Random::Mix(options.seed * 104729 + 7));
  const int wanted_singles = std::min(options.singles, count / 2);
  for (int c = 0; c < options.clusters && static_cast<int>(out.size()) < count / 2; ++c) {
    const Pore& seed = nominal.pores[static_cast<std::size_t>(static_cast<int>(random.Below(static_cast<std::uint64_t>(count))))];
    // The cluster: the seed's nearest pores on its screen.
    std::vector<std::pair<double, int>> near;
    for (const Pore& p : nominal.pores)
      if (p.screen == seed.screen) {
        const double d = (p.centre_in_world - seed.centre_in_world).squaredNorm();
        if (d < 25 * seed.diameter_mm * seed.diameter_mm * options.cluster_size) near.emplace_back(d, p.id);
      }
    std::sort(near.begin(), near.end());
    for (int k = 0; k < std::min<int>(options.cluster_size, static_cast<int>(near.size())); ++k)
      out.insert(near[static_cast<std::size_t>(k)].second);
  }
  // Singles: away from the clusters and from each other (no clogged pore within 4 pore diameters).
  int singles = 0, attempts = 0;
  while (singles < wanted_singles && attempts < 100 * (wanted_singles + 1)) {
    ++attempts;
    const Pore& p = nominal.pores[static_cast<std::size_t>(static_cast<int>(random.Below(static_cast<std::uint64_t>(count))))];
    bool isolated = true;
    for (int q : out)
      if ((nominal.pores[static_cast<std::size_t>(q)].centre_in_world - p.centre_in_world).norm() < 4 * p.diameter_mm) {
        isolated = false;
        break;
      }
    if (!isolated) continue;
    out.insert(p.id);
    ++singles;
  }
  return out;
}

cv::Mat BacklitFromBuffers(const cv::Mat& part_id, const cv::Mat& normal, const BacklightOptions& options) {
  CADINSPECT_CHECK(part_id.type() == CV_32S && normal.type() == CV_32FC3 && part_id.size() == normal.size())
      << "BacklitFromBuffers needs part_id (CV_32S) and normal (CV_32FC3) of one size";
  cv::Mat out(part_id.size(), CV_32F);
  for (int y = 0; y < out.rows; ++y) {
    const int* part = part_id.ptr<int>(y);
    const cv::Vec3f* n = normal.ptr<cv::Vec3f>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < out.cols; ++x)
      o[x] = part[x] < 0 ? static_cast<float>(options.backlight)
                         : static_cast<float>(options.material + options.material_shading * std::abs(n[x][2]));
  }
  return out;
}

cv::Mat RenderBacklit(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                      const BacklightOptions& options) {
  RenderOptions render;
  render.depth = render.triangle_id = render.shaded = false;
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, render);
  return BacklitFromBuffers(buffers.part_id, buffers.normal, options);
}

}  // namespace cadinspect
