#include "cadinspect/geometry/edgelets.h"

#include <map>

#include <cmath>
#include <numbers>
#include <unordered_map>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

void SampleEdge(const Eigen::Vector3f& a, const Eigen::Vector3f& b, std::uint32_t edge, double spacing,
                std::vector<Edgelet>* out) {
  const Eigen::Vector3f d = b - a;
  const float length = d.norm();
  if (length <= 0) return;
  const Eigen::Vector3f direction = d / length;
  // Evenly spaced, centred on the edge: n samples at (i + 0.5) * length / n.
  const int n = std::max(1, static_cast<int>(std::floor(length / spacing + 0.5)));
  for (int i = 0; i < n; ++i) {
    const float t = (static_cast<float>(i) + 0.5f) / static_cast<float>(n);
    out->push_back({a + t * d, direction, edge});
  }
}

// Which of `ids` (edges of `edges`) lie on chains at least `min_length` long: edges are
// chained where they share a vertex and, when cos_max_turn > -1, their directions
// turn by less than the limit there.
std::vector<std::uint8_t> OnLongChains(const std::vector<std::uint32_t>& ids, const std::vector<MeshEdge>& edges,
                                       const std::vector<Eigen::Vector3f>& vertices, double min_length,
                                       double cos_max_turn) {
  std::vector<std::uint8_t> keep(ids.size(), 1);
  if (min_length <= 0 || ids.empty()) return keep;
  std::vector<std::uint32_t> parent(ids.size());
  for (std::uint32_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto find = [&](std::uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  // Edges by vertex.
  std::unordered_map<std::uint32_t, std::vector<std::uint32_t>> at;
  for (std::uint32_t i = 0; i < ids.size(); ++i) {
    at[edges[ids[i]].a].push_back(i);
    at[edges[ids[i]].b].push_back(i);
  }
  // Direction of edge i leaving vertex v.
  auto leaving = [&](std::uint32_t i, std::uint32_t v) {
    const MeshEdge& e = edges[ids[i]];
    const Eigen::Vector3f d = e.a == v ? vertices[e.b] - vertices[e.a] : vertices[e.a] - vertices[e.b];
    return Eigen::Vector3f(d.normalized());
  };
  for (const auto& [v, list] : at)
    for (std::size_t x = 0; x < list.size(); ++x)
      for (std::size_t y = x + 1; y < list.size(); ++y) {
        // Straight on: the two leaving directions are opposite.
        if (cos_max_turn > -1 && -leaving(list[x], v).dot(leaving(list[y], v)) < cos_max_turn) continue;
        parent[find(list[x])] = find(list[y]);
      }
  std::unordered_map<std::uint32_t, double> length;
  for (std::uint32_t i = 0; i < ids.size(); ++i) {
    const MeshEdge& e = edges[ids[i]];
    length[find(i)] += (vertices[e.b] - vertices[e.a]).norm();
  }
  for (std::uint32_t i = 0; i < ids.size(); ++i) keep[i] = length[find(i)] >= min_length;
  return keep;
}

}  // namespace

void EdgeletOptions::Check() const {
  if (!(crease_angle_deg > 0 && crease_angle_deg < 180))
    throw InputError("<options>", "crease_angle_deg", "expected 0 < angle < 180");
  if (!(spacing_mm > 0)) throw InputError("<options>", "spacing_mm", "expected > 0");
  if (!(min_edge_length_mm >= 0)) throw InputError("<options>", "min_edge_length_mm", "expected >= 0");
  if (!(min_feature_length_mm >= 0)) throw InputError("<options>", "min_feature_length_mm", "expected >= 0");
  if (!(feature_turn_deg > 0 && feature_turn_deg <= 180))
    throw InputError("<options>", "feature_turn_deg", "expected 0 < angle <= 180");
}

EdgeletModel ComputeEdgeletModel(const Mesh& mesh, const EdgeletOptions& options) {
  options.Check();
  EdgeletModel model;
  model.options = options;
  // Edge -> faces, in first-seen order so that the result is deterministic.
  std::unordered_map<std::uint64_t, std::uint32_t> index_of;
  std::vector<std::vector<std::uint32_t>> faces_of;
  const auto& triangles = mesh.triangles();
  for (std::uint32_t f = 0; f < triangles.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = triangles[f][k], b = triangles[f][(k + 1) % 3];
      if (a > b) std::swap(a, b);
      const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | b;
      auto [it, inserted] = index_of.emplace(key, static_cast<std::uint32_t>(model.edges.size()));
      if (inserted) {
        MeshEdge edge;
        edge.a = a;
        edge.b = b;
        model.edges.push_back(edge);
        faces_of.emplace_back();
      }
      faces_of[it->second].push_back(f);
    }
  }
  const double cos_crease = std::cos(options.crease_angle_deg * std::numbers::pi / 180.0);
  const auto& normals = mesh.face_normals();
  const auto& vertices = mesh.vertices();
  std::vector<std::uint32_t> creases;
  for (std::uint32_t e = 0; e < model.edges.size(); ++e) {
    MeshEdge& edge = model.edges[e];
    const auto& faces = faces_of[e];
    edge.normal_1 = normals[faces[0]];
    edge.normal_2 = faces.size() >= 2 ? normals[faces[1]] : edge.normal_1;
    edge.boundary = faces.size() == 1;
    // Non-manifold edges (3+ faces) are creases.
    edge.crease = !edge.boundary && (faces.size() > 2 || edge.normal_1.dot(edge.normal_2) < cos_crease);
    if (edge.crease) creases.push_back(e);
  }
  // Short crease chains are no features: they become smooth edges (silhouette candidates).
  const std::vector<std::uint8_t> long_crease =
      OnLongChains(creases, model.edges, vertices, options.min_feature_length_mm,
                   std::cos(options.feature_turn_deg * std::numbers::pi / 180.0));
  for (std::size_t i = 0; i < creases.size(); ++i)
    if (!long_crease[i]) {
      model.edges[creases[i]].crease = false;
      ++model.short_creases;
    }
  for (std::uint32_t e = 0; e < model.edges.size(); ++e) {
    MeshEdge& edge = model.edges[e];
    const float length = (vertices[edge.b] - vertices[edge.a]).norm();
    if (length < options.min_edge_length_mm) continue;
    if (edge.crease || (edge.boundary && options.boundaries)) {
      SampleEdge(vertices[edge.a], vertices[edge.b], e, options.spacing_mm, &model.static_edgelets);
    } else if (!edge.boundary && edge.normal_1.dot(edge.normal_2) < 0.99999f) {
      model.smooth_edges.push_back(e);  // a curved smooth edge: a silhouette candidate
    }
  }
  return model;
}

std::vector<Edgelet> SilhouetteEdgelets(const EdgeletModel& model, const Mesh& mesh,
                                        const Eigen::Vector3d& eye_or_direction, bool orthographic) {
  std::vector<Edgelet> out;
  const auto& vertices = mesh.vertices();
  const Eigen::Vector3f view = eye_or_direction.cast<float>();
  std::vector<std::uint32_t> silhouette;
  for (std::uint32_t e : model.smooth_edges) {
    const MeshEdge& edge = model.edges[e];
    const Eigen::Vector3f& a = vertices[edge.a];
    // Direction from the surface towards the viewer.
    const Eigen::Vector3f to_viewer = orthographic ? Eigen::Vector3f(-view) : Eigen::Vector3f(view - a);
    const float s1 = edge.normal_1.dot(to_viewer), s2 = edge.normal_2.dot(to_viewer);
    if ((s1 > 0) == (s2 > 0)) continue;
    silhouette.push_back(e);
  }
  const std::vector<std::uint8_t> keep =
      OnLongChains(silhouette, model.edges, vertices, model.options.min_feature_length_mm, -1.0);
  for (std::size_t i = 0; i < silhouette.size(); ++i) {
    if (!keep[i]) continue;
    const MeshEdge& edge = model.edges[silhouette[i]];
    SampleEdge(vertices[edge.a], vertices[edge.b], silhouette[i], model.options.spacing_mm, &out);
  }
  return out;
}

std::vector<std::shared_ptr<const EdgeletModel>> ComputeEdgeletModels(const Assembly& assembly,
                                                                      const EdgeletOptions& options) {
  std::map<const Mesh*, std::shared_ptr<const EdgeletModel>> cache;
  std::vector<std::shared_ptr<const EdgeletModel>> models;
  for (const Part& part : assembly.parts) {
    auto& model = cache[part.mesh.get()];
    if (!model) model = std::make_shared<const EdgeletModel>(ComputeEdgeletModel(*part.mesh, options));
    models.push_back(model);
  }
  return models;
}

}  // namespace cadinspect
