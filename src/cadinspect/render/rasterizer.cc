#include "cadinspect/render/rasterizer.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "cadinspect/util/check.h"

namespace cadinspect {
namespace {

// Triangles per binning task: a fixed split (it does not depend on the thread count;
// the tile lists are in (part, triangle) order anyway).
constexpr std::size_t kBinChunk = 16384;
constexpr double kNegInfinity = -std::numeric_limits<double>::infinity();

// A cache hint that the compiler keeps (it dropped __builtin_prefetch here).
inline void Prefetch(const char* address) {
#if defined(__x86_64__)
  asm volatile("prefetcht0 %0" : : "m"(*address));
#else
  __builtin_prefetch(address);
#endif
}

// A vertex in the camera frame (double, from Embree's float world vertices) and its
// pixel coordinates (pinhole: meaningless when z <= near).
struct ProjectedVertex {
  double x, y;           // pixel coordinates
  double cam_x, cam_y, cam_z;  // camera frame, mm
};

// ceil(x) for 0 <= x < 2^31 without a libm call (no SSE4.1 round instruction in the
// baseline x86-64 build).
inline int CeilNonNegative(double x) {
  const int truncated = static_cast<int>(x);
  return truncated + (static_cast<double>(truncated) < x ? 1 : 0);
}

struct Point2 {
  double x, y;
};

// A triangle after near clipping: a convex polygon of 0, 3 or 4 pixel-space vertices.
struct ScreenPolygon {
  int count = 0;
  Point2 p[4];
};

// An inclusive pixel rectangle; empty when x0 > x1 or y0 > y1.
struct PixelRect {
  int x0, y0, x1, y1;
  bool empty() const { return x0 > x1 || y0 > y1; }
};

struct Chunk {
  int part;
  std::size_t begin, end;  // triangles [begin, end) of the part
};

struct TriangleRef {
  int part;
  int triangle;
};

// Everything shared by the passes of one rasterisation.
class RasterContext {
 public:
  RasterContext(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                const RasterOptions& options)
      : raycaster_(raycaster),
        telecentric_(camera.model() == CameraModel::kTelecentric),
        width_(camera.width()),
        height_(camera.height()),
        fx_(camera.fx()),
        fy_(camera.fy()),
        cx_(camera.cx()),
        cy_(camera.cy()),
        inverse_fx_(1.0 / camera.fx()),
        inverse_fy_(1.0 / camera.fy()),
        near_(options.near_mm),
        rotation_(cam_from_world.rotation()),
        translation_(cam_from_world.translation()) {}

  // Projects the vertices of the visible parts.
  void ProjectVertices(std::span<const std::uint8_t> visible) {
    const int parts = raycaster_.part_count();
    vertex_base_.assign(parts, 0);
    triangles_.assign(parts, nullptr);
    for (int part = 0; part < parts; ++part) triangles_[part] = raycaster_.part_triangles(part).data();
    std::size_t total = 0;
    for (int part = 0; part < parts; ++part) {
      vertex_base_[part] = total;
      if (visible[part] && raycaster_.part_world_vertices(part) != nullptr)
        total += raycaster_.part_vertex_count(part);
    }
    vertices_.resize(total);
    for (int part = 0; part < parts; ++part) {
      const float* world = raycaster_.part_world_vertices(part);
      if (!visible[part] || world == nullptr) continue;
      ProjectedVertex* out = vertices_.data() + vertex_base_[part];
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, raycaster_.part_vertex_count(part), 8192),
                        [&](const tbb::blocked_range<std::size_t>& range) {
                          for (std::size_t v = range.begin(); v != range.end(); ++v) {
                            const Eigen::Vector3d p(world[3 * v], world[3 * v + 1], world[3 * v + 2]);
                            const Eigen::Vector3d c = rotation_ * p + translation_;
                            ProjectedVertex& q = out[v];
                            q.cam_x = c.x();
                            q.cam_y = c.y();
                            q.cam_z = c.z();
                            if (telecentric_) {
                              q.x = fx_ * c.x() + cx_;
                              q.y = fy_ * c.y() + cy_;
                            } else {
                              q.x = fx_ * (c.x() / c.z()) + cx_;
                              q.y = fy_ * (c.y() / c.z()) + cy_;
                            }
                          }
                        });
    }
  }

  // The triangle's pixel-space polygon after clipping to z >= near (pinhole).
  void Polygon(int part, int triangle, ScreenPolygon* polygon) const {
    const Triangle& t = triangles_[part][triangle];
    const ProjectedVertex* base = vertices_.data() + vertex_base_[part];
    const ProjectedVertex* v[3] = {&base[t[0]], &base[t[1]], &base[t[2]]};
    if (telecentric_ || (v[0]->cam_z > near_ && v[1]->cam_z > near_ && v[2]->cam_z > near_)) {
      polygon->count = 3;
      for (int i = 0; i < 3; ++i) polygon->p[i] = {v[i]->x, v[i]->y};
      return;
    }
    // Sutherland-Hodgman against z = near. A clipped edge's end is computed from its
    // two vertices in vertex-index order, so that both triangles of a shared edge get
    // the same point.
    polygon->count = 0;
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3;
      const bool inside_i = v[i]->cam_z > near_, inside_j = v[j]->cam_z > near_;
      if (inside_i) polygon->p[polygon->count++] = {v[i]->x, v[i]->y};
      if (inside_i != inside_j) {
        const ProjectedVertex* a = v[i];
        const ProjectedVertex* b = v[j];
        if (t[j] < t[i]) std::swap(a, b);
        const double s = (near_ - a->cam_z) / (b->cam_z - a->cam_z);
        const double x = a->cam_x + s * (b->cam_x - a->cam_x);
        const double y = a->cam_y + s * (b->cam_y - a->cam_y);
        polygon->p[polygon->count++] = {fx_ * (x / near_) + cx_, fy_ * (y / near_) + cy_};
      }
    }
  }

  // Pixel centres that the polygon's bounding box contains, within the image.
  PixelRect Bounds(const ScreenPolygon& polygon) const {
    if (polygon.count == 0) return {0, 0, -1, -1};
    double min_x = polygon.p[0].x, max_x = min_x, min_y = polygon.p[0].y, max_y = min_y;
    for (int i = 1; i < polygon.count; ++i) {
      min_x = std::min(min_x, polygon.p[i].x);
      max_x = std::max(max_x, polygon.p[i].x);
      min_y = std::min(min_y, polygon.p[i].y);
      max_y = std::max(max_y, polygon.p[i].y);
    }
    // Clamped in double first: clipped vertices may project far outside (or be NaN for
    // degenerate input, which then covers nothing).
    if (!(max_x >= 0.0 && max_y >= 0.0 && min_x <= width_ - 1.0 && min_y <= height_ - 1.0))
      return {0, 0, -1, -1};
    return {CeilNonNegative(std::max(min_x, 0.0)), CeilNonNegative(std::max(min_y, 0.0)),
            static_cast<int>(std::min(max_x, width_ - 1.0)),  // floor of a value >= 0
            static_cast<int>(std::min(max_y, height_ - 1.0))};
  }

  // The pixel nearness w(u, v) = wu * u + wv * v + w0 of the triangle's plane, larger
  // nearer: 1/z for a pinhole camera, -z for a telecentric one. False when the plane
  // is seen edge-on (it covers no pixel centre then, up to rounding).
  bool Plane(int part, int triangle, double* wu, double* wv, double* w0, float* normal) const {
    const Triangle& t = triangles_[part][triangle];
    const ProjectedVertex* base = vertices_.data() + vertex_base_[part];
    const ProjectedVertex& a = base[t[0]];
    const ProjectedVertex& b = base[t[1]];
    const ProjectedVertex& c = base[t[2]];
    const Eigen::Vector3d pa(a.cam_x, a.cam_y, a.cam_z);
    const Eigen::Vector3d n =
        (Eigen::Vector3d(b.cam_x, b.cam_y, b.cam_z) - pa).cross(Eigen::Vector3d(c.cam_x, c.cam_y, c.cam_z) - pa);
    const double d = n.dot(pa);
    // Unnormalised (the renderer normalises it in float, as it does Embree's Ng): twice
    // the triangle's area in mm^2, well inside float's range for any real mesh.
    if (!(n.squaredNorm() > 0.0)) return false;
    for (int k = 0; k < 3; ++k) normal[k] = static_cast<float>(n[k]);
    if (telecentric_) {
      // z = (d - nx X - ny Y) / nz with X = (u - cx) / fx, Y = (v - cy) / fy.
      if (n.z() == 0.0) return false;
      const double inverse_nz = 1.0 / n.z();
      *wu = n.x() * inverse_fx_ * inverse_nz;
      *wv = n.y() * inverse_fy_ * inverse_nz;
      *w0 = (-n.x() * cx_ * inverse_fx_ - n.y() * cy_ * inverse_fy_ - d) * inverse_nz;
    } else {
      // 1/z = n . (X/z, Y/z, 1) / d.
      if (d == 0.0) return false;
      const double inverse_d = 1.0 / d;
      *wu = n.x() * inverse_fx_ * inverse_d;
      *wv = n.y() * inverse_fy_ * inverse_d;
      *w0 = (n.z() - n.x() * cx_ * inverse_fx_ - n.y() * cy_ * inverse_fy_) * inverse_d;
    }
    return true;
  }

  // Hints the cache about a triangle rasterised soon: its indices (far ahead) or its
  // vertices (near ahead). Tiles visit the mesh out of memory order.
  void PrefetchIndices(int part, int triangle) const {
    Prefetch(reinterpret_cast<const char*>(&triangles_[part][triangle]));
  }
  void PrefetchVertices(int part, int triangle) const {
    const Triangle& t = triangles_[part][triangle];
    const ProjectedVertex* base = vertices_.data() + vertex_base_[part];
    for (int i = 0; i < 3; ++i) {
      const char* address = reinterpret_cast<const char*>(&base[t[i]]);
      Prefetch(address);
      Prefetch(address + sizeof(ProjectedVertex) - 1);
    }
  }

  bool telecentric() const { return telecentric_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  const Raycaster& raycaster_;
  bool telecentric_;
  int width_, height_;
  double fx_, fy_, cx_, cy_, inverse_fx_, inverse_fy_, near_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
  std::vector<std::size_t> vertex_base_;  // per part, into vertices_
  std::vector<const Triangle*> triangles_;  // per part, its mesh's triangles
  std::vector<ProjectedVertex> vertices_;
};

// What a tile's pixels point to: one entry per triangle reference rasterised in it.
struct TileTriangle {
  int part, triangle;
  float normal[3];  // camera frame, not unit
};

// One tile's z-buffer, allocated once per thread: per pixel the nearness of the nearest
// surface so far and the index of its TileTriangle (-1: none).
struct TileBuffers {
  std::vector<double> nearness;
  std::vector<int> slot;
  std::vector<TileTriangle> triangles;
  std::vector<int> part, triangle;  // the resolved tile
  std::vector<float> depth;
  std::vector<float> normal;  // 3 per pixel
};

// Rasterises the triangle (a, b, c) into the tile's rectangle `rect` (inclusive pixel
// bounds, within the tile whose top-left pixel is (tile_x0, tile_y0) and rows
// `stride` wide).
//
// Edge functions are evaluated directly (not incrementally) in double from the edge's
// two end points taken in a canonical (lexicographic) order and then negated as
// needed, so that two triangles sharing an edge compute exactly opposite values at
// every pixel centre. On an edge (value 0) the top-left rule decides: the pixel
// belongs to the triangle whose edge, oriented with the interior on its positive side,
// points up (dy < 0) or, horizontal, right (dy = 0, dx > 0): exactly one of two
// triangles on either side of the edge.
void RasterTriangle(const Point2& a, const Point2& b, const Point2& c, const PixelRect& rect,
                    int tile_x0, int tile_y0, int stride, double wu, double wv, double w0,
                    bool positive_w, int slot, TileBuffers* buffers) {
  const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
  if (!(area != 0.0)) return;  // degenerate (or NaN)
  const double orientation = area > 0.0 ? 1.0 : -1.0;
  const Point2* p[3] = {&a, &b, &c};
  double ex[3], ey[3], sdx[3], sdy[3];
  bool top_left[3];
  for (int i = 0; i < 3; ++i) {
    const Point2* from = p[i];
    const Point2* to = p[(i + 1) % 3];
    double sign = orientation;
    if (to->x < from->x || (to->x == from->x && to->y < from->y)) {
      std::swap(from, to);
      sign = -sign;
    }
    ex[i] = from->x;
    ey[i] = from->y;
    // Negation by sign is exact: every value below is exactly the negative of the
    // other triangle's on a shared edge.
    sdx[i] = sign * (to->x - from->x);
    sdy[i] = sign * (to->y - from->y);
    // The oriented edge (interior on its positive side) is sign * (to - from).
    top_left[i] = sdy[i] < 0.0 || (sdy[i] == 0.0 && sdx[i] > 0.0);
  }
  for (int v = rect.y0; v <= rect.y1; ++v) {
    const double fv = v;
    // e_i(u) = sdx (v - ey) - sdy (u - ex), evaluated as c_i - sdy u.
    const double c0 = sdx[0] * (fv - ey[0]) + sdy[0] * ex[0];
    const double c1 = sdx[1] * (fv - ey[1]) + sdy[1] * ex[1];
    const double c2 = sdx[2] * (fv - ey[2]) + sdy[2] * ex[2];
    const double w_row = wv * fv + w0;
    const std::size_t row = static_cast<std::size_t>(v - tile_y0) * stride;
    double* nearness = buffers->nearness.data() + row;
    int* slots = buffers->slot.data() + row;
    // Branch-free: which pixels a small triangle covers is not predictable. Rows of at
    // most 4 pixels (most triangles of a dense mesh) run a fixed 4 lanes, masked, so
    // that the loop's end is predictable; the buffers have 4 entries of padding.
    const bool narrow = rect.x1 - rect.x0 < 4;
    const int u_end = narrow ? rect.x0 + 3 : rect.x1;
#pragma GCC unroll 4
    for (int u = rect.x0; u <= u_end; ++u) {
      const double fu = u;
      const double e0 = c0 - sdy[0] * fu;
      const double e1 = c1 - sdy[1] * fu;
      const double e2 = c2 - sdy[2] * fu;
      const bool inside = ((e0 > 0.0) | ((e0 == 0.0) & top_left[0])) &
                          ((e1 > 0.0) | ((e1 == 0.0) & top_left[1])) &
                          ((e2 > 0.0) | ((e2 == 0.0) & top_left[2]));
      const double w = wu * fu + w_row;
      // Strict: an exact tie keeps the earlier (part, triangle). Pinhole: w <= 0 would
      // be behind the camera (by rounding at the clipped edge).
      const int i = u - tile_x0;
      const bool nearer = inside & (u <= rect.x1) & (w > nearness[i]) & (!positive_w | (w > 0.0));
      nearness[i] = nearer ? w : nearness[i];
      slots[i] = nearer ? slot : slots[i];
    }
  }
}

}  // namespace

void RasterOptions::Check() const {
  CADINSPECT_CHECK(tile_size >= 8 && tile_size <= 256)
      << "RasterOptions.tile_size must be in [8, 256], got " << tile_size;
  CADINSPECT_CHECK(std::isfinite(near_mm) && near_mm > 0)
      << "RasterOptions.near_mm must be > 0, got " << near_mm;
}

bool CanRasterize(const Camera& camera) {
  return camera.valid() && (camera.model() == CameraModel::kTelecentric || !camera.HasDistortion());
}

void Rasterize(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
               std::span<const std::uint8_t> visible, const RasterOptions& options,
               const RasterResolveFunction& resolve) {
  options.Check();
  CADINSPECT_CHECK(CanRasterize(camera)) << "Rasterize needs an undistorted pinhole or a telecentric camera";
  CADINSPECT_CHECK(static_cast<int>(visible.size()) == raycaster.part_count())
      << "Rasterize: visible has " << visible.size() << " entries for " << raycaster.part_count() << " parts";
  CADINSPECT_CHECK(resolve != nullptr);

  RasterContext context(raycaster, camera, cam_from_world, options);
  context.ProjectVertices(visible);
  const int width = camera.width(), height = camera.height();
  const int tile = options.tile_size;
  const int tiles_x = (width + tile - 1) / tile, tiles_y = (height + tile - 1) / tile;
  const std::size_t tile_count = static_cast<std::size_t>(tiles_x) * tiles_y;
  CADINSPECT_CHECK(tiles_x < 65536 && tiles_y < 65536) << "Rasterize: image too large";

  std::vector<Chunk> chunks;
  for (int part = 0; part < raycaster.part_count(); ++part) {
    if (!visible[part]) continue;
    const std::size_t count = raycaster.part_triangles(part).size();
    for (std::size_t begin = 0; begin < count; begin += kBinChunk)
      chunks.push_back({part, begin, std::min(count, begin + kBinChunk)});
  }

  // Binning: count per (chunk, tile), exclusive prefix sum in (tile, chunk) order, fill.
  // Within a tile the references are in chunk order, i.e. (part, triangle) order.
  // The count pass keeps each triangle's tile rectangle (tx0, ty0, tx1, ty1, 16 bits
  // each; tx0 > tx1 when culled) for the fill pass.
  std::vector<std::uint32_t> cursor(chunks.size() * tile_count, 0);
  std::vector<std::size_t> chunk_first(chunks.size() + 1, 0);
  for (std::size_t c = 0; c < chunks.size(); ++c)
    chunk_first[c + 1] = chunk_first[c] + (chunks[c].end - chunks[c].begin);
  std::vector<std::uint64_t> tile_rects(chunk_first.back());
  constexpr std::uint64_t kCulled = 1;  // tx0 = 1 > tx1 = 0
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      ScreenPolygon polygon;
                      for (std::size_t c = range.begin(); c != range.end(); ++c) {
                        std::uint32_t* counts = cursor.data() + c * tile_count;
                        const Chunk& chunk = chunks[c];
                        std::uint64_t* rects = tile_rects.data() + chunk_first[c] - chunk.begin;
                        for (std::size_t t = chunk.begin; t != chunk.end; ++t) {
                          context.Polygon(chunk.part, static_cast<int>(t), &polygon);
                          const PixelRect rect = context.Bounds(polygon);
                          if (rect.empty()) {
                            rects[t] = kCulled;
                            continue;
                          }
                          const std::uint64_t tx0 = rect.x0 / tile, tx1 = rect.x1 / tile,
                                              ty0 = rect.y0 / tile, ty1 = rect.y1 / tile;
                          rects[t] = tx0 | (ty0 << 16) | (tx1 << 32) | (ty1 << 48);
                          for (std::uint64_t ty = ty0; ty <= ty1; ++ty)
                            for (std::uint64_t tx = tx0; tx <= tx1; ++tx) ++counts[ty * tiles_x + tx];
                        }
                      }
                    });
  std::vector<std::size_t> tile_begin(tile_count + 1, 0);
  std::size_t total = 0;
  for (std::size_t t = 0; t < tile_count; ++t) {
    tile_begin[t] = total;
    for (std::size_t c = 0; c < chunks.size(); ++c) {
      std::uint32_t& entry = cursor[c * tile_count + t];
      const std::uint32_t count = entry;
      CADINSPECT_CHECK(total < std::numeric_limits<std::uint32_t>::max() - count)
          << "Rasterize: too many triangle references";
      entry = static_cast<std::uint32_t>(total);
      total += count;
    }
  }
  tile_begin[tile_count] = total;
  std::vector<TriangleRef> refs(total);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t c = range.begin(); c != range.end(); ++c) {
                        std::uint32_t* next = cursor.data() + c * tile_count;
                        const Chunk& chunk = chunks[c];
                        const std::uint64_t* rects = tile_rects.data() + chunk_first[c] - chunk.begin;
                        for (std::size_t t = chunk.begin; t != chunk.end; ++t) {
                          const std::uint64_t r = rects[t];
                          const std::uint64_t tx0 = r & 0xFFFF, ty0 = (r >> 16) & 0xFFFF,
                                              tx1 = (r >> 32) & 0xFFFF, ty1 = r >> 48;
                          for (std::uint64_t ty = ty0; ty <= ty1; ++ty)
                            for (std::uint64_t tx = tx0; tx <= tx1; ++tx)
                              refs[next[ty * tiles_x + tx]++] = {chunk.part, static_cast<int>(t)};
                        }
                      }
                    });

  // Tiles in parallel, each owning its pixels.
  const bool positive_w = !context.telecentric();
  tbb::enumerable_thread_specific<TileBuffers> scratch;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tile_count, 1),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      TileBuffers& buffers = scratch.local();
                      const std::size_t pixels = static_cast<std::size_t>(tile) * tile;
                      buffers.nearness.resize(pixels + 4);  // padding for RasterTriangle's lanes
                      buffers.slot.resize(pixels + 4);
                      buffers.part.resize(pixels);
                      buffers.triangle.resize(pixels);
                      buffers.depth.resize(pixels);
                      buffers.normal.resize(3 * pixels);
                      for (std::size_t index = range.begin(); index != range.end(); ++index) {
                        const int x0 = static_cast<int>(index % tiles_x) * tile;
                        const int y0 = static_cast<int>(index / tiles_x) * tile;
                        const int x1 = std::min(x0 + tile, width), y1 = std::min(y0 + tile, height);
                        const int stride = x1 - x0;
                        const std::size_t count = static_cast<std::size_t>(stride) * (y1 - y0);
                        std::fill_n(buffers.nearness.begin(), count, kNegInfinity);
                        std::fill_n(buffers.slot.begin(), count, -1);
                        buffers.triangles.clear();
                        const PixelRect tile_rect{x0, y0, x1 - 1, y1 - 1};
                        ScreenPolygon polygon;
                        const std::size_t end = tile_begin[index + 1];
                        constexpr std::size_t kIndexAhead = 16, kVertexAhead = 8;
                        for (std::size_t r = tile_begin[index]; r != end; ++r) {
                          if (r + kIndexAhead < end)
                            context.PrefetchIndices(refs[r + kIndexAhead].part, refs[r + kIndexAhead].triangle);
                          if (r + kVertexAhead < end)
                            context.PrefetchVertices(refs[r + kVertexAhead].part, refs[r + kVertexAhead].triangle);
                          const TriangleRef ref = refs[r];
                          context.Polygon(ref.part, ref.triangle, &polygon);
                          PixelRect rect = context.Bounds(polygon);
                          rect.x0 = std::max(rect.x0, tile_rect.x0);
                          rect.y0 = std::max(rect.y0, tile_rect.y0);
                          rect.x1 = std::min(rect.x1, tile_rect.x1);
                          rect.y1 = std::min(rect.y1, tile_rect.y1);
                          if (rect.empty()) continue;
                          double wu, wv, w0;
                          TileTriangle entry{ref.part, ref.triangle, {0, 0, 0}};
                          if (!context.Plane(ref.part, ref.triangle, &wu, &wv, &w0, entry.normal)) continue;
                          const int slot = static_cast<int>(buffers.triangles.size());
                          buffers.triangles.push_back(entry);
                          // A fan over the (convex) clipped polygon.
                          for (int k = 1; k + 1 < polygon.count; ++k) {
                            RasterTriangle(polygon.p[0], polygon.p[k], polygon.p[k + 1], rect, x0, y0,
                                           stride, wu, wv, w0, positive_w, slot, &buffers);
                          }
                        }
                        for (std::size_t i = 0; i < count; ++i) {
                          const int slot = buffers.slot[i];
                          if (slot < 0) {
                            buffers.part[i] = -1;
                            buffers.triangle[i] = -1;
                            buffers.depth[i] = 0.0f;
                            buffers.normal[3 * i] = buffers.normal[3 * i + 1] = buffers.normal[3 * i + 2] = 0.0f;
                            continue;
                          }
                          const TileTriangle& hit = buffers.triangles[slot];
                          const double w = buffers.nearness[i];
                          buffers.part[i] = hit.part;
                          buffers.triangle[i] = hit.triangle;
                          buffers.depth[i] = positive_w ? static_cast<float>(1.0 / w) : static_cast<float>(-w);
                          buffers.normal[3 * i] = hit.normal[0];
                          buffers.normal[3 * i + 1] = hit.normal[1];
                          buffers.normal[3 * i + 2] = hit.normal[2];
                        }
                        RasterTile result;
                        result.x0 = x0;
                        result.y0 = y0;
                        result.x1 = x1;
                        result.y1 = y1;
                        result.part = buffers.part.data();
                        result.triangle = buffers.triangle.data();
                        result.depth = buffers.depth.data();
                        result.normal = buffers.normal.data();
                        resolve(result);
                      }
                    });
}

}  // namespace cadinspect
