#include "cadinspect/compare/context_sampler.h"

#include <array>

#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/util/check.h"

namespace cadinspect {

struct ContextSampler::Tile {
  std::array<ContextSample, kTile * kTile> samples;
  std::array<std::uint8_t, kTile * kTile> cast{};
};

ContextSampler::ContextSampler(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                               int element, bool keep)
    : raycaster_(raycaster),
      camera_(camera),
      cam_from_world_(cam_from_world),
      world_from_cam_(cam_from_world.Inverse()),
      element_(element),
      keep_(keep) {
  CADINSPECT_CHECK(element >= 0 && element < raycaster.part_count()) << "a context sampler for part " << element;
  tiles_x_ = (camera.width() + kTile - 1) / kTile;
  if (keep_) tiles_.resize(static_cast<std::size_t>(tiles_x_) * ((camera.height() + kTile - 1) / kTile));
}

ContextSampler::~ContextSampler() = default;

std::size_t ContextSampler::rays_cast() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return rays_cast_;
}

void ContextSampler::Sample(std::span<const Eigen::Vector2i> pixels, std::vector<ContextSample>* samples) const {
  samples->assign(pixels.size(), ContextSample{});
  auto tile_of = [&](const Eigen::Vector2i& p) {
    return static_cast<std::size_t>((p.y() / kTile) * tiles_x_ + p.x() / kTile);
  };
  auto slot_of = [&](const Eigen::Vector2i& p) { return static_cast<std::size_t>((p.y() % kTile) * kTile + p.x() % kTile); };
  for (const Eigen::Vector2i& p : pixels)
    CADINSPECT_CHECK(p.x() >= 0 && p.y() >= 0 && p.x() < camera_.width() && p.y() < camera_.height())
        << "a context sample inside the image, not at " << p.transpose();
  // What is kept already; the rest is cast (outside the lock) and kept.
  std::vector<std::size_t> missing;
  if (keep_) {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      const Tile* tile = tiles_[tile_of(pixels[i])].get();
      const std::size_t slot = slot_of(pixels[i]);
      if (tile && tile->cast[slot])
        (*samples)[i] = tile->samples[slot];
      else
        missing.push_back(i);
    }
  } else {
    missing.resize(pixels.size());
    for (std::size_t i = 0; i < pixels.size(); ++i) missing[i] = i;
  }
  if (missing.empty()) return;
  std::vector<Ray3> rays;
  rays.reserve(missing.size());
  for (std::size_t i : missing) rays.push_back(PixelRay(camera_, world_from_cam_, raycaster_, pixels[i]));
  RayQuery query;
  query.hidden_parts = {element_};
  const std::vector<RayHit> hits = raycaster_.Cast(rays, query);
  for (std::size_t k = 0; k < missing.size(); ++k) {
    ContextSample& s = (*samples)[missing[k]];
    if (!hits[k].hit()) continue;
    s.part = hits[k].part;
    const Eigen::Vector3d point = rays[k].origin + static_cast<double>(hits[k].distance) * rays[k].direction.normalized();
    s.depth = static_cast<float>((cam_from_world_ * point).z());
    Eigen::Vector3f n = hits[k].normal_in_world;
    if (n.dot(rays[k].direction.cast<float>()) > 0) n = -n;  // face the camera
    s.normal = n;
  }
  const std::lock_guard<std::mutex> lock(mutex_);
  rays_cast_ += rays.size();
  if (!keep_) return;
  for (std::size_t i : missing) {
    std::unique_ptr<Tile>& tile = tiles_[tile_of(pixels[i])];
    if (!tile) tile = std::make_unique<Tile>();
    const std::size_t slot = slot_of(pixels[i]);
    tile->samples[slot] = (*samples)[i];
    tile->cast[slot] = 1;
  }
}

}  // namespace cadinspect
