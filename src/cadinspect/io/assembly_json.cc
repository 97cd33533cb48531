#include "cadinspect/io/assembly_json.h"

#include <algorithm>
#include <map>
#include <set>

#include "cadinspect/geometry/step_reader.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {

namespace fs = std::filesystem;

AssemblyFile ParseAssemblyFile(const JsonNode& root) {
  root.ExpectFormat(kAssemblyFormat);
  AssemblyFile file;
  file.name = root.GetString("name", "");
  file.units = root.GetString("units", "mm");
  if (file.units != "mm") root["units"].Fail("expected \"mm\"");
  const JsonNode parts = root["parts"];
  if (!parts.IsArray()) parts.Fail("expected an array of parts");
  if (parts.Size() == 0) parts.Fail("expected at least one part");
  std::set<std::string> names;
  for (std::size_t i = 0; i < parts.Size(); ++i) {
    const JsonNode node = parts.At(i);
    if (!node.IsObject()) node.Fail("expected a part object");
    PartEntry entry;
    entry.name = node["name"].AsString();
    if (!IsValidPartName(entry.name))
      node["name"].Fail("expected a name of letters, digits, '_', '-', '.', got \"" +
                        entry.name + "\"");
    if (!names.insert(entry.name).second)
      node["name"].Fail("duplicate part name \"" + entry.name + "\"");
    entry.mesh = node["mesh"].AsString();
    ResolveInside(".", entry.mesh, root.file(), node["mesh"].key());
    entry.world_from_part = ParsePose(node["world_from_part"]);
    entry.inspect = node["inspect"].AsBool();
    if (node.Has("tolerance_mm")) {
      entry.tolerance_mm = node["tolerance_mm"].AsFiniteDouble();
      if (!(entry.tolerance_mm > 0)) node["tolerance_mm"].Fail("expected a length > 0 mm");
    }
    if (node.Has("tolerance_deg")) {
      entry.tolerance_deg = node["tolerance_deg"].AsFiniteDouble();
      if (!(entry.tolerance_deg > 0 && entry.tolerance_deg <= 180)) node["tolerance_deg"].Fail("expected an angle in (0, 180] degrees");
    }
    if (const auto material = node.Find("material")) {
      entry.material.albedo = material->GetDouble("albedo", entry.material.albedo);
      entry.material.specular = material->GetDouble("specular", entry.material.specular);
      entry.material.shininess = material->GetDouble("shininess", entry.material.shininess);
      if (entry.material.albedo < 0 || entry.material.albedo > 1)
        (*material)["albedo"].Fail("expected a number in [0, 1]");
      if (entry.material.specular < 0 || entry.material.specular > 1)
        (*material)["specular"].Fail("expected a number in [0, 1]");
      if (entry.material.shininess < 1)
        (*material)["shininess"].Fail("expected a number >= 1");
    }
    file.parts.push_back(std::move(entry));
  }
  return file;
}

Assembly ReadAssemblyJson(const fs::path& path, const MeshReadOptions& options) {
  const JsonNode root = JsonNode::Load(path);
  const AssemblyFile file = ParseAssemblyFile(root);
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  Assembly assembly;
  assembly.name = file.name.empty() ? folder.filename().string() : file.name;
  std::map<std::string, std::shared_ptr<const Mesh>> meshes;
  for (std::size_t i = 0; i < file.parts.size(); ++i) {
    const PartEntry& entry = file.parts[i];
    const std::string key = "parts[" + std::to_string(i) + "].mesh";
    const fs::path mesh_path = ResolveInside(folder, entry.mesh, path.string(), key);
    auto& mesh = meshes[mesh_path.lexically_normal().string()];
    if (!mesh) {
      try {
        mesh = ReadMesh(mesh_path, options);
      } catch (const InputError& e) {
        throw InputError(path.string(), key,
                         "mesh of part \"" + entry.name + "\" could not be read: " + e.what());
      }
    }
    Part part;
    part.name = entry.name;
    part.mesh = mesh;
    part.mesh_source = entry.mesh;
    part.world_from_part = entry.world_from_part;
    part.inspect = entry.inspect;
    part.tolerance_mm = entry.tolerance_mm;
    part.tolerance_deg = entry.tolerance_deg;
    part.material = entry.material;
    assembly.AddPart(std::move(part));
  }
  return assembly;
}

Assembly ReadAnyAssembly(const fs::path& path, const MeshReadOptions& options) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return ReadAssemblyJson(path / "assembly.json", options);
  if (!fs::exists(path, ec)) throw InputError(path.string(), "", "no such file or folder");
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), ::tolower);
  if (extension == ".json") return ReadAssemblyJson(path, options);
  if (extension == ".step" || extension == ".stp") {
    StepReadOptions step;
    step.chordal_tolerance_mm = options.step_chordal_tolerance_mm;
    step.angular_tolerance_deg = options.step_angular_tolerance_deg;
    return ReadStepAssembly(path, step);
  }
  Assembly assembly;
  assembly.name = SanitizePartName(path.stem().string());
  Part part;
  part.name = assembly.name;
  part.mesh = ReadMesh(path, options);
  part.mesh_source = path.filename().string();
  part.inspect = true;
  assembly.AddPart(std::move(part));
  return assembly;
}

Json AssemblyToJson(const Assembly& assembly, const std::vector<std::string>& mesh_paths) {
  CADINSPECT_CHECK_EQ(mesh_paths.size(), assembly.parts.size());
  Json parts = Json::array();
  for (std::size_t i = 0; i < assembly.parts.size(); ++i) {
    const Part& part = assembly.parts[i];
    parts.push_back({{"name", part.name},
                     {"mesh", mesh_paths[i]},
                     {"world_from_part", PoseToJson(part.world_from_part)},
                     {"inspect", part.inspect},
                     {"material",
                      {{"albedo", part.material.albedo},
                       {"specular", part.material.specular},
                       {"shininess", part.material.shininess}}}});
    if (part.tolerance_mm > 0) parts.back()["tolerance_mm"] = part.tolerance_mm;
    if (part.tolerance_deg > 0) parts.back()["tolerance_deg"] = part.tolerance_deg;
  }
  return {{"format", kAssemblyFormat}, {"name", assembly.name}, {"units", "mm"}, {"parts", parts}};
}

std::vector<std::string> WriteAssemblyFolder(const Assembly& assembly, const fs::path& folder) {
  std::map<const Mesh*, std::string> written;
  std::set<std::string> used_names;
  std::vector<std::string> mesh_paths;
  for (const Part& part : assembly.parts) {
    auto it = written.find(part.mesh.get());
    if (it == written.end()) {
      std::string stem = part.name;
      if (!part.mesh_source.empty() && part.mesh_source.find('#') == std::string::npos)
        stem = SanitizePartName(fs::path(part.mesh_source).stem().string());
      std::string name = "meshes/" + stem + ".stl";
      for (int k = 1; used_names.count(name); ++k)
        name = "meshes/" + stem + "_" + std::to_string(k) + ".stl";
      used_names.insert(name);
      WriteStlBinary(*part.mesh, folder / name);
      it = written.emplace(part.mesh.get(), name).first;
    }
    mesh_paths.push_back(it->second);
  }
  WriteJsonFile(folder / "assembly.json", AssemblyToJson(assembly, mesh_paths));
  return mesh_paths;
}

}  // namespace cadinspect
