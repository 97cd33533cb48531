#include "cadinspect/inspect/assembly/assembly_inspection.h"

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include <chrono>
#include <cmath>
#include <map>

#include "cadinspect/render/renderer.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

std::string ToString(Decision decision) {
  switch (decision) {
    case Decision::kOk: return "ok";
    case Decision::kNok: return "nok";
    case Decision::kUninspectable: return "uninspectable";
  }
  return "uninspectable";
}

void AssemblyInspectionOptions::Check() const {
  edgelets.Check();
  canny.Check();
  match.Check();
  filter.Check();
  shape.Check();
  refine.Check();
  ViewEdgelets().Check();
  if (!(matched_th >= 0 && matched_th <= 1)) throw InputError("<options>", "matched_th", "expected 0..1");
  if (!(similarity_th >= 0 && similarity_th <= 1)) throw InputError("<options>", "similarity_th", "expected 0..1");
  if (min_considered < 3) throw InputError("<options>", "min_considered", "expected >= 3");
}

AssemblyInspector::AssemblyInspector(const Assembly& nominal, const AssemblyInspectionOptions& options)
    : assembly_(nominal), options_(options), raycaster_(std::make_unique<Raycaster>(nominal)) {
  options_.Check();
  models_ = ComputeEdgeletModels(assembly_, options_.edgelets);
}

std::vector<Edgelet> AssemblyInspector::ViewEdgelets(int part_index, const Camera& camera,
                                                     const Rigid3& cam_from_world) const {
  const Part& part = assembly_.parts[static_cast<std::size_t>(part_index)];
  return SelectViewEdgelets(*models_[static_cast<std::size_t>(part_index)], *part.mesh, part.world_from_part, camera,
                            cam_from_world, options_.ViewEdgelets());
}

ElementView AssemblyInspector::InspectElement(int part_index, const std::string& view_id, const ImageEdges& edges,
                                              const ImageEdges* expected, const std::vector<Edgelet>& edgelets,
                                              const Camera& camera, const Rigid3& cam_from_world) const {
  const Part& part = assembly_.parts[static_cast<std::size_t>(part_index)];
  ElementView view;
  view.view = view_id;
  const auto projected = ProjectEdgelets(edgelets, part.world_from_part, camera, cam_from_world, options_.filter);
  const auto status = FilterEdgelets(*raycaster_, camera, cam_from_world, part_index, projected,
                                     options_.match.search_half_length_px, options_.filter);
  MatchOptions expected_match = options_.match;
  expected_match.search_half_length_px = options_.expected_contrast_search_px;
  std::vector<Eigen::Vector2d> model_shape, image_shape;
  for (std::size_t i = 0; i < projected.size(); ++i) {
    if (!projected[i].in_image) continue;
    ++view.edgelets;
    std::uint8_t state = 0;
    switch (status[i]) {
      case EdgeletStatus::kHidden: ++view.hidden; break;
      case EdgeletStatus::kParasitic: ++view.parasitic; break;
      case EdgeletStatus::kConsidered: {
        if (expected != nullptr && !MatchAlongNormal(*expected, projected[i], expected_match).found) {
          ++view.low_contrast;  // the CAD rendered here shows no edge: nothing to expect
          break;
        }
        ++view.considered;
        model_shape.push_back(projected[i].pixel);
        const EdgeMatch match = MatchAlongNormal(edges, projected[i], options_.match);
        state = 1;
        if (match.found) {
          ++view.matched;
          view.weight_sum += match.weight;
          image_shape.push_back(projected[i].pixel + match.offset_px * projected[i].normal);
          state = 2;
        }
        break;
      }
      case EdgeletStatus::kOutside: break;
    }
    view.pixels.push_back(projected[i].pixel.cast<float>());
    view.states.push_back(state);
  }
  if (view.considered < options_.min_considered) {
    view.decision = Decision::kUninspectable;
    return view;
  }
  view.matched_ratio = view.weight_sum / view.considered;
  view.similarity = CompareShapes(model_shape, image_shape, options_.shape).similarity;
  view.decision = view.matched_ratio >= options_.matched_th && view.similarity >= options_.similarity_th
                      ? Decision::kOk
                      : Decision::kNok;
  return view;
}

std::vector<ElementView> AssemblyInspector::InspectView(const std::string& view_id, const cv::Mat& grey,
                                                        const Camera& camera, const Rigid3& believed,
                                                        ViewInspection* view) const {
  const auto start = std::chrono::steady_clock::now();
  const ImageEdges edges = DetectEdges(grey, options_.canny);
  std::vector<std::vector<Edgelet>> part_edgelets(assembly_.parts.size());
  tbb::parallel_for(std::size_t{0}, assembly_.parts.size(),
                    [&](std::size_t p) { part_edgelets[p] = ViewEdgelets(static_cast<int>(p), camera, believed); });
  // Edge pyramid for coarse-to-fine pose refinement.
  std::vector<ImageEdges> coarse;
  std::vector<const ImageEdges*> pyramid = {&edges};
  if (options_.refine.enabled) {
    cv::Mat level = grey;
    for (int l = 1; l < options_.refine.pyramid_levels; ++l) {
      cv::Mat smaller;
      cv::pyrDown(level, smaller);
      level = smaller;
      coarse.push_back(DetectEdges(level, options_.canny));
    }
    for (const auto& e : coarse) pyramid.push_back(&e);
  }
  const PoseRefinementResult refinement =
      RefinePoseOnEdges(pyramid, camera, believed, assembly_, *raycaster_, part_edgelets, options_.refine, options_.filter);
  // What the CAD should show: the nominal assembly rendered at the refined pose, and its
  // edges. An edgelet with no edge there (a crease between faces of one shade) cannot be
  // expected in the image either.
  std::unique_ptr<ImageEdges> expected;
  if (options_.expected_contrast) {
    RenderOptions render;
    render.depth = render.part_id = render.triangle_id = render.normal = false;
    const RenderBuffers buffers = Render(*raycaster_, camera, refinement.cam_from_world, render);
    cv::Mat grey;
    buffers.shaded.convertTo(grey, CV_8U, 255.0);
    expected = std::make_unique<ImageEdges>(DetectEdges(grey, options_.canny));
  }
  const std::vector<int> elements = assembly_.InspectedPartIndices();
  std::vector<ElementView> out(elements.size());
  tbb::parallel_for(std::size_t{0}, elements.size(), [&](std::size_t e) {
    // The edgelets chosen at the believed pose (silhouettes move by far less than their
    // spacing between the believed and the refined pose).
    out[e] = InspectElement(elements[e], view_id, edges, expected.get(), part_edgelets[static_cast<std::size_t>(elements[e])],
                            camera, refinement.cam_from_world);
  });
  if (view) {
    view->id = view_id;
    view->refinement = refinement;
    view->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

void FuseElementViews(ElementResult* element, const AssemblyInspectionOptions& options) {
  double weights = 0, considered = 0, similarity = 0;
  element->inspectable_views = 0;
  for (const ElementView& view : element->views) {
    if (view.decision == Decision::kUninspectable) continue;
    ++element->inspectable_views;
    weights += view.weight_sum;
    considered += view.considered;
    similarity += view.similarity * view.considered;
  }
  if (element->inspectable_views == 0 || considered <= 0) {
    element->decision = Decision::kUninspectable;
    element->matched_ratio = 0;
    element->similarity = 0;
    return;
  }
  element->matched_ratio = weights / considered;
  element->similarity = similarity / considered;
  element->decision = element->matched_ratio >= options.matched_th && element->similarity >= options.similarity_th
                          ? Decision::kOk
                          : Decision::kNok;
}

AssemblyInspectionResult AssemblyInspector::InspectDataset(const Dataset& dataset,
                                                           const std::function<void(int, int)>& progress) const {
  AssemblyInspectionResult result;
  result.dataset = dataset.assembly.name;
  const std::vector<int> elements = assembly_.InspectedPartIndices();
  for (int index : elements) {
    ElementResult element;
    element.name = assembly_.parts[static_cast<std::size_t>(index)].name;
    element.part = index;
    result.elements.push_back(element);
  }
  const int total = static_cast<int>(dataset.views.views.size());
  int done = 0;
  for (const View& view : dataset.views.views) {
    const cv::Mat grey = dataset.LoadImage(view);
    ViewInspection inspection;
    std::vector<ElementView> views =
        InspectView(view.id, grey, dataset.views.CameraOf(view), view.cam_from_world, &inspection);
    for (std::size_t e = 0; e < views.size(); ++e) result.elements[e].views.push_back(std::move(views[e]));
    result.views.push_back(inspection);
    if (progress) progress(++done, total);
  }
  for (ElementResult& element : result.elements) FuseElementViews(&element, options_);
  return result;
}

}  // namespace cadinspect
