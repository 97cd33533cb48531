#include "cadinspect/sim/mesh_screen_files.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <unordered_map>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

// A uniform grid over pore centres for nearest-centre queries.
struct PoreGrid {
  double cell = 1;
  std::unordered_map<long long, std::vector<int>> cells;
  static long long Key(long long x, long long y, long long z) { return (x * 73856093) ^ (y * 19349663) ^ (z * 83492791); }
  long long KeyOf(const Eigen::Vector3d& p, int dx = 0, int dy = 0, int dz = 0) const {
    return Key(static_cast<long long>(std::floor(p.x() / cell)) + dx, static_cast<long long>(std::floor(p.y() / cell)) + dy,
               static_cast<long long>(std::floor(p.z() / cell)) + dz);
  }
};

}  // namespace

void WriteMeshScreenFiles(const MeshScreenModel& model, const std::filesystem::path& folder,
                          const std::set<int>& clogged) {
  std::filesystem::create_directories(folder);
  Json screens = Json::array();
  for (const Part& part : model.assembly.parts) {
    const std::string file = part.name + ".stl";
    WriteFileAtomically(folder / file, StlBinaryBytes(*part.mesh));
    screens.push_back({{"name", part.name}, {"mesh", file}});
  }
  Json pores = Json::array();
  for (const Pore& p : model.pores)
    pores.push_back({{"id", p.id},
                     {"screen", model.assembly.parts[static_cast<std::size_t>(p.screen)].name},
                     {"centre", VectorToJson(p.centre_in_world)},
                     {"axis", VectorToJson(p.axis_in_world)},
                     {"area_mm2", p.area_mm2}});
  Json root = {{"format", kPoreListFormat}, {"screens", screens}, {"pores", pores}};
  if (!clogged.empty()) root["clogged"] = Json(std::vector<int>(clogged.begin(), clogged.end()));
  WriteJsonFile(folder / "pores.json", root);
}

MeshScreenFiles ReadMeshScreenFiles(const std::filesystem::path& path) {
  const JsonNode root = JsonNode::Load(path);
  root.ExpectFormat(kPoreListFormat);
  const std::filesystem::path folder = path.parent_path();
  MeshScreenFiles out;
  MeshScreenModel& model = out.model;
  model.assembly.name = path.parent_path().filename().string().empty() ? "screens" : path.parent_path().filename().string();
  const JsonNode screens = root["screens"];
  if (!screens.IsArray() || screens.Size() == 0) throw InputError(screens.file(), screens.key(), "expected a non-empty array");
  std::map<std::string, int> screen_index;
  for (std::size_t s = 0; s < screens.Size(); ++s) {
    const JsonNode entry = screens.At(s);
    Part part;
    part.name = entry["name"].AsString();
    if (part.name.empty() || screen_index.count(part.name))
      throw InputError(entry.file(), entry["name"].key(), "expected a unique, non-empty screen name");
    const JsonNode mesh = entry["mesh"];
    part.mesh_source = mesh.AsString();
    part.mesh = ReadMesh(ResolveInside(folder, part.mesh_source, entry.file(), mesh.key()));
    part.inspect = true;
    screen_index[part.name] = static_cast<int>(s);
    model.assembly.AddPart(std::move(part));
    ScreenOptions options;
    options.name = model.assembly.parts.back().name;
    model.screens.push_back(options);
  }
  const JsonNode pores = root["pores"];
  if (!pores.IsArray()) throw InputError(pores.file(), pores.key(), "expected an array of pores");
  for (std::size_t i = 0; i < pores.Size(); ++i) {
    const JsonNode p = pores.At(i);
    Pore pore;
    pore.id = p["id"].AsInt();
    if (pore.id != static_cast<int>(i)) throw InputError(p.file(), p["id"].key(), "expected ids 0, 1, 2, ... in order");
    const std::string screen = p["screen"].AsString();
    const auto it = screen_index.find(screen);
    if (it == screen_index.end()) throw InputError(p.file(), p["screen"].key(), "expected the name of a screen");
    pore.screen = it->second;
    const auto c = p["centre"].AsDoubles(3), a = p["axis"].AsDoubles(3);
    pore.centre_in_world = {c[0], c[1], c[2]};
    const Eigen::Vector3d axis(a[0], a[1], a[2]);
    if (!(axis.norm() > 0.5 && axis.norm() < 2)) throw InputError(p.file(), p["axis"].key(), "expected a unit vector");
    pore.axis_in_world = axis.normalized();
    pore.area_mm2 = p["area_mm2"].AsFiniteDouble();
    if (!(pore.area_mm2 > 0)) throw InputError(p.file(), p["area_mm2"].key(), "expected an area > 0");
    pore.diameter_mm = 2 * std::sqrt(pore.area_mm2 / std::numbers::pi);
    model.pores.push_back(pore);
  }
  if (const auto clogged = root.Find("clogged")) {
    for (std::size_t k = 0; k < clogged->Size(); ++k) {
      const int id = clogged->At(k).AsInt();
      if (id < 0 || id >= static_cast<int>(model.pores.size()))
        throw InputError(clogged->file(), clogged->At(k).key(), "expected a pore id");
      out.clogged.insert(id);
    }
  }
  // The pore of each triangle and the top faces, from the geometry.
  for (std::size_t s = 0; s < model.assembly.parts.size(); ++s) {
    const Part& part = model.assembly.parts[s];
    std::vector<int> mine;
    for (const Pore& p : model.pores)
      if (p.screen == static_cast<int>(s)) mine.push_back(p.id);
    // Median nearest-neighbour spacing (sampled), for the assignment radius.
    PoreGrid grid;
    grid.cell = 2.0;
    for (int id : mine) grid.cells[grid.KeyOf(model.pores[static_cast<std::size_t>(id)].centre_in_world)].push_back(id);
    const auto nearest = [&](const Eigen::Vector3d& q, int skip, double* distance) {
      int best = -1;
      double best_d = std::numeric_limits<double>::infinity();
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = grid.cells.find(grid.KeyOf(q, dx, dy, dz));
            if (it == grid.cells.end()) continue;
            for (int id : it->second) {
              if (id == skip) continue;
              const double d = (model.pores[static_cast<std::size_t>(id)].centre_in_world - q).squaredNorm();
              if (d < best_d || (d == best_d && id < best)) {
                best_d = d;
                best = id;
              }
            }
          }
      *distance = std::sqrt(best_d);
      return best;
    };
    std::vector<double> spacing;
    for (std::size_t k = 0; k < mine.size(); k += std::max<std::size_t>(1, mine.size() / 200)) {
      double d = 0;
      if (nearest(model.pores[static_cast<std::size_t>(mine[k])].centre_in_world, mine[k], &d) >= 0) spacing.push_back(d);
    }
    std::sort(spacing.begin(), spacing.end());
    const double radius = spacing.empty() ? 0.0 : 0.75 * spacing[spacing.size() / 2];
    auto triangle_pore = std::make_shared<std::vector<int>>(part.mesh->triangles().size(), -1);
    auto top = std::make_shared<std::vector<int>>();
    const auto& vertices = part.mesh->vertices();
    for (std::size_t t = 0; t < part.mesh->triangles().size(); ++t) {
      const auto& tri = part.mesh->triangles()[t];
      const Eigen::Vector3d centroid = ((vertices[tri[0]] + vertices[tri[1]] + vertices[tri[2]]) / 3.0f).cast<double>();
      double d = 0;
      const int id = nearest(centroid, -1, &d);
      if (id < 0 || d > radius) continue;
      (*triangle_pore)[t] = id;
      const Pore& p = model.pores[static_cast<std::size_t>(id)];
      if (part.mesh->face_normals()[t].cast<double>().dot(p.axis_in_world) > 0.9 &&
          (centroid - p.centre_in_world).dot(p.axis_in_world) > 0)
        top->push_back(static_cast<int>(t));
    }
    model.triangle_pore.push_back(triangle_pore);
    model.top_triangles.push_back(top);
  }
  return out;
}

}  // namespace cadinspect
