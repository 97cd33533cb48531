#include "cadinspect/render/shading.h"

#include <cmath>

#include "cadinspect/util/check.h"

namespace cadinspect {

void ShadingOptions::Check() const {
  CADINSPECT_CHECK(std::isfinite(ambient) && ambient >= 0)
      << "ShadingOptions.ambient must be >= 0, got " << ambient;
  CADINSPECT_CHECK(std::isfinite(ring_light) && ring_light >= 0)
      << "ShadingOptions.ring_light must be >= 0, got " << ring_light;
  CADINSPECT_CHECK(background >= 0 && background <= 1)
      << "ShadingOptions.background must be in [0, 1], got " << background;
  CADINSPECT_CHECK(std::isfinite(shadow_bias_mm) && shadow_bias_mm >= 0)
      << "ShadingOptions.shadow_bias_mm must be >= 0, got " << shadow_bias_mm;
  for (std::size_t i = 0; i < directional.size(); ++i) {
    const DirectionalLight& light = directional[i];
    CADINSPECT_CHECK(light.direction_in_world.allFinite() &&
                     light.direction_in_world.norm() > 0)
        << "ShadingOptions.directional[" << i << "].direction_in_world must be non-zero";
    CADINSPECT_CHECK(std::isfinite(light.intensity) && light.intensity >= 0)
        << "ShadingOptions.directional[" << i << "].intensity must be >= 0, got "
        << light.intensity;
  }
}

Shader::SurfaceMaterial Shader::ToSurfaceMaterial(const Material& material) {
  return {static_cast<float>(material.albedo), static_cast<float>(material.specular),
          static_cast<float>(material.shininess)};
}

Shader::Shader(const ShadingOptions& options, const Rigid3& cam_from_world)
    : ambient_(static_cast<float>(options.ambient)),
      ring_light_(static_cast<float>(options.ring_light)),
      background_(static_cast<float>(options.background)) {
  for (const DirectionalLight& light : options.directional) {
    const Eigen::Vector3d to_light_in_world = -light.direction_in_world.normalized();
    to_light_in_world_.push_back(to_light_in_world.cast<float>());
    to_light_in_cam_.push_back(cam_from_world.Rotate(to_light_in_world).cast<float>());
    intensity_.push_back(static_cast<float>(light.intensity));
  }
}

}  // namespace cadinspect
