#include "cadinspect/geometry/mesh_io.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cstring>
#include <sstream>
#include <utility>
#include <vector>

#include "cadinspect/geometry/step_reader.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/log.h"

namespace cadinspect {
namespace {

namespace fs = std::filesystem;

// "STL", ".stl" -> "stl".
std::string NormalizeExtension(std::string extension) {
  if (!extension.empty() && extension.front() == '.') extension.erase(0, 1);
  for (auto& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

bool IsAssimpFormat(const std::string& extension) {
  return extension == "stl" || extension == "obj" || extension == "ply";
}

// Corners of all triangles of the scene, each mesh placed by its node's accumulated
// transform. Points and lines are ignored.
std::vector<Eigen::Vector3f> SceneCorners(const aiScene& scene) {
  std::vector<Eigen::Vector3f> corners;
  if (scene.mRootNode == nullptr) return corners;
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack = {
      {scene.mRootNode, scene.mRootNode->mTransformation}};
  while (!stack.empty()) {
    const auto [node, world_from_node] = stack.back();
    stack.pop_back();
    for (unsigned m = 0; m < node->mNumMeshes; ++m) {
      const unsigned mesh_index = node->mMeshes[m];
      if (mesh_index >= scene.mNumMeshes || scene.mMeshes[mesh_index] == nullptr) continue;
      const aiMesh& mesh = *scene.mMeshes[mesh_index];
      if (mesh.mVertices == nullptr || mesh.mFaces == nullptr) continue;
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        if (face.mNumIndices != 3 || face.mIndices == nullptr) continue;
        bool in_range = true;
        for (unsigned k = 0; k < 3; ++k) in_range &= face.mIndices[k] < mesh.mNumVertices;
        if (!in_range) continue;
        for (unsigned k = 0; k < 3; ++k) {
          const aiVector3D p = world_from_node * mesh.mVertices[face.mIndices[k]];
          corners.emplace_back(p.x, p.y, p.z);
        }
      }
    }
    // Children pushed in reverse so that they are visited in file order.
    for (unsigned c = node->mNumChildren; c-- > 0;) {
      const aiNode* child = node->mChildren[c];
      if (child != nullptr) stack.emplace_back(child, world_from_node * child->mTransformation);
    }
  }
  return corners;
}

// Size in bytes of a PLY scalar type, 0 when unknown.
std::size_t PlyTypeSize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32" ||
      type == "float" || type == "float32")
    return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

// Assimp 5.2 loops forever on a PLY header without end_header and reads past the end of
// a truncated binary body; both are checked here first. Returns what is wrong, or "".
std::string PlyProblem(std::string_view bytes) {
  struct Property {
    std::size_t size = 0;        // scalar size, or item size of a list
    std::size_t count_size = 0;  // size of a list's count, 0 for a scalar
  };
  struct Element {
    std::uint64_t count = 0;
    std::vector<Property> properties;
  };
  std::vector<Element> elements;
  std::string format;
  std::size_t at = 0;
  bool ended = false;
  while (at < bytes.size() && !ended) {
    std::size_t end = bytes.find('\n', at);
    if (end == std::string_view::npos) end = bytes.size();
    std::string line(bytes.substr(at, end - at));
    at = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // A header is plain text. Other control characters (found by mesh_ply_fuzz: a
    // vertical tab after end_header) separate words for us but not for Assimp, which
    // then never sees the end of the header and loops.
    for (unsigned char c : line)
      if ((c < 0x20 && c != '\t') || c == 0x7f) return "PLY header has a control character";
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "end_header") {
      ended = true;
    } else if (keyword == "format") {
      words >> format;
    } else if (keyword == "element") {
      Element element;
      std::string rest;
      if (!(words >> keyword >> element.count) || (words >> rest))
        return "PLY element line '" + line + "' is malformed";
      // Found by mesh_ply_fuzz: Assimp reads digits glued to the name ("element
      // 111111111111vertex 3") as a count and tries to allocate for it. A name is a word.
      if (!(std::isalpha(static_cast<unsigned char>(keyword[0])) || keyword[0] == '_'))
        return "PLY element name '" + keyword + "' does not start with a letter";
      elements.push_back(element);
    } else if (keyword == "property") {
      if (elements.empty()) return "PLY property before any element";
      std::string type;
      words >> type;
      Property property;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type;
        property.count_size = PlyTypeSize(count_type);
        property.size = PlyTypeSize(item_type);
        if (property.count_size == 0) return "PLY list count type '" + count_type + "' is unknown";
      } else {
        property.size = PlyTypeSize(type);
      }
      if (property.size == 0) return "PLY property line '" + line + "' has an unknown type";
      elements.back().properties.push_back(property);
    }
  }
  if (!ended) return "PLY header has no end_header line";
  if (format == "ascii") {
    // Every value of an ASCII body takes at least two bytes (a digit and a separator).
    std::uint64_t values = 0;
    for (const Element& element : elements) {
      if (element.count > bytes.size()) return "ASCII PLY body is shorter than its element counts";
      values += element.count * std::max<std::size_t>(1, element.properties.size());
    }
    if (values > 2 * (bytes.size() - std::min(at, bytes.size())) + 2) return "ASCII PLY body is shorter than its element counts";
    return "";
  }
  if (format != "binary_little_endian" && format != "binary_big_endian") return "";
  const bool big_endian = format == "binary_big_endian";
  // Walks the binary body: every element instance must be there in full.
  for (const Element& element : elements) {
    if (element.properties.empty()) continue;
    for (std::uint64_t i = 0; i < element.count; ++i) {
      for (const Property& property : element.properties) {
        std::uint64_t items = 1;
        if (property.count_size > 0) {
          if (bytes.size() - std::min(at, bytes.size()) < property.count_size)
            return "binary PLY body is truncated";
          items = 0;
          for (std::size_t k = 0; k < property.count_size; ++k) {
            const std::size_t byte = big_endian ? k : property.count_size - 1 - k;
            items = (items << 8) | static_cast<unsigned char>(bytes[at + byte]);
          }
          at += property.count_size;
        }
        if (items > (bytes.size() - std::min(at, bytes.size())) / property.size)
          return "binary PLY body is truncated";
        at += static_cast<std::size_t>(items) * property.size;
      }
    }
  }
  return "";
}

// What is wrong with the faces of a scene as imported, or "".
std::string FaceProblem(const aiScene& scene) {
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh* mesh = scene.mMeshes == nullptr ? nullptr : scene.mMeshes[m];
    if (mesh == nullptr) return "a mesh of the scene is missing";
    if (mesh->mNumFaces > 0 && mesh->mFaces == nullptr) return "a mesh has no face data";
    for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
      const aiFace& face = mesh->mFaces[f];
      if (face.mNumIndices == 0 || face.mIndices == nullptr) return "a face has no vertex";
      for (unsigned k = 0; k < face.mNumIndices; ++k) {
        if (face.mIndices[k] >= mesh->mNumVertices)
          return "face vertex index " + std::to_string(face.mIndices[k]) + " out of range (" +
                 std::to_string(mesh->mNumVertices) + " vertices)";
      }
    }
  }
  return "";
}

std::shared_ptr<const Mesh> ReadWithAssimp(std::string_view bytes, const std::string& extension,
                                           const std::string& source,
                                           const MeshReadOptions& options) {
  if (bytes.empty()) throw InputError(source, "", "empty file, expected a " + extension + " mesh");
  if (extension == "ply") {
    if (const std::string problem = PlyProblem(bytes); !problem.empty())
      throw InputError(source, "", "expected a readable ply mesh (" + problem + ")");
  }
  Assimp::Importer importer;
  // Only triangulation: welding and degenerate triangles are handled by Mesh.
  // Triangulation runs after the faces are checked: Assimp asserts (aborts) on faces
  // without indices, which truncated files produce.
  const aiScene* scene =
      importer.ReadFileFromMemory(bytes.data(), bytes.size(), 0, extension.c_str());
  if (scene != nullptr) {
    if (const std::string problem = FaceProblem(*scene); !problem.empty())
      throw InputError(source, "", "expected a readable " + extension + " mesh (" + problem + ")");
    scene = importer.ApplyPostProcessing(aiProcess_Triangulate);
  }
  if (scene == nullptr) {
    // Assimp names the in-memory buffer by a magic file name: name the source instead.
    std::string reason = importer.GetErrorString();
    const std::string magic = "$$$___magic___$$$." + extension;  // AI_MEMORYIO_MAGIC_FILENAME
    for (auto at = reason.find(magic); at != std::string::npos; at = reason.find(magic))
      reason.replace(at, magic.size(), fs::path(source).filename().string());
    throw InputError(source, "", "expected a readable " + extension + " mesh (" + reason + ")");
  }
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0)
    throw InputError(source, "", "expected a " + extension + " mesh, the file has no geometry");
  const std::vector<Eigen::Vector3f> corners = SceneCorners(*scene);
  if (corners.empty())
    throw InputError(source, "", "empty mesh: expected triangles in the " + extension + " file");
  auto mesh = std::make_shared<const Mesh>(Mesh::FromSoup(corners, source, options.build));
  if (mesh->dropped_degenerate() > 0)
    Log().debug("{}: dropped {} degenerate triangles", source, mesh->dropped_degenerate());
  return mesh;
}

std::shared_ptr<const Mesh> ReadStepMesh(const fs::path& path, const MeshReadOptions& options) {
  StepReadOptions step;
  step.chordal_tolerance_mm = options.step_chordal_tolerance_mm;
  step.angular_tolerance_deg = options.step_angular_tolerance_deg;
  // The faces are triangulated separately: keep the weld that joins their edges.
  step.build.weld_tolerance_mm =
      std::max(step.build.weld_tolerance_mm, options.build.weld_tolerance_mm);
  step.build.min_triangle_area_mm2 = options.build.min_triangle_area_mm2;
  const Assembly assembly = ReadStepAssembly(path, step);
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Triangle> triangles;
  for (const Part& part : assembly.parts) {
    const auto offset = static_cast<std::uint32_t>(vertices.size());
    for (const auto& v : part.mesh->vertices())
      vertices.push_back((part.world_from_part * v.cast<double>()).cast<float>());
    for (const auto& t : part.mesh->triangles())
      triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
  return std::make_shared<const Mesh>(
      Mesh::FromIndexed(std::move(vertices), std::move(triangles), path.string(), options.build));
}

void AppendFloat(std::string& out, float value) {
  const auto bits = std::bit_cast<std::uint32_t>(value);
  for (int shift = 0; shift < 32; shift += 8) out.push_back(static_cast<char>((bits >> shift) & 0xFF));
}

void AppendUint32(std::string& out, std::uint32_t value) {
  for (int shift = 0; shift < 32; shift += 8) out.push_back(static_cast<char>((value >> shift) & 0xFF));
}

}  // namespace

void MeshReadOptions::Check() const {
  CADINSPECT_CHECK(build.weld_tolerance_mm >= 0)
      << "MeshReadOptions::build.weld_tolerance_mm must be >= 0";
  CADINSPECT_CHECK(build.min_triangle_area_mm2 >= 0)
      << "MeshReadOptions::build.min_triangle_area_mm2 must be >= 0";
  CADINSPECT_CHECK(step_chordal_tolerance_mm > 0)
      << "MeshReadOptions::step_chordal_tolerance_mm must be > 0";
  CADINSPECT_CHECK(step_angular_tolerance_deg > 0 && step_angular_tolerance_deg < 180)
      << "MeshReadOptions::step_angular_tolerance_deg must be in (0, 180)";
}

std::shared_ptr<const Mesh> ReadMesh(const fs::path& path, const MeshReadOptions& options) {
  options.Check();
  const std::string extension = NormalizeExtension(path.extension().string());
  if (extension == "step" || extension == "stp") return ReadStepMesh(path, options);
  if (!IsAssimpFormat(extension)) {
    throw InputError(path.string(), "",
                     "expected a mesh file with extension .stl, .obj, .ply, .step or .stp");
  }
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw InputError(path.string(), "", "expected an existing " + extension + " file");
  const std::string bytes = ReadFileToString(path);
  return ReadWithAssimp(bytes, extension, path.string(), options);
}

std::shared_ptr<const Mesh> ReadMeshFromMemory(std::string_view bytes, const std::string& extension,
                                               const std::string& source_name,
                                               const MeshReadOptions& options) {
  options.Check();
  const std::string normalized = NormalizeExtension(extension);
  if (!IsAssimpFormat(normalized))
    throw InputError(source_name, "", "expected a mesh format stl, obj or ply, got '" +
                                          extension + "'");
  return ReadWithAssimp(bytes, normalized, source_name, options);
}

std::string StlBinaryBytes(const Mesh& mesh) {
  std::string out;
  out.reserve(84 + 50 * mesh.triangle_count());
  // The header must not start with "solid", which readers take for ASCII STL.
  std::string header = "binary STL written by cadinspect, millimetres";
  header.resize(80, ' ');
  out += header;
  AppendUint32(out, static_cast<std::uint32_t>(mesh.triangle_count()));
  const auto& vertices = mesh.vertices();
  const auto& normals = mesh.face_normals();
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) {
    for (int k = 0; k < 3; ++k) AppendFloat(out, normals[i][k]);
    for (auto index : mesh.triangles()[i])
      for (int k = 0; k < 3; ++k) AppendFloat(out, vertices[index][k]);
    out.push_back('\0');  // attribute byte count
    out.push_back('\0');
  }
  return out;
}

void WriteStlBinary(const Mesh& mesh, const fs::path& path) {
  WriteFileAtomically(path, StlBinaryBytes(mesh));
}

}  // namespace cadinspect
