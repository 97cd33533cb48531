#include "cadinspect/plan/view_scoring.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void ViewScoreOptions::Check() const {
  edgelets.Check();
  view_edgelets.Check();
  filter.Check();
  shape.Check();
  if (!(search_half_length_px >= 1 && search_half_length_px <= 200))
    throw InputError("<options>", "search_half_length_px", "expected 1..200 px");
  if (min_considered < 3) throw InputError("<options>", "min_considered", "expected >= 3");
  if (!(w_visibility >= 0 && w_parasite >= 0 && w_shape >= 0 &&
        std::abs(w_visibility + w_parasite + w_shape - 1.0) < 1e-6))
    throw InputError("<options>", "w_visibility/w_parasite/w_shape", "expected weights >= 0 that sum to 1");
  if (max_visibility_rays < 16) throw InputError("<options>", "max_visibility_rays", "expected >= 16");
  if (max_edgelets < min_considered) throw InputError("<options>", "max_edgelets", "expected >= min_considered");
}

void ScoreNormaliser::Add(const ViewFigures& f) {
  visibility_px = std::max(visibility_px, f.visibility_px);
  considered = std::max(considered, f.considered);
  similarity = std::max(similarity, f.similarity);
}

ViewScore ScoreNormaliser::Score(const ViewFigures& f, const ViewScoreOptions& options) const {
  auto ratio = [](double v, double max) { return max > 0 ? std::clamp(v / max, 0.0, 1.0) : 0.0; };
  ViewScore s;
  s.f_visibility = ratio(f.visibility_px, visibility_px);
  s.f_parasite = ratio(f.considered, considered);
  s.f_shape = ratio(f.similarity, similarity);
  s.f_score = options.w_visibility * s.f_visibility + options.w_parasite * s.f_parasite + options.w_shape * s.f_shape;
  return s;
}

ViewEvaluator::ViewEvaluator(const Assembly& assembly, const Raycaster& raycaster, const ViewScoreOptions& options)
    : assembly_(assembly), raycaster_(raycaster), options_(options) {
  options_.Check();
  models_ = ComputeEdgeletModels(assembly_, options_.edgelets);
}

ViewFigures ViewEvaluator::Evaluate(int element, const Camera& camera, const Rigid3& cam_from_world) const {
  CADINSPECT_CHECK(element >= 0 && element < static_cast<int>(assembly_.parts.size())) << "element " << element;
  const Part& part = assembly_.parts[static_cast<std::size_t>(element)];
  ViewFigures figures;
  // Visibility: the part-id render of the element's image box, sampled.
  const Eigen::AlignedBox3d box = part.mesh->bounding_box();
  Eigen::AlignedBox2d image_box;
  const Rigid3 cam_from_part = cam_from_world * part.world_from_part;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p = cam_from_part * box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(corner));
    Eigen::Vector2d pixel;
    if (p.z() <= 0) return figures;  // the element is (partly) behind the camera: not a view of it
    // Project without the in-image test: the box may reach outside the image.
    const double x = camera.fx() * p.x() / p.z() + camera.cx(), y = camera.fy() * p.y() / p.z() + camera.cy();
    pixel = camera.model() == CameraModel::kTelecentric ? Eigen::Vector2d(camera.fx() * p.x() + camera.cx(),
                                                                          camera.fy() * p.y() + camera.cy())
                                                        : Eigen::Vector2d(x, y);
    image_box.extend(pixel);
  }
  const double x0 = std::max(0.0, std::floor(image_box.min().x())), y0 = std::max(0.0, std::floor(image_box.min().y()));
  const double x1 = std::min<double>(camera.width(), std::ceil(image_box.max().x()));
  const double y1 = std::min<double>(camera.height(), std::ceil(image_box.max().y()));
  if (x1 > x0 && y1 > y0) {
    const double area = (x1 - x0) * (y1 - y0);
    const int stride = std::max(1, static_cast<int>(std::ceil(std::sqrt(area / options_.max_visibility_rays))));
    std::vector<Ray3> rays;
    const Rigid3 world_from_cam = cam_from_world.Inverse();
    for (double y = y0 + 0.5 * stride; y < y1; y += stride)
      for (double x = x0 + 0.5 * stride; x < x1; x += stride) {
        const Ray3 in_cam = camera.Unproject(Eigen::Vector2d(x, y));
        rays.push_back({world_from_cam * in_cam.origin, world_from_cam.Rotate(in_cam.direction)});
      }
    if (camera.model() == CameraModel::kTelecentric) {
      const double back = raycaster_.world_bounds().diagonal().norm() + 1.0 +
                          (raycaster_.world_bounds().center() - world_from_cam.translation()).norm();
      for (auto& ray : rays) ray.origin -= back * ray.direction;
    }
    const std::vector<RayHit> hits = raycaster_.Cast(rays);
    int count = 0;
    for (const RayHit& hit : hits) count += hit.part == element;
    figures.visibility_px = static_cast<double>(count) * stride * stride;
  }
  // Edgelets, as the inspection selects and filters them.
  std::vector<Edgelet> edgelets = SelectViewEdgelets(*models_[static_cast<std::size_t>(element)], *part.mesh,
                                                     part.world_from_part, camera, cam_from_world,
                                                     options_.view_edgelets);
  const std::vector<ProjectedEdgelet> all_projected =
      ProjectEdgelets(edgelets, part.world_from_part, camera, cam_from_world, options_.filter);
  std::vector<ProjectedEdgelet> projected;
  for (const auto& e : all_projected)
    if (e.in_image) projected.push_back(e);
  if (projected.empty()) return figures;
  const std::size_t stride = (projected.size() + options_.max_edgelets - 1) / options_.max_edgelets;
  if (stride > 1) {
    std::vector<ProjectedEdgelet> sampled;
    for (std::size_t i = 0; i < projected.size(); i += stride) sampled.push_back(projected[i]);
    projected.swap(sampled);
  }
  const double scale = static_cast<double>(all_projected.size() > 0 ? stride : 1);
  const std::vector<EdgeletStatus> status = FilterEdgelets(raycaster_, camera, cam_from_world, element, projected,
                                                           options_.search_half_length_px, options_.filter);
  std::vector<Eigen::Vector2d> expected, considered;
  for (std::size_t i = 0; i < projected.size(); ++i) {
    expected.push_back(projected[i].pixel);
    if (status[i] == EdgeletStatus::kConsidered) considered.push_back(projected[i].pixel);
  }
  figures.edgelets = scale * static_cast<double>(expected.size());
  figures.considered = scale * static_cast<double>(considered.size());
  figures.inspectable = figures.considered >= options_.min_considered;
  if (considered.size() >= 3) figures.similarity = CompareShapes(considered, expected, options_.shape).similarity;
  return figures;
}

}  // namespace cadinspect
