#include "cadinspect/geometry/segmentation.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <tuple>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void SegmentationOptions::Check() const {
  if (!(max_angle_deg >= 0 && max_angle_deg <= 180))
    throw InputError("<options>", "max_angle_deg", "expected 0 <= max_angle_deg <= 180");
  if (!(min_region_area_mm2 >= 0 && std::isfinite(min_region_area_mm2)))
    throw InputError("<options>", "min_region_area_mm2", "expected a finite value >= 0");
}

namespace {

double TriangleArea(const Mesh& mesh, int t) {
  const Triangle& tri = mesh.triangles()[t];
  const Eigen::Vector3d a = mesh.vertices()[tri[0]].cast<double>();
  const Eigen::Vector3d b = mesh.vertices()[tri[1]].cast<double>();
  const Eigen::Vector3d c = mesh.vertices()[tri[2]].cast<double>();
  return 0.5 * (b - a).cross(c - a).norm();
}

}  // namespace

TriangleAdjacency BuildTriangleAdjacency(const Mesh& mesh) {
  const int count = static_cast<int>(mesh.triangle_count());
  struct EdgeUse {
    std::uint64_t key;
    int triangle;
  };
  std::vector<EdgeUse> uses;
  uses.reserve(3 * static_cast<std::size_t>(count));
  for (int t = 0; t < count; ++t) {
    const Triangle& tri = mesh.triangles()[t];
    for (int e = 0; e < 3; ++e) {
      const std::uint64_t a = tri[e], b = tri[(e + 1) % 3];
      uses.push_back({(std::min(a, b) << 32) | std::max(a, b), t});
    }
  }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& l, const EdgeUse& r) {
    return std::tie(l.key, l.triangle) < std::tie(r.key, r.triangle);
  });
  // (triangle, neighbour, edge length) for both directions of every shared edge.
  struct Link {
    int triangle, neighbour;
    float length;
  };
  std::vector<Link> links;
  links.reserve(uses.size());
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i + 1;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i >= 2) {
      const std::uint32_t va = static_cast<std::uint32_t>(uses[i].key >> 32);
      const std::uint32_t vb = static_cast<std::uint32_t>(uses[i].key & 0xffffffffu);
      const float length = (mesh.vertices()[va] - mesh.vertices()[vb]).norm();
      for (std::size_t p = i; p < j; ++p)
        for (std::size_t q = i; q < j; ++q)
          if (p != q && uses[p].triangle != uses[q].triangle)
            links.push_back({uses[p].triangle, uses[q].triangle, length});
    }
    i = j;
  }
  std::sort(links.begin(), links.end(), [](const Link& l, const Link& r) {
    return std::tie(l.triangle, l.neighbour) < std::tie(r.triangle, r.neighbour);
  });
  TriangleAdjacency adjacency;
  adjacency.offsets.assign(count + 1, 0);
  for (std::size_t i = 0; i < links.size();) {
    std::size_t j = i;
    float length = 0;
    while (j < links.size() && links[j].triangle == links[i].triangle &&
           links[j].neighbour == links[i].neighbour) {
      length += links[j].length;  // two triangles sharing two edges (folded meshes)
      ++j;
    }
    adjacency.neighbours.push_back(links[i].neighbour);
    adjacency.shared_edge_mm.push_back(length);
    ++adjacency.offsets[links[i].triangle + 1];
    i = j;
  }
  for (int t = 0; t < count; ++t) adjacency.offsets[t + 1] += adjacency.offsets[t];
  return adjacency;
}

SegmentationResult SegmentMesh(const Mesh& mesh, const SegmentationOptions& options) {
  options.Check();
  const int count = static_cast<int>(mesh.triangle_count());
  const TriangleAdjacency adjacency = BuildTriangleAdjacency(mesh);
  const std::vector<Eigen::Vector3f>& normals = mesh.face_normals();
  std::vector<double> area(count);
  for (int t = 0; t < count; ++t) area[t] = TriangleArea(mesh, t);

  std::vector<int> seed_order(count);
  for (int t = 0; t < count; ++t) seed_order[t] = t;
  std::stable_sort(seed_order.begin(), seed_order.end(),
                   [&](int a, int b) { return area[a] > area[b]; });

  const double cos_max = std::cos(options.max_angle_deg * std::numbers::pi / 180.0);
  std::vector<int> label(count, -1);
  std::vector<std::vector<int>> members;
  std::vector<int> seeds;
  std::vector<int> queue;
  queue.reserve(count);
  for (const int seed : seed_order) {
    if (label[seed] >= 0) continue;
    const int id = static_cast<int>(members.size());
    members.emplace_back();
    seeds.push_back(seed);
    const Eigen::Vector3d seed_normal = normals[seed].cast<double>();
    Eigen::Vector3d sum = area[seed] * seed_normal;
    label[seed] = id;
    queue.clear();
    queue.push_back(seed);
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const int t = queue[head];
      members[id].push_back(t);
      for (int k = adjacency.offsets[t]; k < adjacency.offsets[t + 1]; ++k) {
        const int n = adjacency.neighbours[k];
        if (label[n] >= 0) continue;
        const Eigen::Vector3d normal = normals[n].cast<double>();
        Eigen::Vector3d reference;
        switch (options.reference) {
          case SegmentationOptions::Reference::kRunningMean:
            reference = sum.norm() > 1e-12 ? Eigen::Vector3d(sum.normalized()) : seed_normal;
            break;
          case SegmentationOptions::Reference::kSeed:
            reference = seed_normal;
            break;
          case SegmentationOptions::Reference::kNeighbour:
            reference = normals[t].cast<double>();
            break;
        }
        if (normal.dot(reference) < cos_max) continue;
        label[n] = id;
        sum += area[n] * normal;
        queue.push_back(n);
      }
    }
  }

  SegmentationResult result;
  result.grown_regions = static_cast<int>(members.size());
  std::vector<double> region_area(members.size(), 0.0);
  for (std::size_t r = 0; r < members.size(); ++r)
    for (const int t : members[r]) region_area[r] += area[t];

  if (options.min_region_area_mm2 > 0) {
    std::vector<int> small;
    for (std::size_t r = 0; r < members.size(); ++r)
      if (region_area[r] < options.min_region_area_mm2) small.push_back(static_cast<int>(r));
    std::stable_sort(small.begin(), small.end(),
                     [&](int a, int b) { return region_area[a] < region_area[b]; });
    std::vector<double> boundary(members.size(), 0.0);
    std::vector<int> touched;
    for (const int r : small) {
      if (region_area[r] >= options.min_region_area_mm2) continue;  // grew by merges into it
      int target = -1;
      if (options.small_regions == SegmentationOptions::SmallRegions::kMerge) {
        touched.clear();
        for (const int t : members[r])
          for (int k = adjacency.offsets[t]; k < adjacency.offsets[t + 1]; ++k) {
            const int other = label[adjacency.neighbours[k]];
            if (other < 0 || other == r) continue;
            if (boundary[other] == 0.0) touched.push_back(other);
            boundary[other] += adjacency.shared_edge_mm[k];
          }
        for (const int other : touched) {
          if (target < 0 || boundary[other] > boundary[target] ||
              (boundary[other] == boundary[target] && other < target))
            target = other;
        }
        for (const int other : touched) boundary[other] = 0.0;
      }
      if (target >= 0) {
        for (const int t : members[r]) label[t] = target;
        members[target].insert(members[target].end(), members[r].begin(), members[r].end());
        region_area[target] += region_area[r];
        ++result.merged_regions;
      } else {
        for (const int t : members[r]) label[t] = -1;
        ++result.dropped_regions;
        result.dropped_area_mm2 += region_area[r];
      }
      members[r].clear();
      region_area[r] = 0.0;
    }
  }

  std::vector<int> new_id(members.size(), -1);
  for (std::size_t r = 0; r < members.size(); ++r) {
    if (members[r].empty()) continue;
    new_id[r] = static_cast<int>(result.regions.size());
    MeshRegion region;
    region.triangles = std::move(members[r]);
    std::sort(region.triangles.begin(), region.triangles.end());
    region.seed = seeds[r];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const int t : region.triangles) {
      region.area_mm2 += area[t];
      sum += area[t] * normals[t].cast<double>();
    }
    if (sum.norm() > 1e-6 * region.area_mm2) region.mean_normal = sum.normalized();
    result.regions.push_back(std::move(region));
  }
  result.region_of_triangle.resize(count);
  for (int t = 0; t < count; ++t) result.region_of_triangle[t] = label[t] >= 0 ? new_id[label[t]] : -1;
  return result;
}

}  // namespace cadinspect
