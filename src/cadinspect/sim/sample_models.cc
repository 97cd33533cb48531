#include "cadinspect/sim/sample_models.h"

#include <algorithm>
#include <map>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

using Polygon = std::vector<Eigen::Vector2d>;

// Profile in the x-y plane, extruded by `width` and stood up so that the profile lies
// in x-z, the extrusion runs along y, and the part is centred in x-y on z >= 0.
Mesh StandingExtrusion(const Polygon& profile, double width) {
  Mesh prism = MakePrism(profile, width);
  double max_x = 0;
  for (const auto& p : profile) max_x = std::max(max_x, p.x());
  // Rotate about x by +90 deg: (x, y, z) -> (x, -z, y): profile y becomes height z.
  const Rigid3 stand(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
                     Eigen::Vector3d(-max_x / 2, width / 2, 0));
  return prism.Transformed(stand);
}

Mesh Merge(const std::vector<std::pair<Mesh, Rigid3>>& pieces, const std::string& name) {
  std::vector<std::pair<const Mesh*, Rigid3>> placed;
  for (const auto& [mesh, pose] : pieces) placed.emplace_back(&mesh, pose);
  return MergeMeshes(placed, name);
}

struct ElementNames {
  ElementKind kind;
  const char* name;
};
constexpr ElementNames kElementNames[] = {{ElementKind::kLBracket, "l_bracket"},
                                          {ElementKind::kUBracket, "u_bracket"},
                                          {ElementKind::kBolt, "bolt"},
                                          {ElementKind::kClip, "clip"},
                                          {ElementKind::kStandoff, "standoff"}};

}  // namespace

std::string ToString(ElementKind kind) {
  for (const auto& entry : kElementNames)
    if (entry.kind == kind) return entry.name;
  return "element";
}

bool ElementKindFromPartName(const std::string& name, ElementKind* kind) {
  for (const auto& entry : kElementNames) {
    const std::string prefix = std::string(entry.name) + "_";
    if (name.rfind(prefix, 0) == 0) {
      *kind = entry.kind;
      return true;
    }
  }
  return false;
}

void SampleAssemblyOptions::Check() const {
  if (elements < 1) throw InputError("<options>", "elements", "expected at least 1 element");
  if (slots_x < 1 || slots_y < 1) throw InputError("<options>", "slots", "expected at least 1x1 slots");
  if (elements + (cover ? 1 : 0) > slots_x * slots_y)
    throw InputError("<options>", "elements",
                     "expected at most " + std::to_string(slots_x * slots_y - (cover ? 1 : 0)) +
                         " elements for " + std::to_string(slots_x) + "x" +
                         std::to_string(slots_y) + " slots");
  if (ribs < 0 || ribs > 2) throw InputError("<options>", "ribs", "expected 0, 1 or 2 ribs");
  if (plate_length_mm < 60 || plate_width_mm < 60 || plate_thickness_mm <= 0)
    throw InputError("<options>", "plate", "expected a plate of at least 60 x 60 mm");
  if (curve_segments < 6 || curve_segments > 256)
    throw InputError("<options>", "curve_segments", "expected 6..256");
}

std::shared_ptr<const Mesh> MakeElementMesh(ElementKind kind, int variant, int segments) {
  const bool wrong = variant != 0;
  switch (kind) {
    case ElementKind::kLBracket: {
      const double h = wrong ? 20 : 30;
      const Polygon profile = {{0, 0}, {25, 0}, {25, 3}, {3, 3}, {3, h}, {0, h}};
      return std::make_shared<const Mesh>(StandingExtrusion(profile, 20));
    }
    case ElementKind::kUBracket: {
      const double h = wrong ? 12 : 20;
      const Polygon profile = {{0, 0},  {30, 0}, {30, h}, {27, h},
                               {27, 3}, {3, 3},  {3, h},  {0, h}};
      return std::make_shared<const Mesh>(StandingExtrusion(profile, 16));
    }
    case ElementKind::kBolt: {
      // A stud bolt put in from below: a hex nut on the plate and the threaded end.
      const double shaft = wrong ? 11 : 20;
      Mesh nut = MakePrism(RegularPolygon(6, 5.5), 5);
      Mesh end = MakeCylinder(3, shaft, segments);
      return std::make_shared<const Mesh>(
          Merge({{nut, Rigid3()}, {end, Rigid3::Translation({0, 0, 0})}}, "bolt"));
    }
    case ElementKind::kClip: {
      const double h = wrong ? 6 : 10;
      const Polygon profile = {{0, 0},  {6, 0},  {6, h - 2}, {14, h - 2}, {14, 0}, {20, 0},
                               {20, 2}, {16, 2}, {16, h},    {4, h},      {4, 2},  {0, 2}};
      return std::make_shared<const Mesh>(StandingExtrusion(profile, 10));
    }
    case ElementKind::kStandoff: {
      const double h = wrong ? 15 : 25;
      Mesh body = MakePrism(RegularPolygon(6, 4.5), h);
      Mesh collar = MakeCylinder(6, 2, segments);
      return std::make_shared<const Mesh>(Merge({{body, Rigid3()}, {collar, Rigid3()}}, "standoff"));
    }
  }
  CADINSPECT_CHECK(false) << "unknown element kind";
  return nullptr;
}

Assembly MakeSampleAssembly(const SampleAssemblyOptions& options) {
  options.Check();
  Random random(options.seed);
  Assembly assembly;
  assembly.name = "sample_" + std::to_string(options.seed);

  const double length = options.plate_length_mm, width = options.plate_width_mm;
  Part plate;
  plate.name = "base_plate";
  plate.mesh = std::make_shared<const Mesh>(MakeBox(
      {length, width, options.plate_thickness_mm},
      {-length / 2, -width / 2, -options.plate_thickness_mm}));
  plate.mesh_source = "base_plate.stl";
  plate.material = {0.5, 0.1, 20};
  assembly.AddPart(plate);

  // Context ribs along the long edges.
  const double rib_margin = 14.0;
  auto rib_mesh = std::make_shared<const Mesh>(MakeBox({length - 20, 6, 18}, {-(length - 20) / 2, -3, 0}));
  for (int r = 0; r < options.ribs; ++r) {
    Part rib;
    rib.name = "rib_" + std::to_string(r + 1);
    rib.mesh = rib_mesh;
    rib.mesh_source = "rib.stl";
    const double y = (r == 0 ? 1 : -1) * (width / 2 - rib_margin / 2);
    rib.world_from_part = Rigid3::Translation({0, y, 0});
    rib.material = {0.42, 0.15, 30};
    assembly.AddPart(rib);
  }

  // Slots between the ribs; shuffle them deterministically.
  const int slot_count = options.slots_x * options.slots_y;
  std::vector<int> slots(static_cast<std::size_t>(slot_count));
  for (int i = 0; i < slot_count; ++i) slots[static_cast<std::size_t>(i)] = i;
  for (int i = slot_count - 1; i > 0; --i)
    std::swap(slots[static_cast<std::size_t>(i)], slots[random.Below(static_cast<std::uint64_t>(i + 1))]);
  const double inner_width = width - 2 * rib_margin - 10;
  const double pitch_x = length / options.slots_x, pitch_y = inner_width / options.slots_y;
  auto slot_centre = [&](int slot) {
    const int ix = slot % options.slots_x, iy = slot / options.slots_x;
    return Eigen::Vector3d(-length / 2 + pitch_x * (ix + 0.5), -inner_width / 2 + pitch_y * (iy + 0.5), 0);
  };

  // Element kinds: every kind appears before any repeats, in a seeded order.
  constexpr int kKinds = 5;
  int kind_order[kKinds] = {0, 1, 2, 3, 4};
  for (int i = kKinds - 1; i > 0; --i) std::swap(kind_order[i], kind_order[random.Below(static_cast<std::uint64_t>(i + 1))]);
  std::map<ElementKind, std::shared_ptr<const Mesh>> meshes;
  std::map<ElementKind, int> counts;
  const double jitter = std::min(pitch_x, pitch_y) * 0.08;
  for (int e = 0; e < options.elements; ++e) {
    const auto kind = static_cast<ElementKind>(kind_order[e % kKinds]);
    auto& mesh = meshes[kind];
    if (!mesh) mesh = MakeElementMesh(kind, 0, options.curve_segments);
    Part part;
    part.name = ToString(kind) + "_" + std::to_string(++counts[kind]);
    part.mesh = mesh;
    part.mesh_source = ToString(kind) + ".stl";
    const Eigen::Vector3d centre = slot_centre(slots[static_cast<std::size_t>(e)]) +
                                   Eigen::Vector3d(random.Uniform(-jitter, jitter),
                                                   random.Uniform(-jitter, jitter), 0);
    const double angle = std::numbers::pi / 2 * static_cast<double>(random.Below(4)) +
                         random.Uniform(-0.17, 0.17);
    part.world_from_part =
        Rigid3(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix(), centre);
    part.inspect = true;
    part.material = {0.78, 0.45, 60};
    assembly.AddPart(part);
  }

  if (options.cover) {
    Part cover;
    cover.name = "cover_1";
    const double cx = std::min(pitch_x * 0.7, 60.0), cy = std::min(pitch_y * 0.7, 45.0);
    cover.mesh = std::make_shared<const Mesh>(MakeBox({cx, cy, 14}, {-cx / 2, -cy / 2, 0}));
    cover.mesh_source = "cover.stl";
    cover.world_from_part = Rigid3::Translation(slot_centre(slots[static_cast<std::size_t>(options.elements)]));
    cover.material = {0.3, 0.2, 25};
    assembly.AddPart(cover);
  }
  return assembly;
}

}  // namespace cadinspect
