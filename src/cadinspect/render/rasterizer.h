// Tiled z-buffer rasteriser for the dense primary buffers of an undistorted camera
// (pinhole with all-zero distortion, or telecentric). Render() (render/renderer.h) uses
// it instead of tracing one Embree ray per pixel when the camera allows it; Embree stays
// the renderer of sparse queries, of distorted cameras and of shadow rays.
//
// It samples exactly what the ray caster samples: pixel (u, v) at its centre (pixel
// (0,0) is the centre of the top-left pixel), against the world-frame float vertices
// Embree holds (Raycaster::part_world_vertices), transformed to the camera frame in
// double. Coverage is decided by edge functions in double with a top-left tie rule, so
// that a pixel centre on an edge shared by two triangles is covered by exactly one of
// them (watertight, like Embree's robust mode); depth is the intersection of the pixel
// ray with the triangle's plane (1/z affine in the pixel for a pinhole camera, z affine
// for a telecentric one). No back-face culling; the nearest surface wins and exact ties
// go to the smaller (part, triangle). Pinhole triangles are clipped to z >= near_mm
// (Sutherland-Hodgman) before projection.
//
// Parallelism: triangles are binned into square screen tiles in fixed chunks (count,
// prefix sum, fill: each tile's list is in (part, triangle) order whatever the thread
// count), then tiles are rasterised in parallel with oneTBB, each owning its pixels.
// The result does not depend on the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <span>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

struct RasterOptions {
  // Side (pixels) of the square screen tiles that triangles are binned into and that
  // oneTBB rasterises in parallel; 8..256.
  int tile_size = 64;
  // Pinhole: triangles are clipped to camera-frame z >= near_mm (mm) before projection;
  // > 0.
  double near_mm = 1e-3;

  // InternalError naming the bad field.
  void Check() const;
};

// True when the rasteriser can render this camera: pinhole without distortion, or
// telecentric.
bool CanRasterize(const Camera& camera);

// One tile's nearest surfaces, handed to the resolve function. Arrays are row-major
// with (x1 - x0) entries per row, valid during the call only.
struct RasterTile {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // pixels [x0, x1) x [y0, y1)
  const int* part = nullptr;           // part index, -1 where nothing is hit
  const int* triangle = nullptr;       // triangle index in the part's mesh, -1 for none
  const float* depth = nullptr;        // camera-frame z (mm), 0 where nothing is hit
  // Normal (x, y, z per pixel, not unit) of the hit triangle's plane in the camera frame, of
  // either sign (not yet turned to face the camera); (0, 0, 0) where nothing is hit.
  const float* normal = nullptr;
};

// Called once per tile, from oneTBB worker threads, for every tile of the image
// (empty tiles included); different tiles may be resolved at the same time.
using RasterResolveFunction = std::function<void(const RasterTile&)>;

// Rasterises the parts with visible[part] != 0 (Raycaster::PartVisibility's output,
// one entry per part) through the camera (CanRasterize must hold: CADINSPECT_CHECK)
// and hands each tile to `resolve`.
void Rasterize(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
               std::span<const std::uint8_t> visible, const RasterOptions& options,
               const RasterResolveFunction& resolve);

}  // namespace cadinspect
