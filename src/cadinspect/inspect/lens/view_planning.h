// Optimal sensor placement for lens inspection (paper 004, §3.1.2): a genetic algorithm
// with control and parametric genes, and, beyond the paper and side by side with it, a
// greedy set cover and the ILP minimum number of views (GLPK) over a candidate set.
//
// Genetic algorithm. A chromosome holds N control genes C_i (binary) and N parametric
// genes P_i = (x, y, z, theta_z) (length N + 4 N); N is eq. 5, N = 2 S_lens / S_view,
// with S_view the lens-plane area the sensor sees at its largest admissible depth (the
// depth where the finest required resolution is just met, within the sensor's range).
// Fitness (eq. 6, minimised): F = w1 OBJ1 + w2 (1 - OBJ2), with OBJ1 = sum C_i / n_C
// (eq. 7) and OBJ2 the fraction of the lens area whose elements satisfy every
// constraint for at least one active viewpoint (the non-zero columns of the quality
// matrix of eq. 8, weighted by element area). Operators: tournament selection, uniform
// crossover of whole genes (C_i with its P_i), per-gene mutation (flip C_i; Gaussian
// steps on x, y, z, theta_z; a fresh viewpoint over a random element; or, beyond the
// paper, a move of the viewpoint towards an element the chromosome leaves uncovered),
// elitism. The initial viewpoints and the fresh ones are placed on element normals at a
// random depth of the admissible range. Everything is driven by one seed; the result
// does not depend on the thread count.
//
// Beyond the paper: finishing steps. Eq. 6 trades a little coverage for one view less
// (with the default weights and N = 10 a view weighs as much as 2.5 % of the lens),
// which an inspection cannot accept, and its best chromosome is rarely the one that
// needs the fewest views once complete. So the few best distinct chromosomes of the
// last generation are each finished, and the one ending with the most coverage, then
// the fewest views, is kept (without repair_coverage only the paper's best chromosome
// is finished):
//  - repair_coverage: views are moved towards uncovered elements while that gains
//    coverage; while something is still uncovered, the viewpoint on an uncovered
//    element's normal that covers the most of it is added and views are moved again;
//  - drop_redundant: views whose elements are all covered by others are dropped
//    (largest redundancy first), then single views and neighbouring pairs are
//    removed where moving and repairing the rest restores the coverage.
// None of these steps lowers coverage.
//
// Candidate set for the greedy and the ILP: viewpoints on the normals of elements on a
// grid of spacing candidate_spacing_mm, at candidate_depths_mm (fractions of the
// admissible depth), with candidate_rotations theta_z values in [0, pi) (a rectangle
// turned by pi covers the same). The ILP is solved over the candidates plus the GA's
// own viewpoints, so its minimum is a lower bound for every plan drawn from that set,
// the GA's included.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "cadinspect/inspect/lens/sensor_planning.h"
#include "cadinspect/plan/set_cover.h"

namespace cadinspect {

struct GeneticOptions {
  int population = 60;
  int generations = 120;
  double w1 = 0.2;              // weight of OBJ1 (fewer viewpoints)
  double w2 = 0.8;              // weight of 1 - OBJ2 (coverage); the paper's run favoured it
  double crossover_rate = 0.9;
  double mutation_rate = 0.05;  // per gene
  double position_sigma_mm = 15.0;
  double theta_sigma_rad = 0.3;
  int tournament = 3;
  int elite = 2;
  int max_viewpoints = 0;       // N; 0: eq. 5
  bool drop_redundant = true;   // the local finishing step (beyond the paper)
  bool repair_coverage = true;  // before dropping: move and add viewpoints while
                                // coverage < 1 (beyond the paper, see above)
  std::uint64_t seed = 1;

  void Check() const;  // InputError("<genetic>", field, ...)
};

struct GeneticResult {
  std::vector<ViewPose> views;       // the active viewpoints of the best chromosome
  int control_genes = 0;             // N (n_C)
  double fitness = 0;                // F of eq. 6 for the final views
  double obj1 = 0, obj2 = 0;         // eq. 7 and the covered area fraction
  int views_before_drop = 0;         // active viewpoints of the chromosome finished
  int views_repaired = 0;            // viewpoints the repair added to that chromosome
  std::vector<double> best_fitness;  // per generation, the initial population first
  long long view_evaluations = 0;    // quality-matrix rows computed (others cached)
};

// Eq. 5 with the view area of the header comment; at least 1.
int MaxViewpointsEq5(const LensPlanningModel& model);
// The depth of the header comment: the largest h in the sensor's range with
// h / f * x_c <= the finest required resolution.
double AdmissibleDepthMm(const LensPlanningModel& model);

GeneticResult PlanGenetic(const LensPlanningModel& model, const GeneticOptions& options = {});

struct LensCandidateOptions {
  double candidate_spacing_mm = 12.0;
  std::vector<double> candidate_depths = {0.8, 1.0};  // fractions of AdmissibleDepthMm
  int candidate_rotations = 4;

  void Check() const;  // InputError("<candidates>", field, ...)
};
std::vector<ViewPose> CandidateViews(const LensPlanningModel& model,
                                     const LensCandidateOptions& options = {});

struct LensPlanOptions {
  GeneticOptions genetic;
  LensCandidateOptions candidates;
  IlpOptions ilp{.max_views = 4000, .time_limit_s = 30.0};
  bool run_ilp = true;

  void Check() const;
};

struct LensPlan {
  std::vector<ViewPose> views;       // the plan (the GA's)
  GeneticResult genetic;
  int greedy_views = 0;              // greedy set cover over the candidates
  bool greedy_complete = false;      // the greedy views cover every element
  int ilp_views = -1;                // -1: not solved
  std::vector<ViewPose> greedy_plan, ilp_plan;  // the views each of them chose
  std::string ilp_status;            // GLPK's, or why not solved
  int candidates = 0;
  std::vector<int> uncovered;        // elements no view of the plan covers
  std::vector<int> impossible;       // elements no candidate nor plan view covers
  // For each element, the plan view responsible for it (the covering view of finest
  // resolution there); -1 if uncovered.
  std::vector<int> owner;
  double genetic_seconds = 0, greedy_seconds = 0, ilp_seconds = 0;
};

LensPlan PlanLensViews(const LensPlanningModel& model, const LensPlanOptions& options = {});

}  // namespace cadinspect
