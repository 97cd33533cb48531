#include "cadinspect/compare/view_edgelets.h"

#include <algorithm>
#include <cmath>

#include "cadinspect/util/error.h"

namespace cadinspect {

void ViewEdgeletOptions::Check() const {
  if (!(spacing_px >= 0 && spacing_px < 1000)) throw InputError("<options>", "edgelet_spacing_px", "expected 0..1000 px");
}

std::vector<Edgelet> SelectViewEdgelets(const EdgeletModel& model, const Mesh& mesh, const Rigid3& world_from_part,
                                        const Camera& camera, const Rigid3& cam_from_world,
                                        const ViewEdgeletOptions& options) {
  std::vector<Edgelet> all = model.static_edgelets;
  const Rigid3 part_from_cam = (cam_from_world * world_from_part).Inverse();
  if (options.silhouettes) {
    const bool orthographic = camera.model() == CameraModel::kTelecentric;
    const Eigen::Vector3d viewer = orthographic ? part_from_cam.Rotate(Eigen::Vector3d::UnitZ())
                                                : part_from_cam.translation();
    for (const Edgelet& e : SilhouetteEdgelets(model, mesh, viewer, orthographic)) all.push_back(e);
  }
  if (options.spacing_px <= 0 || all.empty()) return all;
  // Pixels per millimetre at the part's centre.
  const Eigen::Vector3d centre_in_cam = cam_from_world * (world_from_part * mesh.bounding_box().center());
  double px_per_mm = camera.fx();
  if (camera.model() == CameraModel::kPinhole) px_per_mm = camera.fx() / std::max(1.0, centre_in_cam.z());
  const double spacing_px = model.options.spacing_mm * px_per_mm;
  const int stride = std::max(1, static_cast<int>(std::floor(options.spacing_px / spacing_px)));
  if (stride == 1) return all;
  std::vector<Edgelet> thinned;
  thinned.reserve(all.size() / static_cast<std::size_t>(stride) + 1);
  for (std::size_t i = 0; i < all.size(); i += static_cast<std::size_t>(stride)) thinned.push_back(all[i]);
  return thinned;
}

}  // namespace cadinspect
