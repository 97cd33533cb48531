// Dense rendering of a Raycaster scene through a Camera: depth, part id, triangle id,
// normal and shaded grey buffers. The one renderer: the simulator renders the true
// scene with it, inspection the nominal CAD.
//
// Rays go through pixel centres (pixel (0,0) is the centre of the top-left pixel) as
// Camera::Unproject gives them: pinhole rays from the camera centre (with distortion,
// through the undistorted point; the per-pixel undistortion is computed once per
// camera and cached), telecentric rays parallel to the optical axis, starting behind
// the scene's bounding box so that everything is in front. Tiles of pixels are traced
// in parallel (oneTBB) as coherent 4x4 packets (rtcIntersect16); the output does not
// depend on the thread count.
//
// For a camera without distortion (pinhole with all-zero distortion, or telecentric)
// the primary buffers are rasterised instead (render/rasterizer.h: the same pixel
// centres, the same Embree vertices, a tiled z-buffer) unless RenderOptions::method
// asks for ray casting; normals and shading go through the same per-pixel code in both
// methods, and shadow rays are always Embree rays.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/rasterizer.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/shading.h"

namespace cadinspect {

struct RenderOptions {
  enum class Method {
    kAuto,     // kRaster when the camera allows it (CanRasterize), else kRayCast
    kRayCast,  // one Embree ray per pixel centre
    kRaster,   // tiled z-buffer; an undistorted camera is required (CADINSPECT_CHECK)
  };
  // How the primary buffers are computed; both give the same buffers up to rounding
  // (pixel centres on triangle edges may go to either triangle).
  Method method = Method::kAuto;
  bool depth = true;        // fill RenderBuffers::depth
  bool part_id = true;      // fill RenderBuffers::part_id
  bool triangle_id = true;  // fill RenderBuffers::triangle_id
  bool normal = true;       // fill RenderBuffers::normal
  bool shaded = true;       // fill RenderBuffers::shaded
  std::vector<int> hidden_parts;  // parts the rays pass through (indices into Assembly::parts)
  std::vector<int> only_parts;    // if not empty, the only parts that are rendered
  ShadingOptions shading;         // lights and background of the shaded buffer
  // Ray casting: side of the square pixel tiles given to oneTBB; multiple of 4, 4..256.
  int tile_size = 16;
  // Trace each tile as one coherent ray stream (rtcIntersect1M) instead of 4x4
  // rtcIntersect16 packets. Same result; packets measured faster (docs/BENCHMARKS.md).
  bool ray_streams = false;
  RasterOptions raster;  // tiles and near plane of the rasteriser (method kRaster)

  // Only the depth buffer (a depth camera's view, a silhouette): the other buffers off.
  static RenderOptions DepthOnly() {
    RenderOptions options;
    options.part_id = options.triangle_id = options.normal = options.shaded = false;
    return options;
  }

  // InternalError naming the bad field.
  void Check() const;
};

// Unrequested buffers are empty. All requested buffers have the camera's size.
struct RenderBuffers {
  cv::Mat depth;        // CV_32F, z in the camera frame (mm), 0 where nothing is hit
  cv::Mat part_id;      // CV_32S, part index, -1 for background
  cv::Mat triangle_id;  // CV_32S, triangle index in the part's mesh, -1 for background
  cv::Mat normal;       // CV_32FC3, unit normal (x, y, z) in the camera frame turned to
                        // face the camera; (0, 0, 0) for background
  cv::Mat shaded;       // CV_32F grey 0..1 (shading.h); ShadingOptions::background where no hit
};

RenderBuffers Render(const Raycaster& raycaster, const Camera& camera,
                     const Rigid3& cam_from_world, const RenderOptions& options = {});
// The same into *buffers, reusing their allocations where size and type match
// (cv::Mat::create: a shallow copy the caller kept of a reused buffer sees the new
// image) and releasing the unrequested ones. For rendering many frames.
void RenderInto(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                const RenderOptions& options, RenderBuffers* buffers);

// The rays Render casts, row-major per pixel, as the float32 values given to Embree:
// (origin x y z, direction x y z) in the world frame. Directions are not unit: for a
// pinhole camera their camera-frame z is 1 (so the hit distance is the depth), for a
// telecentric one they are unit. For benchmarks and peer comparisons.
std::vector<float> PixelRaysInWorld(const Raycaster& raycaster, const Camera& camera,
                                    const Rigid3& cam_from_world);

}  // namespace cadinspect
