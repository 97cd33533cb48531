#include "cadinspect/geometry/mesh.h"

#include <cmath>
#include <cstring>
#include <unordered_map>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

struct CellKey {
  std::int64_t x, y, z;
  bool operator==(const CellKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct CellHash {
  std::size_t operator()(const CellKey& k) const {
    std::uint64_t h = static_cast<std::uint64_t>(k.x) * 0x9E3779B97F4A7C15ull;
    h ^= static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

CellKey BitsKey(const Eigen::Vector3f& p) {
  // +0.0 and -0.0 are the same point.
  auto bits = [](float f) {
    if (f == 0.0f) f = 0.0f;
    std::int32_t i;
    std::memcpy(&i, &f, sizeof i);
    return static_cast<std::int64_t>(i);
  };
  return {bits(p.x()), bits(p.y()), bits(p.z())};
}

}  // namespace

Mesh Mesh::FromIndexed(std::vector<Eigen::Vector3f> vertices, std::vector<Triangle> triangles,
                       const std::string& source, const MeshBuildOptions& options) {
  for (const auto& v : vertices) {
    if (!v.allFinite()) throw InputError(source, "", "mesh has a non-finite vertex coordinate");
  }
  Mesh mesh;
  std::vector<std::int64_t> remap(vertices.size(), -1);
  mesh.triangles_.reserve(triangles.size());
  for (const auto& t : triangles) {
    for (auto index : t) {
      if (index >= vertices.size())
        throw InputError(source, "", "mesh triangle index " + std::to_string(index) +
                                         " out of range (" + std::to_string(vertices.size()) +
                                         " vertices)");
    }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++mesh.dropped_degenerate_;
      continue;
    }
    const Eigen::Vector3d a = vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = vertices[t[2]].cast<double>();
    if (0.5 * (b - a).cross(c - a).norm() < options.min_triangle_area_mm2) {
      ++mesh.dropped_degenerate_;
      continue;
    }
    Triangle kept;
    for (int k = 0; k < 3; ++k) {
      auto& slot = remap[t[k]];
      if (slot < 0) {
        slot = static_cast<std::int64_t>(mesh.vertices_.size());
        mesh.vertices_.push_back(vertices[t[k]]);
      }
      kept[k] = static_cast<std::uint32_t>(slot);
    }
    mesh.triangles_.push_back(kept);
  }
  if (mesh.triangles_.empty()) {
    throw InputError(source, "",
                     triangles.empty() ? "empty mesh: no triangles"
                                       : "degenerate mesh: all " +
                                             std::to_string(triangles.size()) +
                                             " triangles have zero area");
  }
  mesh.ComputeDerived();
  return mesh;
}

Mesh Mesh::FromSoup(const std::vector<Eigen::Vector3f>& corners, const std::string& source,
                    const MeshBuildOptions& options) {
  CADINSPECT_CHECK(corners.size() % 3 == 0) << "a triangle soup has 3 corners per triangle";
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::uint32_t> index_of_corner(corners.size());
  const double tolerance = options.weld_tolerance_mm;
  // A multimap: with a tolerance, one cell can hold several vertices farther apart than
  // the tolerance, and each must stay findable.
  std::unordered_multimap<CellKey, std::uint32_t, CellHash> cells;
  cells.reserve(corners.size());
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const Eigen::Vector3f& p = corners[i];
    if (!p.allFinite()) throw InputError(source, "", "mesh has a non-finite vertex coordinate");
    std::int64_t found = -1;
    CellKey key;
    if (tolerance <= 0) {
      key = BitsKey(p);
      if (auto it = cells.find(key); it != cells.end()) found = it->second;
    } else {
      key = {static_cast<std::int64_t>(std::floor(p.x() / tolerance)),
             static_cast<std::int64_t>(std::floor(p.y() / tolerance)),
             static_cast<std::int64_t>(std::floor(p.z() / tolerance))};
      for (int dx = -1; dx <= 1 && found < 0; ++dx)
        for (int dy = -1; dy <= 1 && found < 0; ++dy)
          for (int dz = -1; dz <= 1 && found < 0; ++dz) {
            const auto [begin, end] = cells.equal_range({key.x + dx, key.y + dy, key.z + dz});
            for (auto it = begin; it != end && found < 0; ++it)
              if ((vertices[it->second] - p).cast<double>().norm() <= tolerance)
                found = it->second;
          }
    }
    if (found < 0) {
      found = static_cast<std::int64_t>(vertices.size());
      vertices.push_back(p);
      cells.emplace(key, static_cast<std::uint32_t>(found));
    }
    index_of_corner[i] = static_cast<std::uint32_t>(found);
  }
  std::vector<Triangle> triangles(corners.size() / 3);
  for (std::size_t t = 0; t < triangles.size(); ++t)
    triangles[t] = {index_of_corner[3 * t], index_of_corner[3 * t + 1],
                    index_of_corner[3 * t + 2]};
  return FromIndexed(std::move(vertices), std::move(triangles), source, options);
}

void Mesh::ComputeDerived() {
  face_normals_.resize(triangles_.size());
  bounding_box_.setEmpty();
  for (const auto& v : vertices_) bounding_box_.extend(v.cast<double>());
  area_ = 0.0;
  for (std::size_t i = 0; i < triangles_.size(); ++i) {
    const auto& t = triangles_[i];
    const Eigen::Vector3d a = vertices_[t[0]].cast<double>();
    const Eigen::Vector3d n = (vertices_[t[1]].cast<double>() - a)
                                  .cross(vertices_[t[2]].cast<double>() - a);
    const double twice_area = n.norm();
    area_ += 0.5 * twice_area;
    face_normals_[i] = (n / twice_area).cast<float>();
  }
}

std::size_t Mesh::CountBoundaryEdges() const {
  std::unordered_map<std::uint64_t, int> uses;
  uses.reserve(triangles_.size() * 3);
  for (const auto& t : triangles_) {
    for (int k = 0; k < 3; ++k) {
      std::uint64_t a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++uses[(a << 32) | b];
    }
  }
  std::size_t boundary = 0;
  for (const auto& [edge, count] : uses) boundary += (count == 1);
  return boundary;
}

double Mesh::SignedVolume() const {
  double volume = 0.0;
  for (const auto& t : triangles_) {
    const Eigen::Vector3d a = vertices_[t[0]].cast<double>();
    const Eigen::Vector3d b = vertices_[t[1]].cast<double>();
    const Eigen::Vector3d c = vertices_[t[2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

Mesh Mesh::Transformed(const Rigid3& to_from_part) const {
  Mesh out = *this;
  for (auto& v : out.vertices_) v = (to_from_part * v.cast<double>()).cast<float>();
  out.ComputeDerived();
  return out;
}

Mesh MergeMeshes(const std::vector<std::pair<const Mesh*, Rigid3>>& placed,
                 const std::string& source) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Triangle> triangles;
  for (const auto& [mesh, to_from_part] : placed) {
    CADINSPECT_CHECK(mesh != nullptr);
    const auto offset = static_cast<std::uint32_t>(vertices.size());
    for (const auto& v : mesh->vertices())
      vertices.push_back((to_from_part * v.cast<double>()).cast<float>());
    for (const auto& t : mesh->triangles())
      triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  }
  return Mesh::FromIndexed(std::move(vertices), std::move(triangles), source);
}

}  // namespace cadinspect
