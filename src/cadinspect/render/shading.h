// Shading of rendered surfaces: Lambert diffuse + Blinn-Phong specular with per-part
// Material (geometry/assembly.h), an ambient term, a ring light at the camera centre
// and directional lights, optionally with shadows. Grey values clamped to [0, 1].
//
//   I = albedo * ambient
//     + sum over lights L of intensity_L * visible_L *
//           (albedo * max(0, n.l) + specular * max(0, n.h)^shininess)
//
// with n the unit normal turned to face the camera, l the unit direction to the light,
// v the unit direction to the eye and h = normalize(l + v). The ring light is at the
// camera centre (l = v; for a telecentric camera, along the optical axis) and is never
// shadowed; lights have no distance falloff.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct DirectionalLight {
  // Direction the light travels, from the light to the scene, world frame (need not be
  // unit; must be non-zero).
  Eigen::Vector3d direction_in_world = Eigen::Vector3d(0, 0, -1);
  double intensity = 1.0;  // radiance scale, >= 0
};

struct ShadingOptions {
  double ambient = 0.08;     // ambient light, scaled by the albedo, >= 0
  double ring_light = 0.8;   // intensity of a light at the camera centre (a ring light), >= 0
  std::vector<DirectionalLight> directional;  // further lights at infinity
  double background = 0.0;   // grey value where no surface is hit, 0..1
  bool shadows = false;      // cast shadow rays towards the directional lights
  // Shadow rays start this far (mm) off the surface along its normal.
  double shadow_bias_mm = 1e-3;

  // InternalError naming the bad field.
  void Check() const;
};

// ShadingOptions prepared for one view: lights in the camera frame, in float.
class Shader {
 public:
  struct SurfaceMaterial {
    float albedo = 0.7f;
    float specular = 0.25f;
    float shininess = 40.0f;
  };
  static SurfaceMaterial ToSurfaceMaterial(const Material& material);

  Shader(const ShadingOptions& options, const Rigid3& cam_from_world);

  int directional_count() const { return static_cast<int>(to_light_in_cam_.size()); }
  // Unit direction from the scene towards directional light i, camera frame.
  const Eigen::Vector3f& to_light_in_cam(int i) const { return to_light_in_cam_[i]; }
  // The same in the world frame (for shadow rays).
  const Eigen::Vector3f& to_light_in_world(int i) const { return to_light_in_world_[i]; }
  float background() const { return background_; }

  // Grey value of a surface point. normal: unit, facing the camera; to_eye: unit;
  // light_visible: one flag per directional light (0 when shadowed), or null for all lit.
  float Shade(const SurfaceMaterial& material, const Eigen::Vector3f& normal,
              const Eigen::Vector3f& to_eye, const std::uint8_t* light_visible) const {
    const float n_dot_v = std::max(0.0f, normal.dot(to_eye));
    float value = material.albedo * ambient_;
    if (ring_light_ > 0.0f) {
      value += ring_light_ * (material.albedo * n_dot_v + Specular(material, n_dot_v));
    }
    for (std::size_t i = 0; i < to_light_in_cam_.size(); ++i) {
      if (light_visible != nullptr && !light_visible[i]) continue;
      const Eigen::Vector3f& l = to_light_in_cam_[i];
      const float n_dot_l = normal.dot(l);
      if (n_dot_l <= 0.0f) continue;
      const Eigen::Vector3f half = l + to_eye;
      const float half_norm = half.norm();
      const float n_dot_h = half_norm > 0 ? std::max(0.0f, normal.dot(half) / half_norm) : 0.0f;
      value += intensity_[i] * (material.albedo * n_dot_l + Specular(material, n_dot_h));
    }
    return std::clamp(value, 0.0f, 1.0f);
  }

 private:
  static float Specular(const SurfaceMaterial& material, float n_dot_h) {
    if (material.specular <= 0.0f || n_dot_h <= 0.0f) return 0.0f;
    return material.specular * std::pow(n_dot_h, material.shininess);
  }

  float ambient_ = 0.0f;
  float ring_light_ = 0.0f;
  float background_ = 0.0f;
  std::vector<Eigen::Vector3f> to_light_in_cam_;
  std::vector<Eigen::Vector3f> to_light_in_world_;
  std::vector<float> intensity_;
};

}  // namespace cadinspect
