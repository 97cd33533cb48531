#include "cadinspect/sim/true_scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "cadinspect/sim/random.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

std::shared_ptr<const Mesh> WrongMeshFor(const Part& part) {
  ElementKind kind;
  if (ElementKindFromPartName(part.name, &kind)) return MakeElementMesh(kind, 1);
  // Any other part: the same outline, 30 % lower.
  std::vector<Eigen::Vector3f> vertices = part.mesh->vertices();
  const float floor_z = static_cast<float>(part.mesh->bounding_box().min().z());
  for (auto& v : vertices) v.z() = floor_z + 0.7f * (v.z() - floor_z);
  return std::make_shared<const Mesh>(
      Mesh::FromIndexed(std::move(vertices), part.mesh->triangles(), part.name + " (wrong)"));
}

}  // namespace

Truth TrueScene::PartsTruth(const Assembly& nominal) const {
  Truth truth;
  for (const Part& part : nominal.parts) {
    if (!part.inspect) continue;
    truth.parts[part.name] = PartTruth{PartState::kPresent, ""};
  }
  for (const PartDefect& defect : defects) truth.parts[defect.part] = {defect.state, defect.note};
  return truth;
}

TrueScene MakeTrueScene(const Assembly& nominal, const std::vector<PartDefect>& defects) {
  TrueScene scene;
  scene.defects = defects;
  scene.assembly.name = nominal.name;
  for (const PartDefect& defect : defects) {
    const int index = nominal.FindPart(defect.part);
    if (index < 0) throw InputError("<defects>", defect.part, "names no part of the assembly");
    if (!nominal.parts[static_cast<std::size_t>(index)].inspect)
      throw InputError("<defects>", defect.part, "is a context part (inspect false)");
    if (defect.state == PartState::kWrongPart && !defect.replacement)
      throw InputError("<defects>", defect.part, "wrong_part needs a replacement mesh");
    if (std::count_if(defects.begin(), defects.end(),
                      [&](const PartDefect& d) { return d.part == defect.part; }) > 1)
      throw InputError("<defects>", defect.part, "has more than one defect");
  }
  for (const Part& part : nominal.parts) {
    auto it = std::find_if(defects.begin(), defects.end(),
                           [&](const PartDefect& d) { return d.part == part.name; });
    if (it == defects.end()) {
      scene.assembly.AddPart(part);
      continue;
    }
    Part changed = part;
    switch (it->state) {
      case PartState::kMissing: continue;
      case PartState::kMisplaced: changed.world_from_part = part.world_from_part * it->part_from_moved; break;
      case PartState::kWrongPart: changed.mesh = it->replacement; break;
      case PartState::kPresent: break;
    }
    scene.assembly.AddPart(changed);
  }
  return scene;
}

std::vector<PartDefect> MakeRandomDefects(const Assembly& nominal, const RandomDefectOptions& options) {
  std::vector<int> candidates = nominal.InspectedPartIndices();
  const int wanted = options.missing + options.misplaced + options.wrong_part;
  if (options.missing < 0 || options.misplaced < 0 || options.wrong_part < 0)
    throw InputError("<options>", "defects", "expected non-negative counts");
  if (wanted > static_cast<int>(candidates.size()))
    throw InputError("<options>", "defects",
                     "asks for " + std::to_string(wanted) + " defective parts but the assembly has " +
                         std::to_string(candidates.size()) + " inspected parts");
  Random random(options.seed ^ 0xD1FEC7ull);
  for (int i = static_cast<int>(candidates.size()) - 1; i > 0; --i)
    std::swap(candidates[static_cast<std::size_t>(i)], candidates[random.Below(static_cast<std::uint64_t>(i + 1))]);
  std::vector<PartDefect> defects;
  int next = 0;
  auto take = [&]() -> const Part& { return nominal.parts[static_cast<std::size_t>(candidates[static_cast<std::size_t>(next++)])]; };
  for (int i = 0; i < options.missing; ++i) defects.push_back({take().name, PartState::kMissing, {}, nullptr, "removed"});
  for (int i = 0; i < options.misplaced; ++i) {
    const Part& part = take();
    PartDefect defect{part.name, PartState::kMisplaced, {}, nullptr, ""};
    std::ostringstream note;
    note.precision(3);
    if (random.Uniform() < 0.5) {
      const double shift = random.Uniform(options.min_shift_mm, options.max_shift_mm);
      const double direction = random.Uniform(0, 2 * std::numbers::pi);
      defect.part_from_moved = Rigid3::Translation({shift * std::cos(direction), shift * std::sin(direction), 0});
      note << "moved " << shift << " mm in its x-y plane";
    } else {
      const double turn = random.Uniform(options.min_turn_deg, options.max_turn_deg) * (random.Uniform() < 0.5 ? -1 : 1);
      defect.part_from_moved = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), turn * std::numbers::pi / 180);
      note << "turned " << turn << " deg about its z axis";
    }
    defect.note = note.str();
    defects.push_back(defect);
  }
  for (int i = 0; i < options.wrong_part; ++i) {
    const Part& part = take();
    defects.push_back({part.name, PartState::kWrongPart, {}, WrongMeshFor(part), "a different part of the same kind"});
  }
  return defects;
}

std::vector<PartDefect> ParseDefectList(const std::vector<std::string>& items, const Assembly& nominal) {
  std::vector<PartDefect> defects;
  for (const std::string& item : items) {
    std::vector<std::string> fields;
    std::stringstream stream(item);
    for (std::string field; std::getline(stream, field, ':');) fields.push_back(field);
    auto bad = [&](const std::string& what) { throw InputError("--defect", item, what); };
    if (fields.size() < 2) bad("expected name:missing, name:moved:DX,DY,DZ, name:turned:DEG or name:wrong");
    const int index = nominal.FindPart(fields[0]);
    if (index < 0) bad("names no part of the assembly");
    const Part& part = nominal.parts[static_cast<std::size_t>(index)];
    PartDefect defect{part.name, PartState::kMissing, {}, nullptr, item};
    if (fields[1] == "missing" && fields.size() == 2) {
    } else if (fields[1] == "moved" && fields.size() == 3) {
      double d[3] = {0, 0, 0};
      char c1 = 0, c2 = 0;
      std::stringstream values(fields[2]);
      if (!(values >> d[0] >> c1 >> d[1] >> c2 >> d[2]) || c1 != ',' || c2 != ',') bad("expected moved:DX,DY,DZ in mm");
      defect.state = PartState::kMisplaced;
      defect.part_from_moved = Rigid3::Translation({d[0], d[1], d[2]});
    } else if (fields[1] == "turned" && fields.size() == 3) {
      double degrees = 0;
      std::stringstream values(fields[2]);
      if (!(values >> degrees)) bad("expected turned:DEG");
      defect.state = PartState::kMisplaced;
      defect.part_from_moved = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), degrees * std::numbers::pi / 180);
    } else if (fields[1] == "wrong" && fields.size() == 2) {
      defect.state = PartState::kWrongPart;
      defect.replacement = WrongMeshFor(part);
    } else {
      bad("expected name:missing, name:moved:DX,DY,DZ, name:turned:DEG or name:wrong");
    }
    defects.push_back(defect);
  }
  return defects;
}

}  // namespace cadinspect
