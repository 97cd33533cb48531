#include "cadinspect/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <list>
#include <memory>
#include <mutex>
#include <utility>

#include "cadinspect/util/check.h"

namespace cadinspect {
namespace {

constexpr int kPacketSide = 4;  // 4x4 pixels per rtcIntersect16 packet
constexpr float kInfinity = std::numeric_limits<float>::infinity();

// Undistorted normalised coordinates (x/z, y/z) of every pixel centre of a distorted
// pinhole camera, row-major.
using UndistortTable = std::vector<Eigen::Vector2f>;

// Camera::Undistort is an iterative solve (about a microsecond per pixel, a second for
// a 3 Mpx image on one core), far more than tracing the ray: the table is computed
// once per camera and kept in a small cache shared by all renders. Its values depend
// only on the camera, so caching changes no result.
std::shared_ptr<const UndistortTable> CachedUndistortTable(const Camera& camera) {
  constexpr std::size_t kCacheSize = 4;
  static std::mutex mutex;
  static std::list<std::pair<Camera, std::shared_ptr<const UndistortTable>>> cache;
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (auto it = cache.begin(); it != cache.end(); ++it) {
      if (it->first == camera) {
        cache.splice(cache.begin(), cache, it);  // most recently used first
        return cache.front().second;
      }
    }
  }
  // Computed outside the lock so that renders nested in parallel loops cannot
  // deadlock on it; two threads computing the same table get the same values.
  auto table = std::make_shared<UndistortTable>(
      static_cast<std::size_t>(camera.width()) * camera.height());
  tbb::parallel_for(tbb::blocked_range<int>(0, camera.height()),
                    [&](const tbb::blocked_range<int>& rows) {
                      for (int v = rows.begin(); v != rows.end(); ++v) {
                        for (int u = 0; u < camera.width(); ++u) {
                          const Eigen::Vector2d normalised((u - camera.cx()) / camera.fx(),
                                                           (v - camera.cy()) / camera.fy());
                          (*table)[static_cast<std::size_t>(v) * camera.width() + u] =
                              camera.Undistort(normalised).cast<float>();
                        }
                      }
                    });
  std::lock_guard<std::mutex> lock(mutex);
  cache.emplace_front(camera, table);
  if (cache.size() > kCacheSize) cache.pop_back();
  return table;
}

// The ray through each pixel centre, in float as given to Embree.
class PixelRayGenerator {
 public:
  PixelRayGenerator(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world)
      : telecentric_(camera.model() == CameraModel::kTelecentric),
        width_(camera.width()),
        inv_fx_(static_cast<float>(1.0 / camera.fx())),
        inv_fy_(static_cast<float>(1.0 / camera.fy())),
        cx_(static_cast<float>(camera.cx())),
        cy_(static_cast<float>(camera.cy())) {
    const Rigid3 world_from_cam = cam_from_world.Inverse();
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col)
        rotation_[3 * row + col] = static_cast<float>(world_from_cam.rotation()(row, col));
      centre_[row] = static_cast<float>(world_from_cam.translation()[row]);
    }
    if (telecentric_) {
      // Start the rays behind every corner of the scene's bounding box.
      const Eigen::AlignedBox3d& bounds = raycaster.world_bounds();
      if (!bounds.isEmpty()) {
        double z_min = 0.0;
        for (int corner = 0; corner < 8; ++corner) {
          const Eigen::Vector3d corner_in_world =
              bounds.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner));
          z_min = std::min(z_min, (cam_from_world * corner_in_world).z());
        }
        const double margin = 1.0 + 1e-3 * bounds.diagonal().norm();
        if (z_min < 0.0) z0_ = static_cast<float>(z_min - margin);
      }
    } else if (camera.HasDistortion()) {
      table_ = CachedUndistortTable(camera);
    }
  }

  bool telecentric() const { return telecentric_; }

  // Normalised coordinates of pixel (u, v): undistorted x/z, y/z for a pinhole camera,
  // x, y in mm on the image plane for a telecentric one.
  Eigen::Vector2f Normalised(int u, int v) const {
    if (table_) return (*table_)[static_cast<std::size_t>(v) * width_ + u];
    return {(static_cast<float>(u) - cx_) * inv_fx_, (static_cast<float>(v) - cy_) * inv_fy_};
  }

  // Camera-frame direction of pixel (u, v): (x/z, y/z, 1) for a pinhole camera (not
  // unit, so that the hit distance is the depth), (0, 0, 1) for a telecentric one.
  Eigen::Vector3f DirectionInCam(int u, int v) const {
    if (telecentric_) return Eigen::Vector3f::UnitZ();
    const Eigen::Vector2f n = Normalised(u, v);
    return {n.x(), n.y(), 1.0f};
  }

  // The ray of normalised coordinates (a, b), in world coordinates. Scalar code shared
  // by Ray and FillPacket so that both give bit-identical rays.
  void RayFromNormalised(float a, float b, float* origin, float* direction) const {
    const float* r = rotation_;
    if (telecentric_) {
      origin[0] = centre_[0] + (r[0] * a + r[1] * b + r[2] * z0_);
      origin[1] = centre_[1] + (r[3] * a + r[4] * b + r[5] * z0_);
      origin[2] = centre_[2] + (r[6] * a + r[7] * b + r[8] * z0_);
      direction[0] = r[2];
      direction[1] = r[5];
      direction[2] = r[8];
    } else {
      origin[0] = centre_[0];
      origin[1] = centre_[1];
      origin[2] = centre_[2];
      direction[0] = r[0] * a + r[1] * b + r[2];
      direction[1] = r[3] * a + r[4] * b + r[5];
      direction[2] = r[6] * a + r[7] * b + r[8];
    }
  }

  void Ray(int u, int v, Eigen::Vector3f* origin, Eigen::Vector3f* direction) const {
    const Eigen::Vector2f n = Normalised(u, v);
    RayFromNormalised(n.x(), n.y(), origin->data(), direction->data());
  }

  // The 4x4 packet of pixels from (bx, by); lanes outside [.., x1) x [.., y1) are
  // invalid.
  // a, b: the lanes' normalised coordinates. Straight loops over the lanes, which the
  // compiler vectorises; the arithmetic is RayFromNormalised's, operation for operation.
  void FillPacket(int bx, int by, int x1, int y1, unsigned ray_mask, RTCRayHit16* packet,
                  int* valid, float* a, float* b) const {
    for (int lane = 0; lane < 16; ++lane) {
      const int u = bx + (lane & 3), v = by + (lane >> 2);
      valid[lane] = (u < x1 && v < y1) ? -1 : 0;
    }
    const float* r = rotation_;
    RTCRay16& ray = packet->ray;
    // One fused loop per case: a and b stay in registers between their computation
    // and their use (through memory, narrow stores then wide loads stall).
    for (int lane = 0; lane < 16; ++lane) {
      float na, nb;
      if (table_) {
        const int u = std::min(bx + (lane & 3), x1 - 1), v = std::min(by + (lane >> 2), y1 - 1);
        const Eigen::Vector2f& n = (*table_)[static_cast<std::size_t>(v) * width_ + u];
        na = n.x();
        nb = n.y();
      } else {
        na = (static_cast<float>(bx + (lane & 3)) - cx_) * inv_fx_;
        nb = (static_cast<float>(by + (lane >> 2)) - cy_) * inv_fy_;
      }
      a[lane] = na;
      b[lane] = nb;
      if (telecentric_) {
        ray.org_x[lane] = centre_[0] + (r[0] * na + r[1] * nb + r[2] * z0_);
        ray.org_y[lane] = centre_[1] + (r[3] * na + r[4] * nb + r[5] * z0_);
        ray.org_z[lane] = centre_[2] + (r[6] * na + r[7] * nb + r[8] * z0_);
        ray.dir_x[lane] = r[2];
        ray.dir_y[lane] = r[5];
        ray.dir_z[lane] = r[8];
      } else {
        ray.org_x[lane] = centre_[0];
        ray.org_y[lane] = centre_[1];
        ray.org_z[lane] = centre_[2];
        ray.dir_x[lane] = r[0] * na + r[1] * nb + r[2];
        ray.dir_y[lane] = r[3] * na + r[4] * nb + r[5];
        ray.dir_z[lane] = r[6] * na + r[7] * nb + r[8];
      }
    }
    RTCHit16& hit = packet->hit;
    for (int lane = 0; lane < 16; ++lane) {
      ray.tnear[lane] = 0.0f;
      ray.tfar[lane] = kInfinity;
      ray.time[lane] = 0.0f;
      ray.mask[lane] = ray_mask;
      ray.id[lane] = static_cast<unsigned>(lane);
      ray.flags[lane] = 0;
      hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
      hit.primID[lane] = RTC_INVALID_GEOMETRY_ID;
      hit.instID[0][lane] = RTC_INVALID_GEOMETRY_ID;
      hit.Ng_x[lane] = 0.0f;
      hit.Ng_y[lane] = 0.0f;
      hit.Ng_z[lane] = 0.0f;
    }
  }

  // Camera-frame z of the hit at distance t along the ray (z0 is 0 for a pinhole).
  float Depth(float t) const { return z0_ + t; }
  // The inverse: distance along the ray of the point at camera-frame z = depth.
  float Distance(float depth) const { return depth - z0_; }

 private:
  bool telecentric_;
  int width_;
  float inv_fx_, inv_fy_, cx_, cy_;
  float z0_ = 0.0f;  // telecentric: camera-frame z of the ray origins
  float rotation_[9];  // world_from_cam rotation, row-major
  float centre_[3];    // camera centre in the world frame
  std::shared_ptr<const UndistortTable> table_;
};

// Where one image row's pixels go; null for unrequested buffers.
struct RowPointers {
  float* depth = nullptr;
  int* part_id = nullptr;
  int* triangle_id = nullptr;
  cv::Vec3f* normal = nullptr;
  float* shaded = nullptr;
};

// Everything a tile needs, shared read-only by all tiles of one render.
struct RenderSetup {
  const Raycaster* raycaster;
  const RenderOptions* options;
  const PixelRayGenerator* rays;
  const Shader* shader;
  const std::vector<std::uint8_t>* visible;
  bool all_visible;
  int width, height;
  Eigen::Matrix3f world_from_cam_rotation;
  Eigen::Matrix3f cam_from_world_rotation;
  std::vector<Shader::SurfaceMaterial> materials;
  RenderBuffers* buffers;
  RowPointers first_row;      // the buffers' first rows
  std::size_t row_stride;     // elements per row (all buffers are continuous)
  bool need_normal;
  bool need_shadows;
  float shadow_bias;
};

// Per-thread scratch, allocated once per thread and render.
struct TileScratch {
  std::vector<RTCRayHit> stream;
  std::vector<std::uint8_t> light_visible;
};

class TileRenderer {
 public:
  TileRenderer(const RenderSetup& setup, TileScratch* scratch) : s_(setup), scratch_(*scratch) {
    s_.raycaster->PrepareContext(*s_.visible, s_.all_visible, /*coherent=*/true, &context_,
                                 &ray_mask_);
    scratch_.light_visible.resize(s_.shader->directional_count());
  }

  void RenderPackets(int x0, int y0, int x1, int y1) {
    RTCScene scene = s_.raycaster->scene();
    for (int by = y0; by < y1; by += kPacketSide) {
      RowPointers rows[kPacketSide];
      for (int row = 0; row < kPacketSide && by + row < y1; ++row) rows[row] = Rows(by + row);
      for (int bx = x0; bx < x1; bx += kPacketSide) {
        RTCRayHit16 packet;
        alignas(64) int valid[16];
        alignas(64) float a[16], b[16];
        s_.rays->FillPacket(bx, by, x1, y1, ray_mask_, &packet, valid, a, b);
        rtcIntersect16(valid, scene, &context_.context, &packet);
        FinishPacket(bx, by, x1, y1, packet, a, b, rows);
      }
    }
  }

  // Writes a traced packet's pixels. The per-lane arithmetic is in straight loops over
  // the 16 lanes (vectorised by the compiler); shading, when requested, per pixel.
  void FinishPacket(int bx, int by, int x1, int y1, const RTCRayHit16& packet, const float* a,
                    const float* b, const RowPointers* rows) {
    alignas(64) float depth[16], nx[16], ny[16], nz[16];
    alignas(64) int part[16], triangle[16];
    const bool telecentric = s_.rays->telecentric();
    for (int lane = 0; lane < 16; ++lane) {
      const bool hit = packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID;
      depth[lane] = hit ? s_.rays->Depth(packet.ray.tfar[lane]) : 0.0f;
      part[lane] = hit ? static_cast<int>(packet.hit.geomID[lane]) : -1;
      triangle[lane] = hit ? static_cast<int>(packet.hit.primID[lane]) : -1;
    }
    if (s_.need_normal) {
      // Embree's geometric normal (world frame, unnormalised, either sign: turned to
      // face the camera here) saves a cache miss per pixel on the mesh's normals.
      const Eigen::Matrix3f& r = s_.cam_from_world_rotation;
      for (int lane = 0; lane < 16; ++lane) {
        const float gx = packet.hit.Ng_x[lane], gy = packet.hit.Ng_y[lane], gz = packet.hit.Ng_z[lane];
        float x = r(0, 0) * gx + r(0, 1) * gy + r(0, 2) * gz;
        float y = r(1, 0) * gx + r(1, 1) * gy + r(1, 2) * gz;
        float z = r(2, 0) * gx + r(2, 1) * gy + r(2, 2) * gz;
        const float length2 = x * x + y * y + z * z;
        const float dx = telecentric ? 0.0f : a[lane], dy = telecentric ? 0.0f : b[lane];
        const float facing = x * dx + y * dy + z;  // dot with the camera-frame direction
        const float scale = length2 > 0.0f ? (facing > 0.0f ? -1.0f : 1.0f) / std::sqrt(length2) : 0.0f;
        x *= scale;
        y *= scale;
        z *= scale;
        const bool hit = packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID;
        nx[lane] = hit ? x : 0.0f;
        ny[lane] = hit ? y : 0.0f;
        nz[lane] = hit ? z : 0.0f;
      }
    }
    for (int row = 0; row < kPacketSide; ++row) {
      const int v = by + row;
      if (v >= y1) break;
      const RowPointers& out = rows[row];
      const int columns = std::min(kPacketSide, x1 - bx);
      const int first = row * kPacketSide;
      for (int col = 0; col < columns; ++col) {
        const int lane = first + col, u = bx + col;
        if (out.depth) out.depth[u] = depth[lane];
        if (out.part_id) out.part_id[u] = part[lane];
        if (out.triangle_id) out.triangle_id[u] = triangle[lane];
        if (out.normal) out.normal[u] = cv::Vec3f(nx[lane], ny[lane], nz[lane]);
        if (out.shaded) {
          out.shaded[u] = part[lane] < 0 ? s_.shader->background()
                                         : ShadePixel(u, v, packet.ray.tfar[lane], part[lane],
                                                      Eigen::Vector3f(nx[lane], ny[lane], nz[lane]));
        }
      }
    }
  }

  void RenderStream(int x0, int y0, int x1, int y1) {
    const int tile_width = x1 - x0;
    const auto count = static_cast<std::size_t>(tile_width) * (y1 - y0);
    scratch_.stream.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
      const int u = x0 + static_cast<int>(i % tile_width), v = y0 + static_cast<int>(i / tile_width);
      Eigen::Vector3f origin, direction;
      s_.rays->Ray(u, v, &origin, &direction);
      RTCRayHit& ray_hit = scratch_.stream[i];
      ray_hit.ray.org_x = origin.x();
      ray_hit.ray.org_y = origin.y();
      ray_hit.ray.org_z = origin.z();
      ray_hit.ray.dir_x = direction.x();
      ray_hit.ray.dir_y = direction.y();
      ray_hit.ray.dir_z = direction.z();
      ray_hit.ray.tnear = 0.0f;
      ray_hit.ray.tfar = kInfinity;
      ray_hit.ray.time = 0.0f;
      ray_hit.ray.mask = ray_mask_;
      ray_hit.ray.id = static_cast<unsigned>(i);
      ray_hit.ray.flags = 0;
      ray_hit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      ray_hit.hit.primID = RTC_INVALID_GEOMETRY_ID;
      ray_hit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(s_.raycaster->scene(), &context_.context, scratch_.stream.data(),
                   static_cast<unsigned>(count), sizeof(RTCRayHit));
    for (int v = y0; v < y1; ++v) {
      const RowPointers rows = Rows(v);
      for (int u = x0; u < x1; ++u) {
        const RTCRayHit& ray_hit = scratch_.stream[static_cast<std::size_t>(v - y0) * tile_width + (u - x0)];
        const Eigen::Vector3f ng(ray_hit.hit.Ng_x, ray_hit.hit.Ng_y, ray_hit.hit.Ng_z);
        WritePixel(u, v, s_.rays->Depth(ray_hit.ray.tfar), ray_hit.ray.tfar, ray_hit.hit.geomID,
                   ray_hit.hit.primID, RotateToCam(ng), rows);
      }
    }
  }

  // Writes a rasterised tile's pixels through the same per-pixel code as the ray
  // caster's (WritePixel: facing normal, shading, shadow rays).
  void ResolveRaster(const RasterTile& tile) {
    if (!s_.first_row.shaded) {
      ResolveRasterUnshaded(tile);
      return;
    }
    const int stride = tile.x1 - tile.x0;
    for (int v = tile.y0; v < tile.y1; ++v) {
      const RowPointers rows = Rows(v);
      const std::size_t row = static_cast<std::size_t>(v - tile.y0) * stride;
      for (int u = tile.x0; u < tile.x1; ++u) {
        const std::size_t i = row + (u - tile.x0);
        const int part = tile.part[i];
        const Eigen::Vector3f normal(tile.normal[3 * i], tile.normal[3 * i + 1], tile.normal[3 * i + 2]);
        if (part < 0) {
          WritePixel(u, v, 0.0f, 0.0f, RTC_INVALID_GEOMETRY_ID, RTC_INVALID_GEOMETRY_ID, normal, rows);
          continue;
        }
        const float depth = tile.depth[i];
        WritePixel(u, v, depth, s_.rays->Distance(depth), static_cast<unsigned>(part),
                   static_cast<unsigned>(tile.triangle[i]), normal, rows);
      }
    }
  }

  // ResolveRaster without the shaded buffer: straight loops per tile row with
  // FaceCamera's arithmetic (the same values), vectorised by the compiler. Background
  // normals are zero and stay zero.
  void ResolveRasterUnshaded(const RasterTile& tile) {
    const int stride = tile.x1 - tile.x0;
    const bool telecentric = s_.rays->telecentric();
    for (int v = tile.y0; v < tile.y1; ++v) {
      const RowPointers rows = Rows(v);
      const std::size_t row = static_cast<std::size_t>(v - tile.y0) * stride;
      const float* depth = tile.depth + row;
      if (rows.depth) std::copy(depth, depth + stride, rows.depth + tile.x0);
      if (rows.part_id) std::copy(tile.part + row, tile.part + row + stride, rows.part_id + tile.x0);
      if (rows.triangle_id)
        std::copy(tile.triangle + row, tile.triangle + row + stride, rows.triangle_id + tile.x0);
      if (!rows.normal) continue;
      const float* in = tile.normal + 3 * row;
      float* out = &rows.normal[tile.x0][0];
      const float dy = telecentric ? 0.0f : s_.rays->Normalised(tile.x0, v).y();
      for (int i = 0; i < stride; ++i) {
        const float x = in[3 * i], y = in[3 * i + 1], z = in[3 * i + 2];
        const float length2 = x * x + y * y + z * z;
        const float dx = telecentric ? 0.0f : s_.rays->Normalised(tile.x0 + i, v).x();
        const float facing = x * dx + y * dy + z;
        const float inverse = length2 > 0.0f ? 1.0f / std::sqrt(length2) : 0.0f;
        // (+-1) / sqrt(length2) is exactly +-(1 / sqrt(length2)).
        const float scale = facing > 0.0f ? -inverse : inverse;
        out[3 * i] = x * scale;
        out[3 * i + 1] = y * scale;
        out[3 * i + 2] = z * scale;
      }
    }
  }

 private:
  RowPointers Rows(int v) const {
    const RowPointers& first = s_.first_row;
    const std::size_t offset = static_cast<std::size_t>(v);
    RowPointers rows;
    if (first.depth) rows.depth = first.depth + offset * s_.row_stride;
    if (first.part_id) rows.part_id = first.part_id + offset * s_.row_stride;
    if (first.triangle_id) rows.triangle_id = first.triangle_id + offset * s_.row_stride;
    if (first.normal) rows.normal = first.normal + offset * s_.row_stride;
    if (first.shaded) rows.shaded = first.shaded + offset * s_.row_stride;
    return rows;
  }

  // depth: camera-frame z of the hit; t: its distance along the pixel's ray.
  // normal_in_cam: the hit triangle's normal in the camera frame, of any length and
  // sign (it is normalised and turned to face the camera here): for the ray caster
  // Embree's geometric normal rotated (which saves a cache miss per pixel on the mesh's
  // face normals), for the rasteriser its plane normal.
  void WritePixel(int u, int v, float depth, float t, unsigned geom_id, unsigned prim_id,
                  const Eigen::Vector3f& normal_in_cam, const RowPointers& rows) {
    if (geom_id == RTC_INVALID_GEOMETRY_ID) {
      if (rows.depth) rows.depth[u] = 0.0f;
      if (rows.part_id) rows.part_id[u] = -1;
      if (rows.triangle_id) rows.triangle_id[u] = -1;
      if (rows.normal) rows.normal[u] = cv::Vec3f(0, 0, 0);
      if (rows.shaded) rows.shaded[u] = s_.shader->background();
      return;
    }
    if (rows.depth) rows.depth[u] = depth;
    if (rows.part_id) rows.part_id[u] = static_cast<int>(geom_id);
    if (rows.triangle_id) rows.triangle_id[u] = static_cast<int>(prim_id);
    if (!s_.need_normal) return;
    const Eigen::Vector3f normal = FaceCamera(u, v, normal_in_cam);
    if (rows.normal) rows.normal[u] = cv::Vec3f(normal.x(), normal.y(), normal.z());
    if (rows.shaded) rows.shaded[u] = ShadePixel(u, v, t, static_cast<int>(geom_id), normal);
  }

  // Grey value of a hit at distance t along pixel (u, v)'s ray, with its camera-frame
  // normal turned to face the camera.
  float ShadePixel(int u, int v, float t, int part, const Eigen::Vector3f& normal) {
    const Eigen::Vector3f to_eye = -s_.rays->DirectionInCam(u, v).normalized();
    const std::uint8_t* light_visible = nullptr;
    if (s_.need_shadows) {
      light_visible = scratch_.light_visible.data();
      ComputeShadows(u, v, t, normal, scratch_.light_visible.data());
    }
    return s_.shader->Shade(s_.materials[part], normal, to_eye, light_visible);
  }

  // Embree's world-frame geometric normal in the camera frame (FinishPacket's
  // arithmetic).
  Eigen::Vector3f RotateToCam(const Eigen::Vector3f& ng) const {
    const Eigen::Matrix3f& r = s_.cam_from_world_rotation;
    const float gx = ng.x(), gy = ng.y(), gz = ng.z();
    return {r(0, 0) * gx + r(0, 1) * gy + r(0, 2) * gz, r(1, 0) * gx + r(1, 1) * gy + r(1, 2) * gz,
            r(2, 0) * gx + r(2, 1) * gy + r(2, 2) * gz};
  }

  // A camera-frame normal of any length and sign made unit and turned to face the
  // camera along pixel (u, v)'s ray: the same arithmetic as FinishPacket's, for one
  // pixel. Shared by both methods.
  Eigen::Vector3f FaceCamera(int u, int v, const Eigen::Vector3f& n) const {
    const float x = n.x(), y = n.y(), z = n.z();
    const float length2 = x * x + y * y + z * z;
    const Eigen::Vector3f direction = s_.rays->DirectionInCam(u, v);
    const float dx = s_.rays->telecentric() ? 0.0f : direction.x();
    const float dy = s_.rays->telecentric() ? 0.0f : direction.y();
    const float facing = x * dx + y * dy + z;
    const float scale = length2 > 0.0f ? (facing > 0.0f ? -1.0f : 1.0f) / std::sqrt(length2) : 0.0f;
    return {x * scale, y * scale, z * scale};
  }

  // light_visible[i] = 0 when the surface point is shadowed from directional light i.
  void ComputeShadows(int u, int v, float t, const Eigen::Vector3f& normal_in_cam,
                      std::uint8_t* light_visible) {
    Eigen::Vector3f origin, direction;
    s_.rays->Ray(u, v, &origin, &direction);
    const Eigen::Vector3f normal_in_world = s_.world_from_cam_rotation * normal_in_cam;
    const Eigen::Vector3f point = origin + t * direction + s_.shadow_bias * normal_in_world;
    for (int i = 0; i < s_.shader->directional_count(); ++i) {
      light_visible[i] = 1;
      if (normal_in_cam.dot(s_.shader->to_light_in_cam(i)) <= 0.0f) continue;  // unlit anyway
      const Eigen::Vector3f& to_light = s_.shader->to_light_in_world(i);
      RTCRay shadow;
      shadow.org_x = point.x();
      shadow.org_y = point.y();
      shadow.org_z = point.z();
      shadow.dir_x = to_light.x();
      shadow.dir_y = to_light.y();
      shadow.dir_z = to_light.z();
      shadow.tnear = 0.0f;
      shadow.tfar = kInfinity;
      shadow.time = 0.0f;
      shadow.mask = ray_mask_;
      shadow.id = 0;
      shadow.flags = 0;
      rtcOccluded1(s_.raycaster->scene(), &context_.context, &shadow);
      if (shadow.tfar < 0.0f) light_visible[i] = 0;
    }
  }

  const RenderSetup& s_;
  TileScratch& scratch_;
  internal::PartFilterContext context_;
  unsigned ray_mask_ = 0xFFFFFFFFu;
};

}  // namespace

void RenderOptions::Check() const {
  CADINSPECT_CHECK(method == Method::kAuto || method == Method::kRayCast || method == Method::kRaster)
      << "RenderOptions.method";
  CADINSPECT_CHECK(tile_size >= 4 && tile_size <= 256 && tile_size % kPacketSide == 0)
      << "RenderOptions.tile_size must be a multiple of 4 in [4, 256], got " << tile_size;
  raster.Check();
  shading.Check();
}

RenderBuffers Render(const Raycaster& raycaster, const Camera& camera,
                     const Rigid3& cam_from_world, const RenderOptions& options) {
  RenderBuffers buffers;
  RenderInto(raycaster, camera, cam_from_world, options, &buffers);
  return buffers;
}

void RenderInto(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                const RenderOptions& options, RenderBuffers* buffers_out) {
  CADINSPECT_CHECK(buffers_out != nullptr);
  options.Check();
  CADINSPECT_CHECK(camera.valid()) << "camera not initialised";
  CADINSPECT_CHECK(options.method != RenderOptions::Method::kRaster || CanRasterize(camera))
      << "RenderOptions.method kRaster needs a camera without distortion";
  const bool raster = options.method == RenderOptions::Method::kRaster ||
                      (options.method == RenderOptions::Method::kAuto && CanRasterize(camera));
  std::vector<std::uint8_t> visible;
  const bool all_visible =
      raycaster.PartVisibility(options.hidden_parts, options.only_parts, &visible);

  const int width = camera.width(), height = camera.height();
  RenderBuffers& buffers = *buffers_out;
  auto prepare = [&](bool requested, int type, cv::Mat* mat) {
    if (requested) {
      if (!mat->isContinuous()) mat->release();  // a view into a larger image
      mat->create(height, width, type);          // keeps a matching allocation
    } else {
      mat->release();
    }
  };
  prepare(options.depth, CV_32F, &buffers.depth);
  prepare(options.part_id, CV_32S, &buffers.part_id);
  prepare(options.triangle_id, CV_32S, &buffers.triangle_id);
  prepare(options.normal, CV_32FC3, &buffers.normal);
  prepare(options.shaded, CV_32F, &buffers.shaded);

  const PixelRayGenerator rays(raycaster, camera, cam_from_world);
  const Shader shader(options.shading, cam_from_world);
  RenderSetup setup;
  setup.raycaster = &raycaster;
  setup.options = &options;
  setup.rays = &rays;
  setup.shader = &shader;
  setup.visible = &visible;
  setup.all_visible = all_visible;
  setup.width = width;
  setup.height = height;
  setup.buffers = &buffers;
  // The buffers are continuous (see prepare): rows follow each other.
  for (const cv::Mat* mat : {&buffers.depth, &buffers.part_id, &buffers.triangle_id, &buffers.normal, &buffers.shaded})
    CADINSPECT_CHECK(mat->empty() || mat->isContinuous());
  if (options.depth) setup.first_row.depth = buffers.depth.ptr<float>(0);
  if (options.part_id) setup.first_row.part_id = buffers.part_id.ptr<int>(0);
  if (options.triangle_id) setup.first_row.triangle_id = buffers.triangle_id.ptr<int>(0);
  if (options.normal) setup.first_row.normal = buffers.normal.ptr<cv::Vec3f>(0);
  if (options.shaded) setup.first_row.shaded = buffers.shaded.ptr<float>(0);
  setup.row_stride = static_cast<std::size_t>(width);
  setup.need_normal = options.normal || options.shaded;
  setup.need_shadows =
      options.shaded && options.shading.shadows && shader.directional_count() > 0;
  setup.shadow_bias = static_cast<float>(options.shading.shadow_bias_mm);
  setup.world_from_cam_rotation = cam_from_world.rotation().transpose().cast<float>();
  setup.cam_from_world_rotation = cam_from_world.rotation().cast<float>();
  for (int part = 0; part < raycaster.part_count(); ++part) {
    setup.materials.push_back(Shader::ToSurfaceMaterial(raycaster.material(part)));
  }

  tbb::enumerable_thread_specific<TileScratch> scratch;
  if (raster) {
    Rasterize(raycaster, camera, cam_from_world, visible, options.raster, [&](const RasterTile& tile) {
      const internal::FlushDenormalsScope flush_denormals;  // for the shadow rays
      TileRenderer renderer(setup, &scratch.local());
      renderer.ResolveRaster(tile);
    });
    return;
  }
  const int tile = options.tile_size;
  const int tiles_x = (width + tile - 1) / tile, tiles_y = (height + tile - 1) / tile;
  tbb::parallel_for(tbb::blocked_range<int>(0, tiles_x * tiles_y),
                    [&](const tbb::blocked_range<int>& range) {
                      const internal::FlushDenormalsScope flush_denormals;
                      TileRenderer renderer(setup, &scratch.local());
                      for (int index = range.begin(); index != range.end(); ++index) {
                        const int x0 = (index % tiles_x) * tile, y0 = (index / tiles_x) * tile;
                        const int x1 = std::min(x0 + tile, width), y1 = std::min(y0 + tile, height);
                        if (options.ray_streams) {
                          renderer.RenderStream(x0, y0, x1, y1);
                        } else {
                          renderer.RenderPackets(x0, y0, x1, y1);
                        }
                      }
                    });
}

std::vector<float> PixelRaysInWorld(const Raycaster& raycaster, const Camera& camera,
                                    const Rigid3& cam_from_world) {
  CADINSPECT_CHECK(camera.valid()) << "camera not initialised";
  const PixelRayGenerator rays(raycaster, camera, cam_from_world);
  const int width = camera.width();
  std::vector<float> values(static_cast<std::size_t>(width) * camera.height() * 6);
  tbb::parallel_for(tbb::blocked_range<int>(0, camera.height()),
                    [&](const tbb::blocked_range<int>& rows) {
                      for (int v = rows.begin(); v != rows.end(); ++v) {
                        for (int u = 0; u < width; ++u) {
                          Eigen::Vector3f origin, direction;
                          rays.Ray(u, v, &origin, &direction);
                          float* out = &values[(static_cast<std::size_t>(v) * width + u) * 6];
                          out[0] = origin.x();
                          out[1] = origin.y();
                          out[2] = origin.z();
                          out[3] = direction.x();
                          out[4] = direction.y();
                          out[5] = direction.z();
                        }
                      }
                    });
  return values;
}

}  // namespace cadinspect
