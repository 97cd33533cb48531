#include "cadinspect/plan/planner.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"

namespace cadinspect {
namespace {

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

// The element's centre is in front of the camera and projects inside the image.
bool Sees(const Camera& camera, const Rigid3& cam_from_world, const Eigen::Vector3d& point_in_world) {
  Eigen::Vector2d pixel;
  return camera.Project(cam_from_world * point_in_world, &pixel) && camera.IsInside(pixel);
}

}  // namespace

void PlanOptions::Check() const {
  candidates.Check();
  scoring.Check();
  ilp.Check();
  path.Check();
  if (views_per_element < 1 || views_per_element > 50)
    throw InputError("<options>", "views_per_element", "expected 1..50");
  if (!(good_fraction > 0 && good_fraction <= 1)) throw InputError("<options>", "good_fraction", "expected 0 < f <= 1");
  if (offers_per_element < views_per_element)
    throw InputError("<options>", "offers_per_element", "expected >= views_per_element");
  if (!(min_separation_deg >= 0 && min_separation_deg < 180))
    throw InputError("<options>", "min_separation_deg", "expected 0..180");
}

int PlanResult::candidate_count() const {
  int n = 0;
  for (const auto& e : elements) n += static_cast<int>(e.candidates.size());
  return n;
}

ViewSet PlanResult::ToViewSet() const {
  ViewSet set;
  set.cameras["inspection"] = camera;
  for (const PlannedView& v : views) {
    View view;
    view.id = v.id;
    view.camera = "inspection";
    view.image = "images/" + v.id + ".png";
    view.cam_from_world = v.cam_from_world;
    set.views.push_back(view);
  }
  return set;
}

PlanResult PlanInspection(const Assembly& assembly, const Camera& camera, const PlanOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  PlanResult out;
  out.assembly = assembly.name;
  out.camera = camera;
  const Raycaster raycaster(assembly);
  const ViewEvaluator evaluator(assembly, raycaster, options.scoring);
  const std::vector<int> inspected = assembly.InspectedPartIndices();

  // 1-2. Candidates and their scores, per element.
  for (int part : inspected) {
    ElementPlan element;
    element.part = part;
    element.name = assembly.parts[static_cast<std::size_t>(part)].name;
    element.radius_mm = CandidateRadius(assembly, part, camera, options.candidates);
    for (Candidate& c : MakeCandidates(assembly, raycaster, part, camera, options.candidates))
      element.candidates.push_back({std::move(c), {}, {}, false});
    out.elements.push_back(std::move(element));
  }
  std::vector<std::pair<int, int>> jobs;  // (element, candidate)
  for (std::size_t e = 0; e < out.elements.size(); ++e)
    for (std::size_t c = 0; c < out.elements[e].candidates.size(); ++c)
      if (out.elements[e].candidates[c].candidate.accessible) jobs.emplace_back(static_cast<int>(e), static_cast<int>(c));
  tbb::parallel_for(std::size_t{0}, jobs.size(), [&](std::size_t j) {
    ElementPlan& element = out.elements[static_cast<std::size_t>(jobs[j].first)];
    ScoredCandidate& s = element.candidates[static_cast<std::size_t>(jobs[j].second)];
    s.figures = evaluator.Evaluate(element.part, camera, s.candidate.cam_from_world);
  });
  std::vector<ScoreNormaliser> normalisers(out.elements.size());
  for (std::size_t e = 0; e < out.elements.size(); ++e) {
    ElementPlan& element = out.elements[e];
    for (const ScoredCandidate& s : element.candidates)
      if (s.candidate.accessible && s.figures.inspectable) normalisers[e].Add(s.figures);
    double best = -1;
    for (std::size_t c = 0; c < element.candidates.size(); ++c) {
      ScoredCandidate& s = element.candidates[c];
      if (!s.candidate.accessible) continue;
      s.score = normalisers[e].Score(s.figures, options.scoring);
      if (s.figures.inspectable && s.score.f_score > best) {
        best = s.score.f_score;
        element.best_candidate = static_cast<int>(c);
      }
    }
    element.inspectable = element.best_candidate >= 0;
    if (!element.inspectable) {
      int accessible = 0;
      for (const auto& s : element.candidates) accessible += s.candidate.accessible;
      element.reason = accessible == 0 ? "no accessible candidate viewpoint"
                                       : "fewer than " + std::to_string(options.scoring.min_considered) +
                                             " edgelets left after filtering from every accessible candidate";
      continue;
    }
    for (ScoredCandidate& s : element.candidates) {
      s.good = s.candidate.accessible && s.figures.inspectable && s.score.f_score >= options.good_fraction * best;
      element.good_candidates += s.good;
    }
  }

  // 3. Offers: each element's best good candidates, spread apart.
  struct Offer {
    int element, candidate;
  };
  std::vector<Offer> offers;
  for (std::size_t e = 0; e < out.elements.size(); ++e) {
    const ElementPlan& element = out.elements[e];
    if (!element.inspectable) continue;
    const Eigen::Vector3d centre = ElementCentre(assembly, element.part);
    std::vector<int> order;
    for (std::size_t c = 0; c < element.candidates.size(); ++c)
      if (element.candidates[c].good) order.push_back(static_cast<int>(c));
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return element.candidates[static_cast<std::size_t>(a)].score.f_score > element.candidates[static_cast<std::size_t>(b)].score.f_score;
    });
    std::vector<int> chosen;
    for (int c : order) {
      if (static_cast<int>(chosen.size()) >= options.offers_per_element) break;
      const Eigen::Vector3d eye = element.candidates[static_cast<std::size_t>(c)].candidate.eye_in_world - centre;
      bool far_enough = true;
      for (int k : chosen)
        if (AngleDeg(eye, element.candidates[static_cast<std::size_t>(k)].candidate.eye_in_world - centre) <
            options.min_separation_deg)
          far_enough = false;
      if (far_enough) chosen.push_back(c);
    }
    for (int c : chosen) offers.push_back({static_cast<int>(e), c});
  }
  out.offered_views = static_cast<int>(offers.size());

  // 4. Every offer scored for every inspectable element it sees.
  std::vector<std::pair<int, int>> cross;  // (offer, element)
  for (std::size_t o = 0; o < offers.size(); ++o) {
    const Rigid3& pose = out.elements[static_cast<std::size_t>(offers[o].element)]
                             .candidates[static_cast<std::size_t>(offers[o].candidate)].candidate.cam_from_world;
    for (std::size_t e = 0; e < out.elements.size(); ++e)
      if (out.elements[e].inspectable && static_cast<int>(e) != offers[o].element &&
          Sees(camera, pose, ElementCentre(assembly, out.elements[e].part)))
        cross.emplace_back(static_cast<int>(o), static_cast<int>(e));
  }
  std::vector<ViewFigures> cross_figures(cross.size());
  tbb::parallel_for(std::size_t{0}, cross.size(), [&](std::size_t j) {
    const Offer& offer = offers[static_cast<std::size_t>(cross[j].first)];
    const Rigid3& pose = out.elements[static_cast<std::size_t>(offer.element)]
                             .candidates[static_cast<std::size_t>(offer.candidate)].candidate.cam_from_world;
    cross_figures[j] = evaluator.Evaluate(out.elements[static_cast<std::size_t>(cross[j].second)].part, camera, pose);
  });
  std::vector<std::vector<ServedElement>> serves(offers.size());
  for (std::size_t o = 0; o < offers.size(); ++o) {
    const ScoredCandidate& own = out.elements[static_cast<std::size_t>(offers[o].element)]
                                     .candidates[static_cast<std::size_t>(offers[o].candidate)];
    serves[o].push_back({offers[o].element, own.figures, own.score});
  }
  for (std::size_t j = 0; j < cross.size(); ++j) {
    const auto [o, e] = cross[j];
    const ElementPlan& element = out.elements[static_cast<std::size_t>(e)];
    if (!cross_figures[j].inspectable) continue;
    const ViewScore score = normalisers[static_cast<std::size_t>(e)].Score(cross_figures[j], options.scoring);
    const double best = element.candidates[static_cast<std::size_t>(element.best_candidate)].score.f_score;
    if (score.f_score >= options.good_fraction * best) serves[static_cast<std::size_t>(o)].push_back({e, cross_figures[j], score});
  }
  for (auto& s : serves)
    std::sort(s.begin(), s.end(), [](const ServedElement& a, const ServedElement& b) { return a.element < b.element; });

  // 5. Set multicover.
  CoverProblem problem;
  problem.views = static_cast<int>(offers.size());
  problem.elements = static_cast<int>(out.elements.size());
  problem.demand.assign(out.elements.size(), 0);
  problem.serves.resize(offers.size());
  std::vector<int> possible(out.elements.size(), 0);
  for (std::size_t o = 0; o < offers.size(); ++o)
    for (const ServedElement& s : serves[o]) {
      problem.serves[o].emplace_back(s.element, s.score.f_score);
      ++possible[static_cast<std::size_t>(s.element)];
    }
  for (std::size_t e = 0; e < out.elements.size(); ++e) {
    out.elements[e].demand = out.elements[e].inspectable ? std::min(options.views_per_element, possible[e]) : 0;
    problem.demand[e] = out.elements[e].demand;
  }
  const CoverSolution greedy = GreedyCover(problem);
  out.greedy_views = static_cast<int>(greedy.views.size());
  out.complete = greedy.complete;
  if (const auto ilp = IlpCover(problem, options.ilp)) {
    out.ilp_status = ilp->status;
    if (ilp->complete) out.ilp_views = static_cast<int>(ilp->views.size());
  }

  // 6. Path through the chosen views; views renumbered in path order.
  std::vector<Eigen::Vector3d> positions;
  for (int o : greedy.views) {
    const Offer& offer = offers[static_cast<std::size_t>(o)];
    positions.push_back(out.elements[static_cast<std::size_t>(offer.element)]
                            .candidates[static_cast<std::size_t>(offer.candidate)].candidate.eye_in_world);
  }
  out.path = PlanPath(raycaster, positions, options.path);
  for (std::size_t k = 0; k < out.path.order.size(); ++k) {
    const int o = greedy.views[static_cast<std::size_t>(out.path.order[k])];
    const Offer& offer = offers[static_cast<std::size_t>(o)];
    const Candidate& c = out.elements[static_cast<std::size_t>(offer.element)]
                             .candidates[static_cast<std::size_t>(offer.candidate)].candidate;
    PlannedView view;
    char id[16];
    std::snprintf(id, sizeof id, "p%02zu", k);
    view.id = id;
    view.element = offer.element;
    view.candidate = offer.candidate;
    view.cam_from_world = c.cam_from_world;
    view.eye_in_world = c.eye_in_world;
    view.serves = serves[static_cast<std::size_t>(o)];
    for (const ServedElement& s : view.serves) out.elements[static_cast<std::size_t>(s.element)].views.push_back(static_cast<int>(k));
    out.views.push_back(std::move(view));
  }
  for (std::size_t k = 0; k < out.path.order.size(); ++k) out.path.order[k] = static_cast<int>(k);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Log().info("plan {}: {} candidates, {} offered views, {} chosen (ILP {}), path {:.0f} mm, {:.2f} s", assembly.name,
              out.candidate_count(), out.offered_views, out.greedy_views,
              out.ilp_views ? std::to_string(*out.ilp_views) : out.ilp_status, out.path.length_mm, out.seconds);
  return out;
}

}  // namespace cadinspect
