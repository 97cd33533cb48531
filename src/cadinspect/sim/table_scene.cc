#include "cadinspect/sim/table_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

Mesh Merge(const std::vector<Mesh>& pieces, const std::string& name) {
  std::vector<std::pair<const Mesh*, Rigid3>> placed;
  for (const Mesh& m : pieces) placed.emplace_back(&m, Rigid3::Identity());
  return MergeMeshes(placed, name);
}

Mesh CylinderAt(double x, double y, double radius, double height, double z0) {
  return MakeCylinder(radius, height, 40, z0).Transformed(Rigid3::Translation(Eigen::Vector3d(x, y, 0)));
}

Mesh BoxBetween(double x0, double y0, double z0, double x1, double y1, double z1) {
  return MakeBox(Eigen::Vector3d(x1 - x0, y1 - y0, z1 - z0), Eigen::Vector3d(x0, y0, z0));
}

// Rotation that puts the part's side `side` (+x, -x, +y, -y) down.
Eigen::Matrix3d SideDown(int side) {
  switch (side) {
    case 0: return Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
    case 1: return Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
    case 2: return Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
    default: return Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
}

double BoundingRadiusXY(const Mesh& mesh, const Rigid3& world_from_object) {
  double r = 0;
  const Eigen::Vector3d origin = world_from_object.translation();
  for (const Eigen::Vector3f& v : mesh.vertices())
    r = std::max(r, (world_from_object * v.cast<double>() - origin).head<2>().norm());
  return r;
}

Eigen::AlignedBox3d WorldBox(const Mesh& mesh, const Rigid3& world_from_object) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3f& v : mesh.vertices()) box.extend(world_from_object * v.cast<double>());
  return box;
}

// Small raised details on a top face (cast lettering, bolt heads, ejector marks): what
// gives a machined part its keypoints for the eye-in-hand camera. Seeded, inside the
// given rectangles, 2-6 mm across: domes and 1-2 mm blocks.
void AddDetails(std::vector<Mesh>* pieces, const std::vector<Eigen::Vector4d>& areas, double z, int count,
                std::uint64_t seed) {
  Random random(seed);
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector4d& a = areas[static_cast<std::size_t>(i) % areas.size()];  // x0, y0, x1, y1
    const double size = random.Uniform(2, 6), height = random.Uniform(1, 2);
    const double x = random.Uniform(a[0] + size, a[2] - size), y = random.Uniform(a[1] + size, a[3] - size);
    if (i % 2 == 0) {
      // A dome: seen from straight above its facets shade differently (a flat-topped
      // detail on a flat face looks the same grey as the face from there).
      pieces->push_back(MakeIcosphere(0.5 * size, 1).Transformed(Rigid3::Translation(Eigen::Vector3d(x, y, z))));
    } else {
      const double w = size * random.Uniform(0.5, 1.5);
      pieces->push_back(BoxBetween(x - 0.5 * w, y - 0.5 * size, z, x + 0.5 * w, y + 0.5 * size, z + height));
    }
  }
}

}  // namespace

Mesh MakeLocatePartA() {
  const std::vector<Eigen::Vector2d> outline = {{-40, -25}, {40, -25}, {40, 5}, {5, 5}, {5, 25}, {-40, 25}};
  std::vector<Mesh> pieces;
  pieces.push_back(MakePrism(outline, 25));
  pieces.push_back(CylinderAt(-22, 8, 7, 8, 25));    // large boss
  pieces.push_back(CylinderAt(25, -12, 4, 6, 25));   // small boss
  pieces.push_back(BoxBetween(-10, -20, 25, 14, -14, 30));  // rib
  pieces.push_back(BoxBetween(-36, -21, 25, -28, -13, 28));  // pad
  AddDetails(&pieces, {{-38, -23, 3, 3}, {-38, 14, 3, 23}, {12, -23, 38, 3}}, 25, 30, 11);
  return Merge(pieces, "part_a");
}

Mesh MakeLocatePartB() {
  std::vector<Mesh> pieces;
  pieces.push_back(BoxBetween(-52, -37, 0, 52, 37, 12));    // floor
  pieces.push_back(BoxBetween(-52, -37, 12, 52, -29, 40));  // south wall
  pieces.push_back(BoxBetween(-52, 29, 12, 0, 37, 40));     // north wall, west of the notch
  pieces.push_back(BoxBetween(24, 29, 12, 52, 37, 40));     // north wall, east of the notch
  pieces.push_back(BoxBetween(-52, -29, 12, -44, 29, 40));  // west wall
  pieces.push_back(BoxBetween(44, -29, 12, 52, 29, 40));    // east wall
  pieces.push_back(BoxBetween(52, -37, 0, 82, -7, 22));     // ear
  pieces.push_back(CylinderAt(67, -22, 7, 10, 22));         // boss on the ear
  AddDetails(&pieces, {{-52, -37, 52, -29}, {-52, 29, 0, 37}, {24, 29, 52, 37}, {-52, -29, -44, 29}, {44, -29, 52, 29}},
             40, 20, 12);
  return Merge(pieces, "part_b");
}

std::vector<TableModel> LocateSampleModels() {
  TableModel a;
  a.name = "part_a";
  a.mesh = std::make_shared<const Mesh>(MakeLocatePartA());
  a.material = {0.55, 0.15, 30};  // light grey plastic
  TableModel b;
  b.name = "part_b";
  b.mesh = std::make_shared<const Mesh>(MakeLocatePartB());
  b.material = {0.35, 0.2, 20};  // darker housing
  return {a, b};
}

void TableOptions::Check() const {
  if (!(width_mm > 0 && depth_mm > 0 && thickness_mm > 0))
    throw InputError("<options>", "table", "expected a positive width, depth and thickness");
}

void RandomTableOptions::Check() const {
  if (!(fallen_share >= 0 && fallen_share <= 1)) throw InputError("<options>", "fallen_share", "expected 0..1");
  if (!(touch_gap_mm >= 0 && touch_gap_mm < 50)) throw InputError("<options>", "touch_gap_mm", "expected 0..50 mm");
  if (!(min_gap_mm >= 0)) throw InputError("<options>", "min_gap_mm", "expected >= 0");
  if (!(region_x_mm > 0 && region_y_mm > 0)) throw InputError("<options>", "region_x_mm", "expected > 0");
}

Rigid3 RestingPose(const Mesh& mesh, const TablePlacement& placement) {
  const Eigen::Matrix3d down = placement.resting == Resting::kFallen ? SideDown(placement.side) : Eigen::Matrix3d::Identity();
  double min_z = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3f& v : mesh.vertices()) min_z = std::min(min_z, (down * v.cast<double>()).z());
  if (!std::isfinite(min_z)) min_z = 0;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(placement.angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Rigid3(turn * down, Eigen::Vector3d(placement.x_mm, placement.y_mm, -min_z));
}

TableScene MakeTableScene(const std::vector<TableModel>& models, const std::vector<TablePlacement>& placements,
                          const TableOptions& table) {
  table.Check();
  TableScene scene;
  scene.table = table;
  scene.assembly.name = "table_scene";
  Part top;
  top.name = "table";
  top.mesh = std::make_shared<const Mesh>(
      MakeBox(Eigen::Vector3d(table.width_mm, table.depth_mm, table.thickness_mm),
              Eigen::Vector3d(-0.5 * table.width_mm, -0.5 * table.depth_mm, -table.thickness_mm)));
  top.mesh_source = "<table>";
  top.material = table.material;
  scene.assembly.AddPart(top);
  for (std::size_t i = 0; i < placements.size(); ++i) {
    const TablePlacement& p = placements[i];
    if (p.model < 0 || p.model >= static_cast<int>(models.size()))
      throw InputError("<scene>", "placements[" + std::to_string(i) + "].model", "expected a model index below " +
                                                                                 std::to_string(models.size()));
    if (p.side < 0 || p.side > 3)
      throw InputError("<scene>", "placements[" + std::to_string(i) + "].side", "expected 0..3");
    const TableModel& m = models[static_cast<std::size_t>(p.model)];
    Part part;
    part.name = m.name + "_" + std::to_string(i);
    part.mesh = m.mesh;
    part.mesh_source = "<" + m.name + ">";
    part.material = m.material;
    part.inspect = true;
    part.world_from_part = RestingPose(*m.mesh, p);
    scene.model_of_object.push_back(p.model);
    scene.world_from_object.push_back(part.world_from_part);
    scene.assembly.AddPart(std::move(part));
  }
  return scene;
}

std::vector<TablePlacement> RandomPlacements(const std::vector<TableModel>& models, const RandomTableOptions& options,
                                             const TableOptions& table) {
  options.Check();
  table.Check();
  std::vector<int> wanted = options.models;
  if (wanted.empty())
    for (int m = 0; m < static_cast<int>(models.size()); ++m) wanted.push_back(m);
  Random random(options.seed);
  std::vector<TablePlacement> out;
  std::vector<double> radius;
  const double half_x = std::min(0.5 * options.region_x_mm, 0.5 * table.width_mm - options.margin_mm);
  const double half_y = std::min(0.5 * options.region_y_mm, 0.5 * table.depth_mm - options.margin_mm);
  for (std::size_t i = 0; i < wanted.size(); ++i) {
    const int model = wanted[i];
    if (model < 0 || model >= static_cast<int>(models.size()))
      throw InputError("<options>", "models[" + std::to_string(i) + "]", "expected a model index below " +
                                                                         std::to_string(models.size()));
    const Mesh& mesh = *models[static_cast<std::size_t>(model)].mesh;
    bool placed = false;
    for (int attempt = 0; attempt < 500 && !placed; ++attempt) {
      TablePlacement p;
      p.model = model;
      p.angle_rad = random.Uniform(-kPi, kPi);
      p.resting = random.Uniform() < options.fallen_share ? Resting::kFallen : Resting::kUpright;
      p.side = static_cast<int>(random.Below(4));
      p.x_mm = random.Uniform(-half_x, half_x);
      p.y_mm = random.Uniform(-half_y, half_y);
      if (options.touching && i == 1) {
        // Push it against the first object along x: their boxes touch with the gap.
        const Mesh& first = *models[static_cast<std::size_t>(out[0].model)].mesh;
        const Eigen::AlignedBox3d a = WorldBox(first, RestingPose(first, out[0]));
        p.x_mm = 0;
        p.y_mm = out[0].y_mm + random.Uniform(-10, 10);
        const Eigen::AlignedBox3d b = WorldBox(mesh, RestingPose(mesh, p));
        p.x_mm = a.max().x() + options.touch_gap_mm - b.min().x();
        out.push_back(p);
        radius.push_back(BoundingRadiusXY(mesh, RestingPose(mesh, p)));
        placed = true;
        break;
      }
      const double r = BoundingRadiusXY(mesh, RestingPose(mesh, p));
      bool free = true;
      for (std::size_t j = 0; j < out.size() && free; ++j)
        free = std::hypot(out[j].x_mm - p.x_mm, out[j].y_mm - p.y_mm) >= r + radius[j] + options.min_gap_mm;
      if (!free) continue;
      out.push_back(p);
      radius.push_back(r);
      placed = true;
    }
    if (!placed)
      throw InputError("<options>", "region_x_mm", "expected room for " + std::to_string(wanted.size()) + " objects");
  }
  return out;
}

}  // namespace cadinspect
