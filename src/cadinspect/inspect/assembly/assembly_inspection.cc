#include "cadinspect/inspect/assembly/assembly_inspection.h"

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "cadinspect/render/renderer.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

std::string ToString(DecisionRule rule) { return rule == DecisionRule::kPaper ? "paper" : "acontrario"; }

DecisionRule DecisionRuleFromString(const std::string& text, const std::string& key) {
  if (text == "paper") return DecisionRule::kPaper;
  if (text == "acontrario") return DecisionRule::kAContrario;
  throw InputError("<options>", key, "expected paper or acontrario, got \"" + text + "\"");
}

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
  evidence.Check();
  element_pose.Check();
  if (!(log10_nfa <= 0 && log10_nfa > -100)) throw InputError("<options>", "log10_nfa", "expected -100 < log10 NFA <= 0");
  if (!(min_support_share > 0 && min_support_share < 1))
    throw InputError("<options>", "min_support_share", "expected 0 < share < 1");
  if (!(min_absence_share > 0 && min_absence_share < 1))
    throw InputError("<options>", "min_absence_share", "expected 0 < share < 1");
  if (!(search_below_share >= 0 && search_below_share <= 1))
    throw InputError("<options>", "search_below_share", "expected 0..1");
  if (!(tolerance_mm > 0)) throw InputError("<options>", "tolerance_mm", "expected > 0 mm");
  if (!(tolerance_deg > 0 && tolerance_deg <= 180)) throw InputError("<options>", "tolerance_deg", "expected (0, 180] degrees");
  if (!(symmetric_tolerance_mm >= 0)) throw InputError("<options>", "symmetric_tolerance_mm", "expected >= 0 mm");
  if (!(min_misplaced_share > 0 && min_misplaced_share < 1))
    throw InputError("<options>", "min_misplaced_share", "expected 0 < share < 1");
  if (!(min_share_gain >= -1 && min_share_gain <= 1)) throw InputError("<options>", "min_share_gain", "expected -1..1");
  if (!(max_residual_ratio > 0 && max_residual_ratio <= 1))
    throw InputError("<options>", "max_residual_ratio", "expected 0 < ratio <= 1");
  if (!(shape_cell_ratio > 0 && shape_cell_ratio <= 1))
    throw InputError("<options>", "shape_cell_ratio", "expected 0 < ratio <= 1");
  if (!(shape_max_fraction > 0 && shape_max_fraction <= 2))
    throw InputError("<options>", "shape_max_fraction", "expected 0 < fraction <= 2");
  if (!(shape_min_effect > 0 && shape_min_effect <= 1)) throw InputError("<options>", "shape_min_effect", "expected 0..1");
  if (!(shape_min_fraction >= 0 && shape_min_fraction < 1))
    throw InputError("<options>", "shape_min_fraction", "expected 0 <= fraction < 1");
  if (!(shape_min_tested_ratio > 0 && shape_min_tested_ratio <= 1))
    throw InputError("<options>", "shape_min_tested_ratio", "expected 0 < ratio <= 1");
  if (shape_candidates < 1 || shape_candidates > 50) throw InputError("<options>", "shape_candidates", "expected 1..50");
  if (!(max_share_loss >= 0 && max_share_loss <= 1)) throw InputError("<options>", "max_share_loss", "expected 0..1");
  if (!(min_residual_gain_px >= 0)) throw InputError("<options>", "min_residual_gain_px", "expected >= 0 px");
  if (!(min_contrast_effect >= 0 && min_contrast_effect <= 1))
    throw InputError("<options>", "min_contrast_effect", "expected 0..1");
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

ElementView AssemblyInspector::InspectElementAContrario(int part_index, const std::string& view_id,
                                                        const GradientEvidence& evidence,
                                                        const std::vector<std::vector<Edgelet>>& part_edgelets,
                                                        const std::vector<HiddenEdgelet>& hidden, const Camera& camera,
                                                        const Rigid3& cam_from_world,
                                                        const ContextSampler& context) const {
  const Part& part = assembly_.parts[static_cast<std::size_t>(part_index)];
  const EvidenceOptions& eo = options_.evidence;
  ElementView view;
  view.view = view_id;
  const auto projected = ProjectEdgelets(part_edgelets[static_cast<std::size_t>(part_index)], part.world_from_part,
                                         camera, cam_from_world, options_.filter);
  const auto status = FilterEdgelets(*raycaster_, camera, cam_from_world, part_index, projected, eo.search_px,
                                     options_.filter, &context);
  std::vector<std::uint8_t> use(projected.size()), supported;
  for (std::size_t i = 0; i < projected.size(); ++i) use[i] = status[i] == EdgeletStatus::kConsidered;
  const std::vector<EdgeletSupport> each = SupportOfEdgelets(evidence, projected, use, eo);
  view.support = PoolSupport(each, use, eo);
  supported.resize(each.size());
  for (std::size_t i = 0; i < each.size(); ++i) supported[i] = each[i].supported;
  view.octants = PoolByOctant(part_edgelets[static_cast<std::size_t>(part_index)], use, each,
                              part.mesh->bounding_box().center().cast<float>(), eo);
  for (std::size_t i = 0; i < projected.size(); ++i) {
    if (!projected[i].in_image) continue;
    ++view.edgelets;
    view.hidden += status[i] == EdgeletStatus::kHidden;
    view.parasitic += status[i] == EdgeletStatus::kParasitic;
    view.pixels.push_back(projected[i].pixel.cast<float>());
    view.states.push_back(use[i] ? (supported[i] ? 2 : 1) : 0);
  }
  view.considered = view.support.tested;
  view.matched = view.support.supported;
  view.weight_sum = view.matched;
  const double units = UnitsPerEdgelet(options_.edgelet_spacing_px, eo);
  const double tests = std::max<std::size_t>(1, assembly_.InspectedPartIndices().size());
  view.log10_nfa = Log10Nfa(view.support.tested, view.support.supported, view.support.chance, units, tests);
  if (view.support.tested > 0) view.matched_ratio = static_cast<double>(view.support.supported) / view.support.tested;

  // Evidence of absence: edgelets of the other parts that this element hides at its
  // nominal placement, whose search lines lie wholly on the element, and that nothing
  // else would hide without it.
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  std::vector<ProjectedEdgelet> hidden_by_element;
  {
    // `hidden`: the other parts' edgelets whose first hit in the whole scene is this element.
    if (!hidden.empty()) {
      std::vector<Ray3> rays;
      for (const HiddenEdgelet& h : hidden) rays.push_back(h.ray);
      RayQuery without;
      without.hidden_parts = {part_index};
      const std::vector<RayHit> others = raycaster_->Cast(rays, without);
      // Search lines (a little longer than the support's) must see only the element.
      std::vector<Ray3> line_rays;
      std::vector<std::size_t> line_start;
      std::vector<Eigen::Vector2i> pixels;
      std::vector<std::size_t> visible;
      for (std::size_t k = 0; k < hidden.size(); ++k) {
        if (others[k].hit() && others[k].distance < hidden[k].limit) continue;  // hidden by something else too
        visible.push_back(k);
        line_start.push_back(line_rays.size());
        SearchLinePixels(hidden[k].edgelet, eo.search_px + 2.0, camera.width(), camera.height(), &pixels);
        for (const auto& px : pixels) line_rays.push_back(PixelRay(camera, world_from_cam, *raycaster_, px));
      }
      line_start.push_back(line_rays.size());
      const std::vector<RayHit> line_hits = raycaster_->Cast(line_rays);
      for (std::size_t j = 0; j < visible.size(); ++j) {
        bool covered = line_start[j + 1] > line_start[j];
        for (std::size_t r = line_start[j]; r < line_start[j + 1] && covered; ++r)
          covered = line_hits[r].hit() && line_hits[r].part == part_index;
        if (covered) hidden_by_element.push_back(hidden[visible[j]].edgelet);
      }
    }
  }
  view.absence = CountSupport(evidence, hidden_by_element, std::vector<std::uint8_t>(hidden_by_element.size(), 1), eo);
  view.absence_log10_nfa =
      view.absence.tested > 0 ? Log10Nfa(view.absence.tested, view.absence.supported, view.absence.chance, units, tests) : 0;
  view.decision = view.support.tested < options_.min_considered ? Decision::kUninspectable
                  : view.log10_nfa < options_.log10_nfa          ? Decision::kOk
                                                                 : Decision::kNok;
  return view;
}

std::vector<ElementView> AssemblyInspector::InspectView(const std::string& view_id, const cv::Mat& grey,
                                                        const Camera& camera, const Rigid3& believed,
                                                        ViewInspection* view, ViewState* state) const {
  const auto start = std::chrono::steady_clock::now();
  const bool paper = options_.decision == DecisionRule::kPaper;
  // The paper's rule matches Canny edges; the a contrario rule (and its pose refinement)
  // uses the contrast-invariant edges.
  std::shared_ptr<const GradientEvidence> evidence;
  ImageEdges edges;
  if (paper) {
    edges = DetectEdges(grey, options_.canny);
  } else {
    evidence = std::make_shared<const GradientEvidence>(ComputeGradientEvidence(grey, options_.evidence));
    edges = evidence->AsImageEdges();
  }
  std::vector<std::vector<Edgelet>> part_edgelets(assembly_.parts.size());
  tbb::parallel_for(std::size_t{0}, assembly_.parts.size(),
                    [&](std::size_t p) { part_edgelets[p] = ViewEdgelets(static_cast<int>(p), camera, believed); });
  // Edge pyramid for coarse-to-fine pose refinement.
  std::vector<ImageEdges> coarse;
  std::vector<const ImageEdges*> pyramid = {&edges};
  if (options_.refine.enabled) {
    const std::vector<cv::Mat> levels = HalvingPyramid(grey, options_.refine.pyramid_levels);
    for (std::size_t l = 1; l < levels.size(); ++l)
      coarse.push_back(paper ? DetectEdges(levels[l], options_.canny)
                             : ComputeGradientEvidence(levels[l], options_.evidence).AsImageEdges());
    for (const auto& e : coarse) pyramid.push_back(&e);
  }
  const PoseRefinementResult refinement =
      RefinePoseOnEdges(pyramid, camera, believed, assembly_, *raycaster_, part_edgelets, options_.refine, options_.filter);
  // What the CAD should show: the nominal assembly rendered at the refined pose, and its
  // edges. An edgelet with no edge there (a crease between faces of one shade) cannot be
  // expected in the image either.
  std::unique_ptr<ImageEdges> expected;
  if (paper && options_.expected_contrast) {
    RenderOptions render;
    render.depth = render.part_id = render.triangle_id = render.normal = false;
    const RenderBuffers buffers = Render(*raycaster_, camera, refinement.cam_from_world, render);
    cv::Mat grey;
    buffers.shaded.convertTo(grey, CV_8U, 255.0);
    expected = std::make_unique<ImageEdges>(DetectEdges(grey, options_.canny));
  }
  const std::vector<int> elements = assembly_.InspectedPartIndices();
  // Evidence of absence, once for the view: every part's edgelets cast into the whole
  // scene; those whose first hit is another part are hidden by that part.
  std::vector<std::vector<HiddenEdgelet>> hidden_by(assembly_.parts.size());
  if (!paper) {
    const Rigid3 world_from_cam = refinement.cam_from_world.Inverse();
    std::vector<HiddenEdgelet> all;
    std::vector<int> owner;
    std::vector<Ray3> rays;
    for (std::size_t q = 0; q < assembly_.parts.size(); ++q) {
      const Part& part = assembly_.parts[q];
      for (const ProjectedEdgelet& e :
           ProjectEdgelets(part_edgelets[q], part.world_from_part, camera, refinement.cam_from_world, options_.filter)) {
        if (!e.in_image) continue;
        double distance = 0;
        const Ray3 ray = RayToPoint(camera, world_from_cam, *raycaster_, e.point_in_world, &distance);
        all.push_back({e, ray, static_cast<float>(VisibilityLimit(distance, options_.filter))});
        owner.push_back(static_cast<int>(q));
        rays.push_back(ray);
      }
    }
    const std::vector<RayHit> hits = raycaster_->Cast(rays);
    for (std::size_t k = 0; k < all.size(); ++k)
      if (hits[k].hit() && hits[k].part != owner[k] && hits[k].distance < all[k].limit)
        hidden_by[static_cast<std::size_t>(hits[k].part)].push_back(all[k]);
  }
  std::vector<std::shared_ptr<const ContextSampler>> contexts(assembly_.parts.size());
  if (!paper)
    for (int index : elements)
      contexts[static_cast<std::size_t>(index)] =
          std::make_shared<const ContextSampler>(*raycaster_, camera, refinement.cam_from_world, index);
  std::vector<ElementView> out(elements.size());
  tbb::parallel_for(std::size_t{0}, elements.size(), [&](std::size_t e) {
    // The edgelets chosen at the believed pose (silhouettes move by far less than their
    // spacing between the believed and the refined pose).
    const int index = elements[e];
    out[e] = paper ? InspectElement(index, view_id, edges, expected.get(), part_edgelets[static_cast<std::size_t>(index)],
                                    camera, refinement.cam_from_world)
                   : InspectElementAContrario(index, view_id, *evidence, part_edgelets, hidden_by[static_cast<std::size_t>(index)],
                                              camera, refinement.cam_from_world, *contexts[static_cast<std::size_t>(index)]);
  });
  if (view) {
    view->id = view_id;
    view->refinement = refinement;
    view->noise = evidence ? evidence->median_noise : 0.0;
    view->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  if (state) {
    state->id = view_id;
    state->camera = camera;
    state->cam_from_world = refinement.cam_from_world;
    state->evidence = evidence;
    state->contexts = std::move(contexts);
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

namespace {

// The spread of the grey levels in 5 x 5 windows around `pixels`: the 5th to 95th
// percentile, times the share of pixels not clipped (at 0-2 or 253-255). 0 for too few.
double RegionSpread(const cv::Mat& grey, const std::vector<Eigen::Vector2f>& pixels) {
  std::vector<std::uint8_t> values;
  for (const Eigen::Vector2f& p : pixels) {
    const int u0 = static_cast<int>(std::lround(p.x())), v0 = static_cast<int>(std::lround(p.y()));
    for (int v = v0 - 2; v <= v0 + 2; ++v)
      for (int u = u0 - 2; u <= u0 + 2; ++u)
        if (u >= 0 && v >= 0 && u < grey.cols && v < grey.rows) values.push_back(grey.at<std::uint8_t>(v, u));
  }
  if (values.size() < 25) return 0;
  const auto at = [&](double q) {
    auto nth = values.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1));
    std::nth_element(values.begin(), nth, values.end());
    return static_cast<double>(*nth);
  };
  const double clipped = static_cast<double>(std::count_if(values.begin(), values.end(),
                                                           [](std::uint8_t g) { return g <= 2 || g >= 253; })) /
                         static_cast<double>(values.size());
  return (at(0.95) - at(0.05)) * (1.0 - clipped);
}

}  // namespace

void ChooseExposures(const std::vector<ViewInput>& inputs, AssemblyInspectionResult* result) {
  std::map<std::string, std::vector<std::size_t>> groups;
  for (std::size_t v = 0; v < inputs.size(); ++v) {
    const std::string base = BracketBase(inputs[v].id);
    if (!base.empty()) groups[base].push_back(v);
  }
  for (const auto& [base, members] : groups) {
    if (members.size() < 2) continue;
    for (ElementResult& element : result->elements) {
      std::size_t best = members.front();
      double best_spread = -1;
      for (std::size_t v : members) {
        ElementView& view = element.views[v];
        view.exposure_spread = RegionSpread(inputs[v].grey, view.pixels);
        if (view.exposure_spread > best_spread) best_spread = view.exposure_spread, best = v;
      }
      for (std::size_t v : members) {
        if (v == best) continue;
        ElementView& view = element.views[v];
        view.other_exposure_chosen = true;
        view.decision = Decision::kUninspectable;
        view.support = {};
        view.absence = {};
        view.octants = {};
        view.log10_nfa = view.absence_log10_nfa = 0;
      }
    }
  }
}

AssemblyInspectionResult AssemblyInspector::InspectImages(const std::string& dataset_name,
                                                          const std::vector<ViewInput>& inputs,
                                                          const std::function<void(int, int)>& progress) const {
  AssemblyInspectionResult result;
  result.dataset = dataset_name;
  for (int index : assembly_.InspectedPartIndices()) {
    ElementResult element;
    element.name = assembly_.parts[static_cast<std::size_t>(index)].name;
    element.part = index;
    result.elements.push_back(element);
  }
  std::vector<ViewState> states(inputs.size());
  int done = 0;
  for (std::size_t v = 0; v < inputs.size(); ++v) {
    const ViewInput& input = inputs[v];
    ViewInspection inspection;
    std::vector<ElementView> views =
        InspectView(input.id, input.grey, input.camera, input.believed_cam_from_world, &inspection, &states[v]);
    for (std::size_t e = 0; e < views.size(); ++e) result.elements[e].views.push_back(std::move(views[e]));
    result.views.push_back(inspection);
    if (progress) progress(++done, static_cast<int>(inputs.size()));
  }
  if (options_.choose_exposure) ChooseExposures(inputs, &result);
  DecideElements(&result, states);
  return result;
}

AssemblyInspectionResult AssemblyInspector::InspectDataset(const Dataset& dataset,
                                                           const std::function<void(int, int)>& progress) const {
  std::vector<ViewInput> inputs;
  for (const View& view : dataset.views.views)
    inputs.push_back({view.id, dataset.LoadImage(view), dataset.views.CameraOf(view), view.cam_from_world});
  return InspectImages(dataset.assembly.name, inputs, progress);
}

void AssemblyInspector::DecideElements(AssemblyInspectionResult* result, const std::vector<ViewState>& states) const {
  if (options_.decision == DecisionRule::kPaper) {
    for (ElementResult& element : result->elements) FuseElementViews(&element, options_);
    return;
  }
  tbb::parallel_for(std::size_t{0}, result->elements.size(),
                    [&](std::size_t e) { DecideAContrario(&result->elements[e], states); });
}

namespace {

std::string Fixed(double value, int digits = 1) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

std::string Percent(double share) { return Fixed(100 * share, 0) + " %"; }

}  // namespace

void AssemblyInspector::DecideAContrario(ElementResult* element, const std::vector<ViewState>& states) const {
  const Part& part = assembly_.parts[static_cast<std::size_t>(element->part)];
  const EvidenceOptions& eo = options_.evidence;
  const double units = UnitsPerEdgelet(options_.edgelet_spacing_px, eo);
  const double tests =
      static_cast<double>(std::max<std::size_t>(1, assembly_.InspectedPartIndices().size())) * std::max<std::size_t>(1, states.size());
  element->tolerance_mm = part.tolerance_mm > 0 ? part.tolerance_mm : options_.tolerance_mm;
  element->tolerance_deg = part.tolerance_deg > 0 ? part.tolerance_deg : options_.tolerance_deg;
  // Pool the views: counts add, the chance level is the tested-weighted mean.
  SupportCount support, absence;
  double chance = 0, absence_chance = 0;
  std::vector<ElementPoseView> pose_views;
  std::vector<std::unique_ptr<ContextSampler>> contexts;
  element->inspectable_views = 0;
  for (std::size_t v = 0; v < element->views.size(); ++v) {
    const ElementView& view = element->views[v];
    if (view.absence.tested > 0) {
      absence.tested += view.absence.tested;
      absence.supported += view.absence.supported;
      absence_chance += view.absence.chance * view.absence.tested;
    }
    if (view.decision == Decision::kUninspectable) continue;
    ++element->inspectable_views;
    support.tested += view.support.tested;
    support.supported += view.support.supported;
    chance += view.support.chance * view.support.tested;
    const ViewState& state = states[v];
    // The element's context in this view, kept from the view's inspection (or cast here
    // once for all the placements tried below).
    const ContextSampler* context = static_cast<std::size_t>(element->part) < state.contexts.size()
                                        ? state.contexts[static_cast<std::size_t>(element->part)].get()
                                        : nullptr;
    if (!context) {
      contexts.push_back(std::make_unique<ContextSampler>(*raycaster_, state.camera, state.cam_from_world, element->part));
      context = contexts.back().get();
    }
    pose_views.push_back({&state.camera, state.cam_from_world, state.evidence.get(), context});
  }
  support.chance = support.tested > 0 ? chance / support.tested : 1.0;
  absence.chance = absence.tested > 0 ? absence_chance / absence.tested : 1.0;
  element->support = support;
  element->absence = absence;
  element->log10_nfa = Log10Nfa(support.tested, support.supported, support.chance, units, tests);
  element->absence_log10_nfa =
      absence.tested > 0 ? Log10Nfa(absence.tested, absence.supported, absence.chance, units, tests) : 0.0;
  element->matched_ratio = support.tested > 0 ? static_cast<double>(support.supported) / support.tested : 0;

  ElementPoseContext context;
  context.raycaster = raycaster_.get();
  context.part = element->part;
  context.model = models_[static_cast<std::size_t>(element->part)].get();
  context.mesh = part.mesh.get();
  context.nominal_world_from_part = part.world_from_part;
  context.view_edgelets = options_.ViewEdgelets();
  context.filter = options_.filter;
  context.evidence = eo;
  context.tests = tests;
  // The views' own counts at the nominal placement are the fits' nominal support.
  PlacementSupport nominal_support;
  nominal_support.tested = support.tested;
  nominal_support.supported = support.supported;
  nominal_support.chance = support.chance;
  nominal_support.log10_nfa = element->log10_nfa;
  context.nominal_support = &nominal_support;
  auto within = [&](const ElementPoseResult& pose) {
    // The box centre's move is what it is; a turn that maps the element's edges onto
    // themselves (a symmetry) is no turn.
    return pose.offset_mm <= element->tolerance_mm &&
           (pose.offset_deg <= element->tolerance_deg || pose.symmetric_offset_mm <= options_.symmetric_tolerance_mm);
  };
  auto share = [](const PlacementSupport& s) { return ShareBeyondChance(s.tested, s.supported, s.chance); };
  auto offset_text = [](const ElementPoseResult& pose) {
    return Fixed(pose.offset_mm) + " mm, " + Fixed(pose.offset_deg) + " deg (+- " + Fixed(pose.sigma_mm) + " mm, " +
           Fixed(pose.sigma_deg) + " deg)";
  };
  auto decide = [&](Decision decision, const std::string& reason, const std::string& explanation) {
    element->decision = decision;
    element->reason = reason;
    element->explanation = explanation;
  };

  const bool absent = element->absence_log10_nfa < options_.log10_nfa &&
                     ShareBeyondChance(absence) >= options_.min_absence_share;
  const std::string absence_text = "context edges it should hide are seen (" + std::to_string(absence.supported) +
                                   " of " + std::to_string(absence.tested) + ", " +
                                   Percent(ShareBeyondChance(absence)) + " beyond chance, log10 NFA " +
                                   Fixed(element->absence_log10_nfa) + ")";
  if (pose_views.empty()) {
    element->support_share = 0;
    if (absent)
      decide(Decision::kNok, "missing", absence_text);
    else
      decide(Decision::kUninspectable,
             "too little of its outline is visible in any view (" + std::to_string(options_.min_considered) +
                 " edgelets needed in a view) and no context edge it hides can be checked",
             "");
    return;
  }
  // The local fit from the nominal placement; the judged placement is the better of the
  // two when the fit stays within tolerance.
  ElementPoseOptions local = options_.element_pose;
  local.global_search = false;
  local.wide_iterations = 0;  // near the nominal placement: the narrow search only
  local.bound_mm = element->tolerance_mm;  // the best placement within tolerance
  local.bound_deg = element->tolerance_deg;
  const ElementPoseResult pose = MeasureElementPose(context, pose_views, local);
  element->local_pose = pose;
  element->pose = pose;
  // A fit chooses the best of many placements: its false alarms count each placement
  // it could tell apart within the bounds (a pixel's worth of motion at the element).
  const double mm_per_px = FinestMmPerPixel(pose_views, part.world_from_part * part.mesh->bounding_box().center());
  const double radius = 0.5 * part.mesh->bounding_box().diagonal().norm();
  const double cells_t = 1 + 2 * element->tolerance_mm / mm_per_px;
  const double cells_r = 1 + 2 * element->tolerance_deg * std::numbers::pi / 180 * radius / mm_per_px;
  const double log10_placements = 3 * std::log10(cells_t) + 3 * std::log10(cells_r);
  PlacementSupport judged = pose.nominal;
  Rigid3 judged_world_from_part = part.world_from_part;
  bool judged_fitted = false;  // the judged placement is the local fit's
  if (pose.measured && pose.best.log10_nfa + log10_placements < judged.log10_nfa) {
    judged = pose.best;
    judged.log10_nfa += log10_placements;
    judged_world_from_part = pose.world_from_part;
    judged_fitted = true;
  }
  element->support_share = share(judged);
  const bool significant = judged.log10_nfa < options_.log10_nfa;
  const std::string figures = Percent(element->support_share) + " of the outline supported beyond chance (" +
                              std::to_string(judged.supported) + " of " + std::to_string(judged.tested) +
                              " edgelets, chance " + Percent(judged.chance) + ", log10 NFA " +
                              Fixed(judged.log10_nfa) + ")";
  // The best placement within tolerance lies on the tolerance's edge: fit without bounds
  // from there. A fit that settles beyond tolerance (by more than twice its uncertainty)
  // and is supported clearly better than the best placement within tolerance measures a
  // small misplacement (a few millimetres, a few degrees).
  // Not a bound worth measuring beyond: a move or turn the views cannot measure (its
  // two-sigma uncertainty as large as the tolerance: along the line of sight of a single
  // view); the fit without bounds could not tell it from tolerance either.
  const bool on_bound =
      pose.measured &&
      ((pose.offset_mm >= 0.95 * element->tolerance_mm && 2 * pose.sigma_mm < element->tolerance_mm) ||
       (pose.offset_deg >= 0.95 * element->tolerance_deg && 2 * pose.sigma_deg < element->tolerance_deg));
  // The measured offset reported is the fit without bounds from the nominal placement
  // (the bounded one only judges); the bounded one when they agree.
  ElementPoseResult unbounded = pose;
  if (on_bound && options_.element_pose.enabled) {
    ElementPoseOptions free = local;
    free.bound_mm = free.bound_deg = 0;
    unbounded = MeasureElementPose(context, pose_views, free);
    if (unbounded.measured) element->pose = unbounded;
  }
  if (on_bound && significant && options_.element_pose.enabled) {
    const bool beyond_mm = unbounded.offset_mm - element->tolerance_mm > 2 * unbounded.sigma_mm;
    const bool beyond_deg = unbounded.offset_deg - element->tolerance_deg > 2 * unbounded.sigma_deg;
    // Two ways the fit beyond tolerance wins: its outline is supported clearly more; or
    // it is supported about as well (`max_share_loss`) and lies on the edges where the best fit within tolerance
    // misses them (a systematic misfit of the whole outline: its median residual at
    // least `max_residual_ratio` times and `min_residual_gain_px` larger). A move of a
    // millimetre beyond tolerance keeps most edgelets within the support distance, so
    // only the residuals tell it.
    const double gain = share(unbounded.best) - share(judged);
    const bool better_supported = gain >= options_.min_share_gain;
    const bool tighter = gain >= -options_.max_share_loss && unbounded.median_residual_px <= options_.max_residual_ratio * pose.median_residual_px &&
                         pose.median_residual_px - unbounded.median_residual_px >= options_.min_residual_gain_px;
    if (unbounded.measured && !within(unbounded) && (beyond_mm || beyond_deg) && (better_supported || tighter) &&
        share(unbounded.best) >= options_.min_misplaced_share) {
      element->pose = unbounded;
      element->support_share = share(unbounded.best);
      decide(Decision::kNok, "misplaced",
             "its outline fits best " + offset_text(unbounded) + " from the nominal pose, " +
                 Percent(share(unbounded.best)) + " supported there (median residual " +
                 Fixed(unbounded.median_residual_px, 2) + " px) against " + Percent(share(judged)) + " (" +
                 Fixed(pose.median_residual_px, 2) + " px) at the best pose within tolerance (" +
                 Fixed(element->tolerance_mm) + " mm, " + Fixed(element->tolerance_deg) + " deg)");
      return;
    }
  }
  // Is the outline explained better elsewhere? The bounded search runs unless the
  // element is already well supported where it should be.
  if (options_.element_pose.enabled && options_.element_pose.global_search &&
      element->support_share < options_.search_below_share) {
    const ElementPoseResult global = MeasureElementPose(context, pose_views, options_.element_pose);
    element->global_pose = global;
    if (global.measured && !within(global) && share(global.best) >= options_.min_misplaced_share) {
      // Only the edgelets that tell the two placements apart can decide between them: the
      // found placement's own ones must be supported beyond what the judged placement's
      // own ones are (their rate, or chance).
      const PlacementContrast contrast = ContrastPlacements(context, pose_views, global.world_from_part,
                                                            judged_world_from_part, eo.search_px + 1.0);
      const SupportCount& found = contrast.a_only;
      const SupportCount& here = contrast.b_only;
      const double here_rate = (here.supported + 1.0) / (here.tested + 2.0);
      const double gain = Log10Nfa(found.tested, found.supported, std::max(found.chance, here_rate), units, tests) +
                          std::log10(std::max(1, global.starts)) + log10_placements;
      element->contrast = contrast;
      element->contrast_log10_nfa = gain;
      // Two ways the found placement wins: its own edgelets are supported beyond the
      // judged one's, by a margin (an effect, not only a significance); or the judged
      // placement's own edgelets are at chance level while the found one's are not worse.
      const double found_rate = static_cast<double>(found.supported) / std::max(1, found.tested);
      const double here_rate_raw = static_cast<double>(here.supported) / std::max(1, here.tested);
      const double effect = (found_rate - here_rate_raw) / (1 - std::min(0.99, found.chance));
      const double here_nfa = Log10Nfa(here.tested, here.supported, here.chance, units, tests);
      const bool beyond = found.tested >= options_.min_considered && gain < options_.log10_nfa &&
                          effect >= options_.min_contrast_effect;
      const bool here_unseen = here.tested >= options_.min_considered && here_nfa >= options_.log10_nfa &&
                               found_rate >= here_rate_raw;
      if ((beyond || here_unseen) && share(global.best) - share(judged) >= options_.min_share_gain) {
        element->pose = global;
        element->support_share = share(global.best);
        decide(Decision::kNok, "misplaced",
               "its outline is found " + offset_text(global) + " from the nominal pose: " +
                   Percent(share(global.best)) + " supported there against " + Percent(share(judged)) +
                   " at the nominal pose; the edgelets that differ are supported " +
                   Percent(static_cast<double>(found.supported) / std::max(1, found.tested)) + " there against " +
                   Percent(static_cast<double>(here.supported) / std::max(1, here.tested)) + " (log10 NFA " +
                   Fixed(gain) + ")");
        return;
      }
    }
  }
  if (absent) {
    if (significant && element->support_share >= options_.min_support_share)
      decide(Decision::kNok, "wrong_shape", absence_text + ", although " + figures);
    else
      decide(Decision::kNok, "missing", absence_text + "; " + figures);
    return;
  }
  if (significant && element->support_share >= options_.min_support_share && options_.shape_test &&
      options_.element_pose.enabled) {
    // The octants from the tests that gave the judged support: the local fit's scoring at
    // its placement, the views' own at the nominal one.
    std::array<SupportCount, 8> octants = pose.best_octants;
    if (!judged_fitted) {
      std::vector<std::array<SupportCount, 8>> view_octants;
      for (const ElementView& view : element->views)
        if (view.decision != Decision::kUninspectable) view_octants.push_back(view.octants);
      octants = PoolOctantsOverViews(view_octants);
    }
    // The shape: one half of the element's box (along one of its axes) whose outline is
    // supported much less than the whole and is found beside on its own, moved along
    // that axis beyond tolerance, while the other half is in place: the part is shorter
    // or longer than the CAD's (a shorter leg, a lower flange, a shorter shaft). Where a
    // half is only unseen (no contrast there), nothing is found beside.
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side) {
        const SupportCount half = SupportOfHalf(octants, axis, side);
        if (half.tested < std::max<double>(options_.min_considered, options_.shape_min_fraction * judged.tested)) continue;
        if (ShareBeyondChance(half) >= options_.shape_cell_ratio * element->support_share) continue;
        const HalfShift moved = BestHalfShift(context, pose_views, judged_world_from_part, axis, side,
                                              element->tolerance_mm, options_.shape_max_fraction,
                                              options_.shape_candidates);
        // The moved half must be seen about as much as in place (a shift that hides most of
        // it leaves a few well-supported edgelets, no evidence of a shape).
        if (moved.candidates == 0 || moved.there.tested < options_.min_considered ||
            moved.there.tested < options_.shape_min_tested_ratio * moved.here.tested)
          continue;
        const double here_rate = (moved.here.supported + 1.0) / (moved.here.tested + 2.0);
        const double nfa = Log10Nfa(moved.there.tested, moved.there.supported, std::max(moved.there.chance, here_rate),
                                    units, tests * moved.candidates * 6);
        const double there_share = ShareBeyondChance(moved.there), here_share = ShareBeyondChance(moved.here);
        // The most telling half is reported, whether or not it decides.
        if (!element->shape.measured() || there_share - here_share > ShareBeyondChance(element->shape.there) -
                                                                        ShareBeyondChance(element->shape.here)) {
          element->shape = moved;
          element->shape_log10_nfa = nfa;
        }
        if (nfa < options_.log10_nfa && there_share >= options_.min_support_share &&
            there_share - here_share >= options_.shape_min_effect) {
          const char* names[3] = {"x", "y", "z"};
          decide(Decision::kNok, "wrong_shape",
                 "the outline of its " + std::string(side ? "+" : "-") + names[axis] + " half is supported " +
                     Percent(here_share) + " beyond chance where the CAD has it and " + Percent(there_share) + " " +
                     Fixed(std::abs(moved.shift_mm)) + " mm " + (moved.shift_mm > 0 ? "farther along" : "back along") +
                     " the part's " + names[axis] + " axis (log10 NFA " + Fixed(nfa) + "), while the whole is " + figures);
          return;
        }
      }
  }
  if (significant && element->support_share >= options_.min_support_share) {
    decide(Decision::kOk, "", figures + (element->pose.measured ? "; measured offset " + offset_text(element->pose) : ""));
    return;
  }
  if (significant) {
    decide(Decision::kUninspectable,
           "its outline is supported beyond chance but too little (" + Percent(element->support_share) +
               ") to vouch for it, and nothing shows it absent or elsewhere",
           figures);
    return;
  }
  // At chance level: would a conform element have shown? If an outline supported at the
  // minimum share would have been significant, its absence is evidence enough.
  if (ConformLog10Nfa(judged.tested, judged.chance, units, tests, options_) < options_.log10_nfa) {
    decide(Decision::kNok, "missing", "its outline is at chance level: " + figures);
    return;
  }
  decide(Decision::kUninspectable,
         "its outline is at chance level and too short in the views to tell presence from absence", figures);
}

double ConformLog10Nfa(double tested, double chance, double units_per_edgelet, double tests,
                       const AssemblyInspectionOptions& options) {
  const double expected = tested * (chance + options.min_support_share * (1 - chance));
  return Log10Nfa(tested, expected, chance, units_per_edgelet, tests);
}

NominalReading ReadNominalEvidence(const std::vector<ElementView>& views, int inspected_parts,
                                   const AssemblyInspectionOptions& options) {
  NominalReading reading;
  std::vector<SupportCount> supports, absences;
  for (const ElementView& view : views) {
    absences.push_back(view.absence);
    if (view.decision == Decision::kUninspectable) continue;
    ++reading.views;
    supports.push_back(view.support);
  }
  const SupportCount support = PoolCounts(supports), absence = PoolCounts(absences);
  const double units = UnitsPerEdgelet(options.edgelet_spacing_px, options.evidence);
  const double tests = static_cast<double>(std::max(1, inspected_parts)) *
                       static_cast<double>(std::max<std::size_t>(1, views.size()));
  reading.support_share = ShareBeyondChance(support);
  const bool absent = absence.tested > 0 &&
                      Log10Nfa(absence.tested, absence.supported, absence.chance, units, tests) < options.log10_nfa &&
                      ShareBeyondChance(absence) >= options.min_absence_share;
  const bool significant =
      support.tested > 0 && Log10Nfa(support.tested, support.supported, support.chance, units, tests) < options.log10_nfa;
  const bool unseen = support.tested > 0 && !significant &&
                      ConformLog10Nfa(support.tested, support.chance, units, tests, options) < options.log10_nfa;
  if (absent) {
    reading.decision = Decision::kNok;
    reading.reason = "missing";
  } else if (unseen) {
    reading.decision = Decision::kNok;
    reading.reason = "not at its place";
  } else if (significant && reading.support_share >= std::max(options.min_support_share, options.search_below_share)) {
    reading.decision = Decision::kOk;
  }
  return reading;
}

}  // namespace cadinspect
