// What the context of one element (the assembly without it) shows at the pixel centres
// of one view: the part hit, its depth and its normal, which the parasitic filter reads
// along the edgelets' search lines (compare/edgelet_matching.h).
//
// A pose search filters the same element's edgelets at many placements close to each
// other, so their search lines cover mostly the same pixels, and the context does not
// move with the element. A sampler that keeps what it has cast casts each pixel's ray
// once per element and view. A sample is the ray's own answer whoever asks first, so
// results do not depend on the order of the queries or on the thread count.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

// The context at one pixel centre.
struct ContextSample {
  int part = -1;
  float depth = 0;  // camera z, 0 when nothing is hit
  Eigen::Vector3f normal = Eigen::Vector3f::Zero();  // unit, turned to face the camera
};

class ContextSampler {
 public:
  // keep = false: nothing is kept (a one-off filtering).
  ContextSampler(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world, int element,
                 bool keep = true);
  ~ContextSampler();
  ContextSampler(const ContextSampler&) = delete;
  ContextSampler& operator=(const ContextSampler&) = delete;

  int element() const { return element_; }
  const Rigid3& cam_from_world() const { return cam_from_world_; }
  // samples[i] for pixels[i] (inside the image). Thread-safe.
  void Sample(std::span<const Eigen::Vector2i> pixels, std::vector<ContextSample>* samples) const;
  // Rays cast so far (for tests and benchmarks).
  std::size_t rays_cast() const;

 private:
  struct Tile;
  static constexpr int kTile = 16;
  const Raycaster& raycaster_;
  Camera camera_;
  Rigid3 cam_from_world_, world_from_cam_;
  int element_;
  bool keep_;
  int tiles_x_ = 0;
  mutable std::mutex mutex_;
  mutable std::vector<std::unique_ptr<Tile>> tiles_;
  mutable std::size_t rays_cast_ = 0;
};

}  // namespace cadinspect
