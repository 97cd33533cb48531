// Raycaster: an Embree scene built from an Assembly, the one ray-casting core of the
// renderer (render/renderer.h) and of sparse queries (visibility, "first hit ignoring
// part P", shadow rays). Used by the simulator with the true scene and by inspection
// with the nominal CAD; the Raycaster itself does not know which.
//
// One triangle geometry per part, with world-transformed vertices; the Embree geometry
// id is the part index in the assembly. Per-part materials are kept for shading.
//
// Hiding parts: with at most 32 parts each part owns one bit of Embree's ray mask, so
// hiding costs nothing in traversal; with more parts an intersection-context filter
// function rejects hits on hidden parts. Either way a query that hides nothing runs
// with no filter and all mask bits set (no overhead).
//
// Thread safety: const methods may be called from several threads at once.
#pragma once

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"

namespace cadinspect {

struct RaycasterOptions {
  enum class BuildQuality { kLow, kMedium, kHigh };
  // Embree BVH build quality: kHigh (spatial splits) builds slower and traces faster.
  BuildQuality build_quality = BuildQuality::kHigh;
  // Embree's robust mode (RTC_SCENE_FLAG_ROBUST): no accuracy-reducing traversal
  // shortcuts, so rays do not slip between the triangles of a closed mesh.
  bool robust = true;

  // InternalError naming the bad field.
  void Check() const;
};

// Which parts a query sees. Part indices index Assembly::parts; out-of-range indices
// are a caller's bug.
struct RayQuery {
  std::vector<int> hidden_parts;  // parts the rays pass through
  std::vector<int> only_parts;    // if not empty, the only parts the rays can hit
  float t_min = 0.0f;             // hits closer than this (mm along the ray) are ignored
  float t_max = std::numeric_limits<float>::infinity();  // and farther than this

  // InternalError naming the bad field (t_min < 0, t_max < t_min, NaN).
  void Check() const;
};

struct RayHit {
  // Distance (mm along the unit ray) to the first hit; infinity when none.
  float distance = std::numeric_limits<float>::infinity();
  int part = -1;      // index into Assembly::parts, -1 when none
  int triangle = -1;  // index into the part's Mesh::triangles(), -1 when none
  // Unit face normal in the world frame as oriented by the mesh (not turned to face
  // the ray); zero when none.
  Eigen::Vector3f normal_in_world = Eigen::Vector3f::Zero();

  bool hit() const { return part >= 0; }
};

namespace internal {

// An Embree intersection context carrying the per-part visibility used by the
// context filter function (the RTCIntersectContext must come first).
struct PartFilterContext {
  RTCIntersectContext context;
  const std::uint8_t* visible = nullptr;  // indexed by part; null: no filtering
};

// Sets the calling thread's SSE control register to flush denormals to zero (FTZ and
// DAZ, as Embree recommends for speed) while alive, and restores it after. Every
// traversal uses it, so results do not depend on the caller's floating-point mode.
class FlushDenormalsScope {
 public:
  FlushDenormalsScope();
  ~FlushDenormalsScope();
  FlushDenormalsScope(const FlushDenormalsScope&) = delete;
  FlushDenormalsScope& operator=(const FlushDenormalsScope&) = delete;

 private:
  unsigned saved_ = 0;
};

}  // namespace internal

class Raycaster {
 public:
  // Builds the scene (parallel, deterministic). Parts with an empty mesh are kept as
  // indices that nothing hits. RuntimeError when Embree cannot create a device.
  explicit Raycaster(const Assembly& assembly, const RaycasterOptions& options = {});
  ~Raycaster();
  Raycaster(const Raycaster&) = delete;
  Raycaster& operator=(const Raycaster&) = delete;
  // Moving leaves `other` empty (no device, no scene); it may only be destroyed.
  Raycaster(Raycaster&& other) noexcept;
  Raycaster& operator=(Raycaster&& other) noexcept;

  // First hits of rays in the world frame (directions need not be unit: they are
  // normalised, and distances are along the unit ray). Parallel over chunks of rays;
  // the result does not depend on the thread count.
  std::vector<RayHit> Cast(std::span<const Ray3> rays_in_world, const RayQuery& query = {}) const;
  // 1 where the ray hits something between t_min and t_max (mm along the unit ray),
  // 0 otherwise: shadow and visibility rays.
  std::vector<std::uint8_t> Occluded(std::span<const Ray3> rays_in_world,
                                     const RayQuery& query = {}) const;

  int part_count() const { return static_cast<int>(parts_.size()); }
  std::size_t triangle_count() const { return triangle_count_; }
  // Bounds of all parts' world-frame vertices (empty for an empty scene).
  const Eigen::AlignedBox3d& world_bounds() const { return world_bounds_; }
  const Material& material(int part) const { return parts_.at(part).material; }
  const RaycasterOptions& options() const { return options_; }

  // For the renderer (render/renderer.cc) and other Embree users: the scene, the mesh
  // normals and part rotations, and the mask/filter set-up of a query.
  RTCScene scene() const { return scene_; }
  // Unit face normals of part's mesh in the part frame (null for an empty part).
  const Eigen::Vector3f* part_face_normals(int part) const { return parts_[part].face_normals; }
  const Eigen::Matrix3f& world_from_part_rotation(int part) const {
    return parts_[part].world_from_part_rotation;
  }
  // For the rasteriser (render/rasterizer.h): part's world-frame vertices as Embree
  // holds them (3 floats each, the exact values rays are traced against; null for an
  // empty part), their count, and the part mesh's triangles (empty for an empty part).
  const float* part_world_vertices(int part) const { return parts_[part].world_vertices; }
  std::size_t part_vertex_count(int part) const { return parts_[part].vertex_count; }
  std::span<const Triangle> part_triangles(int part) const {
    const PartData& data = parts_[part];
    if (data.world_vertices == nullptr) return {};
    return {data.mesh->triangles().data(), data.mesh->triangles().size()};
  }
  // The visibility of each part under hidden/only (CADINSPECT_CHECK on bad indices):
  // visible[i] is 1 when part i can be hit. Returns true when every part is visible.
  bool PartVisibility(std::span<const int> hidden_parts, std::span<const int> only_parts,
                      std::vector<std::uint8_t>* visible) const;
  // Prepares an intersection context and the ray mask for this visibility
  // (PartVisibility's output, which must outlive the context).
  void PrepareContext(const std::vector<std::uint8_t>& visible, bool all_visible, bool coherent,
                      internal::PartFilterContext* context, unsigned* ray_mask) const;

 private:
  template <typename PerRay>
  void ForEachRay(std::size_t count, const RayQuery& query, const PerRay& per_ray) const;

  struct PartData {
    std::shared_ptr<const Mesh> mesh;  // keeps the shared index buffer alive
    const Eigen::Vector3f* face_normals = nullptr;
    // Owned by the Embree geometry, alive with the scene.
    const float* world_vertices = nullptr;
    std::size_t vertex_count = 0;
    Eigen::Matrix3f world_from_part_rotation = Eigen::Matrix3f::Identity();
    Material material;
  };

  RaycasterOptions options_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  std::vector<PartData> parts_;
  std::size_t triangle_count_ = 0;
  Eigen::AlignedBox3d world_bounds_;
  bool use_masks_ = false;  // one ray-mask bit per part (at most 32 parts)
};

}  // namespace cadinspect
