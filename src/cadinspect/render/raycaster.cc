#include "cadinspect/render/raycaster.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <string>
#include <utility>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define CADINSPECT_HAVE_MXCSR 1
#endif

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"

namespace cadinspect {
namespace {

static_assert(sizeof(Triangle) == 3 * sizeof(std::uint32_t), "Triangle must be 3 packed indices");

// Rays per task of a sparse query: large enough to amortise the task, small enough to
// balance two to many cores.
constexpr std::size_t kSparseChunk = 256;
constexpr int kMaxMaskParts = 32;

void OnEmbreeError(void* /*user*/, RTCError code, const char* message) {
  Log().error("embree error {}: {}", static_cast<int>(code), message ? message : "");
}

RTCBuildQuality ToEmbree(RaycasterOptions::BuildQuality quality) {
  switch (quality) {
    case RaycasterOptions::BuildQuality::kLow:
      return RTC_BUILD_QUALITY_LOW;
    case RaycasterOptions::BuildQuality::kMedium:
      return RTC_BUILD_QUALITY_MEDIUM;
    case RaycasterOptions::BuildQuality::kHigh:
      return RTC_BUILD_QUALITY_HIGH;
  }
  return RTC_BUILD_QUALITY_MEDIUM;
}

// Context filter: rejects candidate hits on parts that are not visible. Used only
// when parts cannot each own a ray-mask bit (more than 32 parts).
void FilterHiddenParts(const RTCFilterFunctionNArguments* args) {
  const auto* context = reinterpret_cast<const internal::PartFilterContext*>(args->context);
  if (context->visible == nullptr) return;
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const unsigned geom_id = RTCHitN_geomID(args->hit, args->N, i);
    if (!context->visible[geom_id]) args->valid[i] = 0;
  }
}

// Unit direction of a ray; a caller's bug when it has no length.
Eigen::Vector3f UnitDirection(const Ray3& ray) {
  const double length = ray.direction.norm();
  CADINSPECT_CHECK(std::isfinite(length) && length > 0) << "ray direction must be non-zero";
  CADINSPECT_CHECK(ray.origin.allFinite()) << "ray origin must be finite";
  return (ray.direction / length).cast<float>();
}

}  // namespace

namespace internal {

#if defined(CADINSPECT_HAVE_MXCSR)
FlushDenormalsScope::FlushDenormalsScope() : saved_(_mm_getcsr()) {
  constexpr unsigned kFlushToZero = 0x8000, kDenormalsAreZero = 0x0040;
  _mm_setcsr(saved_ | kFlushToZero | kDenormalsAreZero);
}
FlushDenormalsScope::~FlushDenormalsScope() { _mm_setcsr(saved_); }
#else
FlushDenormalsScope::FlushDenormalsScope() = default;
FlushDenormalsScope::~FlushDenormalsScope() = default;
#endif

}  // namespace internal

void RaycasterOptions::Check() const {
  CADINSPECT_CHECK(build_quality == BuildQuality::kLow || build_quality == BuildQuality::kMedium ||
                   build_quality == BuildQuality::kHigh)
      << "RaycasterOptions.build_quality";
}

void RayQuery::Check() const {
  CADINSPECT_CHECK(t_min >= 0.0f) << "RayQuery.t_min must be >= 0, got " << t_min;
  CADINSPECT_CHECK(t_max >= t_min) << "RayQuery.t_max must be >= t_min, got " << t_max;
}

Raycaster::Raycaster(const Assembly& assembly, const RaycasterOptions& options)
    : options_(options) {
  options_.Check();
  device_ = rtcNewDevice(nullptr);
  if (device_ == nullptr) {
    throw RuntimeError("cannot create an Embree device (error " +
                       std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  rtcSetDeviceErrorFunction(device_, &OnEmbreeError, nullptr);

  const int part_count = static_cast<int>(assembly.parts.size());
  use_masks_ = part_count <= kMaxMaskParts;
  scene_ = rtcNewScene(device_);
  int flags = RTC_SCENE_FLAG_NONE;
  if (options_.robust) flags |= RTC_SCENE_FLAG_ROBUST;
  if (!use_masks_) flags |= RTC_SCENE_FLAG_CONTEXT_FILTER_FUNCTION;
  rtcSetSceneFlags(scene_, static_cast<RTCSceneFlags>(flags));
  rtcSetSceneBuildQuality(scene_, ToEmbree(options_.build_quality));

  parts_.resize(part_count);
  for (int i = 0; i < part_count; ++i) {
    const Part& part = assembly.parts[i];
    PartData& data = parts_[i];
    data.material = part.material;
    data.world_from_part_rotation = part.world_from_part.rotation().cast<float>();
    data.mesh = part.mesh;
    if (part.mesh == nullptr || part.mesh->empty()) continue;
    const Mesh& mesh = *part.mesh;
    data.face_normals = mesh.face_normals().data();

    RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
        mesh.vertex_count()));
    CADINSPECT_CHECK(vertices != nullptr) << "Embree could not allocate a vertex buffer";
    data.world_vertices = vertices;
    data.vertex_count = mesh.vertex_count();
    const Eigen::Matrix3d& rotation = part.world_from_part.rotation();
    const Eigen::Vector3d& translation = part.world_from_part.translation();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.vertex_count(), 4096),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t v = range.begin(); v != range.end(); ++v) {
                          const Eigen::Vector3d p =
                              rotation * mesh.vertices()[v].cast<double>() + translation;
                          vertices[3 * v + 0] = static_cast<float>(p.x());
                          vertices[3 * v + 1] = static_cast<float>(p.y());
                          vertices[3 * v + 2] = static_cast<float>(p.z());
                        }
                      });
    for (std::size_t v = 0; v < mesh.vertex_count(); ++v) {
      world_bounds_.extend(Eigen::Vector3d(vertices[3 * v], vertices[3 * v + 1], vertices[3 * v + 2]));
    }
    rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                               mesh.triangles().data(), 0, sizeof(Triangle), mesh.triangle_count());
    rtcSetGeometryBuildQuality(geometry, ToEmbree(options_.build_quality));
    if (use_masks_) rtcSetGeometryMask(geometry, 1u << i);
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(scene_, geometry, static_cast<unsigned>(i));
    rtcReleaseGeometry(geometry);
    triangle_count_ += mesh.triangle_count();
  }
  rtcCommitScene(scene_);
  const RTCError error = rtcGetDeviceError(device_);
  if (error != RTC_ERROR_NONE) {
    throw RuntimeError("Embree failed to build the scene (error " +
                       std::to_string(static_cast<int>(error)) + ")");
  }
  Log().debug("raycaster: {} parts, {} triangles", part_count, triangle_count_);
}

Raycaster::~Raycaster() {
  if (scene_ != nullptr) rtcReleaseScene(scene_);
  if (device_ != nullptr) rtcReleaseDevice(device_);
}

Raycaster::Raycaster(Raycaster&& other) noexcept
    : options_(other.options_),
      device_(std::exchange(other.device_, nullptr)),
      scene_(std::exchange(other.scene_, nullptr)),
      parts_(std::move(other.parts_)),
      triangle_count_(std::exchange(other.triangle_count_, 0)),
      world_bounds_(other.world_bounds_),
      use_masks_(other.use_masks_) {}

Raycaster& Raycaster::operator=(Raycaster&& other) noexcept {
  if (this != &other) {
    if (scene_ != nullptr) rtcReleaseScene(scene_);
    if (device_ != nullptr) rtcReleaseDevice(device_);
    options_ = other.options_;
    device_ = std::exchange(other.device_, nullptr);
    scene_ = std::exchange(other.scene_, nullptr);
    parts_ = std::move(other.parts_);
    triangle_count_ = std::exchange(other.triangle_count_, 0);
    world_bounds_ = other.world_bounds_;
    use_masks_ = other.use_masks_;
  }
  return *this;
}

bool Raycaster::PartVisibility(std::span<const int> hidden_parts, std::span<const int> only_parts,
                               std::vector<std::uint8_t>* visible) const {
  const int count = part_count();
  visible->assign(count, only_parts.empty() ? 1 : 0);
  for (int part : only_parts) {
    CADINSPECT_CHECK(part >= 0 && part < count) << "only_parts: no part " << part;
    (*visible)[part] = 1;
  }
  for (int part : hidden_parts) {
    CADINSPECT_CHECK(part >= 0 && part < count) << "hidden_parts: no part " << part;
    (*visible)[part] = 0;
  }
  for (std::uint8_t v : *visible)
    if (!v) return false;
  return true;
}

void Raycaster::PrepareContext(const std::vector<std::uint8_t>& visible, bool all_visible,
                               bool coherent, internal::PartFilterContext* context,
                               unsigned* ray_mask) const {
  rtcInitIntersectContext(&context->context);
  context->context.flags =
      coherent ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
  context->visible = nullptr;
  *ray_mask = 0xFFFFFFFFu;
  if (all_visible) return;
  if (use_masks_) {
    *ray_mask = 0;
    for (std::size_t i = 0; i < visible.size(); ++i)
      if (visible[i]) *ray_mask |= 1u << i;
  } else {
    context->context.filter = &FilterHiddenParts;
    context->visible = visible.data();
  }
}

namespace {

// An Embree ray from a world ray (unit direction) and the query's range and mask.
void FillRay(const Ray3& ray, const RayQuery& query, unsigned mask, RTCRay* out) {
  const Eigen::Vector3f direction = UnitDirection(ray);
  out->org_x = static_cast<float>(ray.origin.x());
  out->org_y = static_cast<float>(ray.origin.y());
  out->org_z = static_cast<float>(ray.origin.z());
  out->dir_x = direction.x();
  out->dir_y = direction.y();
  out->dir_z = direction.z();
  out->tnear = query.t_min;
  out->tfar = query.t_max;
  out->time = 0.0f;
  out->mask = mask;
  out->id = 0;
  out->flags = 0;
}

}  // namespace

// Runs per_ray(i, context, ray_mask) for every ray, in parallel chunks, each chunk with
// its own intersection context prepared for the query's visibility.
template <typename PerRay>
void Raycaster::ForEachRay(std::size_t count, const RayQuery& query, const PerRay& per_ray) const {
  query.Check();
  std::vector<std::uint8_t> visible;
  const bool all_visible = PartVisibility(query.hidden_parts, query.only_parts, &visible);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, kSparseChunk),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      const internal::FlushDenormalsScope flush_denormals;
                      internal::PartFilterContext context;
                      unsigned ray_mask = 0;
                      PrepareContext(visible, all_visible, /*coherent=*/false, &context, &ray_mask);
                      for (std::size_t i = range.begin(); i != range.end(); ++i) per_ray(i, &context, ray_mask);
                    });
}

std::vector<RayHit> Raycaster::Cast(std::span<const Ray3> rays_in_world, const RayQuery& query) const {
  std::vector<RayHit> hits(rays_in_world.size());
  ForEachRay(rays_in_world.size(), query, [&](std::size_t i, internal::PartFilterContext* context, unsigned ray_mask) {
    RTCRayHit ray_hit;
    FillRay(rays_in_world[i], query, ray_mask, &ray_hit.ray);
    ray_hit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    ray_hit.hit.primID = RTC_INVALID_GEOMETRY_ID;
    ray_hit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene_, &context->context, &ray_hit);
    if (ray_hit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return;
    RayHit& hit = hits[i];
    hit.distance = ray_hit.ray.tfar;
    hit.part = static_cast<int>(ray_hit.hit.geomID);
    hit.triangle = static_cast<int>(ray_hit.hit.primID);
    const PartData& part = parts_[hit.part];
    hit.normal_in_world = part.world_from_part_rotation * part.face_normals[hit.triangle];
  });
  return hits;
}

std::vector<std::uint8_t> Raycaster::Occluded(std::span<const Ray3> rays_in_world, const RayQuery& query) const {
  std::vector<std::uint8_t> occluded(rays_in_world.size(), 0);
  ForEachRay(rays_in_world.size(), query, [&](std::size_t i, internal::PartFilterContext* context, unsigned ray_mask) {
    RTCRay shadow;
    FillRay(rays_in_world[i], query, ray_mask, &shadow);
    rtcOccluded1(scene_, &context->context, &shadow);
    occluded[i] = shadow.tfar < 0.0f ? 1 : 0;  // Embree sets tfar to -inf on a hit
  });
  return occluded;
}

}  // namespace cadinspect
