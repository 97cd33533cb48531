#include "cadinspect/inspect/lens/view_planning.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <numeric>
#include <random>
#include <unordered_map>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr char kGenetic[] = "<genetic>";
constexpr char kCandidates[] = "<candidates>";
constexpr double kPi = std::numbers::pi;
// Chromosomes of the last generation the finishing steps are tried on (best first).
constexpr int kFinishCandidates = 8;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Uniform and normal numbers from mt19937_64 with our own conversions: the standard
// distributions are implementation-defined, and a plan must be the same for a seed on
// every standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  int Index(int n) { return std::min(n - 1, static_cast<int>(Uniform() * n)); }
  double Normal() {  // Box-Muller, one value per call (simple, and deterministic)
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
  }

 private:
  std::mt19937_64 engine_;
};

double WrapAngle(double a) {
  a = std::remainder(a, 2 * kPi);  // [-pi, pi]
  return a;
}

// The weight of an element in OBJ2 and in the set covers: its area, or 1 each when the
// lens has no areas at all (the fraction is then of elements).
std::vector<double> ElementWeights(const LensPlanningModel& model) {
  std::vector<double> w;
  w.reserve(model.elements().size());
  const bool by_area = model.lens_area_mm2() > 0;
  for (const LensElement& e : model.elements()) w.push_back(by_area ? e.area_mm2 : 1.0);
  return w;
}

// A viewpoint on element e's normal at depth fraction * admissible depth, kept within
// the sensor's range (the optical axis then runs along the normal when e is the
// nearest element, the usual case).
Viewpoint OnNormal(const LensPlanningModel& model, int e, double depth_mm, double theta_z) {
  const LensSensor& s = model.sensor();
  depth_mm = std::clamp(depth_mm, s.min_distance_mm, s.max_distance_mm);
  const LensElement& element = model.elements()[static_cast<std::size_t>(e)];
  const Eigen::Vector3d c = element.centre_in_lens + depth_mm * element.normal_in_lens;
  return {c.x(), c.y(), c.z(), theta_z};
}

// The covered set of each viewpoint, computed once: a viewpoint is keyed by its exact
// four doubles, so a gene copied unchanged by selection, crossover or elitism costs a
// lookup. New viewpoints are evaluated in parallel in batches; each row is computed by
// itself and rows are stored in the order they were first asked for, so the cache (and
// the GA) does not depend on the thread count.
class ViewCache {
 public:
  explicit ViewCache(const LensPlanningModel& model) : model_(model) {}

  void Ensure(const std::vector<Viewpoint>& viewpoints) {
    std::vector<Viewpoint> missing;
    std::vector<Key> keys;
    for (const Viewpoint& v : viewpoints) {
      const Key key = KeyOf(v);
      if (index_.contains(key)) continue;
      index_.emplace(key, -1);  // reserved; filled below
      missing.push_back(v);
      keys.push_back(key);
    }
    if (missing.empty()) return;
    std::vector<std::vector<int>> rows(missing.size());
    tbb::parallel_for(std::size_t{0}, missing.size(),
                      [&](std::size_t i) { rows[i] = model_.Covered(model_.Decode(missing[i])); });
    for (std::size_t i = 0; i < missing.size(); ++i) {
      index_[keys[i]] = static_cast<int>(rows_.size());
      rows_.push_back(std::move(rows[i]));
    }
    evaluations_ += static_cast<long long>(missing.size());
  }
  // The row of an Ensure()d viewpoint.
  const std::vector<int>& Row(const Viewpoint& v) const {
    const auto it = index_.find(KeyOf(v));
    CADINSPECT_CHECK(it != index_.end() && it->second >= 0) << "viewpoint not evaluated";
    return rows_[static_cast<std::size_t>(it->second)];
  }
  long long evaluations() const { return evaluations_; }

 private:
  using Key = std::array<std::uint64_t, 4>;
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = 0x9E3779B97F4A7C15ull;
      for (std::uint64_t x : k) h = (h ^ x) * 0xBF58476D1CE4E5B9ull + (h >> 31);
      return static_cast<std::size_t>(h);
    }
  };
  static Key KeyOf(const Viewpoint& v) {
    return {std::bit_cast<std::uint64_t>(v.x), std::bit_cast<std::uint64_t>(v.y),
            std::bit_cast<std::uint64_t>(v.z), std::bit_cast<std::uint64_t>(v.theta_z)};
  }

  const LensPlanningModel& model_;
  std::unordered_map<Key, int, KeyHash> index_;
  std::vector<std::vector<int>> rows_;
  long long evaluations_ = 0;
};

struct Gene {
  bool active = false;  // C_i
  Viewpoint viewpoint;  // P_i
};
using Chromosome = std::vector<Gene>;

// Covered weight of a set of rows, with a stamp array so no clearing is needed.
class CoverageCounter {
 public:
  explicit CoverageCounter(const std::vector<double>& weights)
      : weights_(weights), stamp_(weights.size(), 0) {}
  template <typename Rows>
  double Weight(const Rows& rows) {
    ++current_;
    double total = 0;
    for (const std::vector<int>* row : rows)
      for (int e : *row) {
        if (stamp_[static_cast<std::size_t>(e)] == current_) continue;
        stamp_[static_cast<std::size_t>(e)] = current_;
        total += weights_[static_cast<std::size_t>(e)];
      }
    return total;
  }

 private:
  const std::vector<double>& weights_;
  std::vector<std::uint64_t> stamp_;
  std::uint64_t current_ = 0;
};

class Genetic {
 public:
  Genetic(const LensPlanningModel& model, const GeneticOptions& options)
      : model_(model),
        options_(options),
        rng_(options.seed),
        cache_(model),
        weights_(ElementWeights(model)),
        total_weight_(std::accumulate(weights_.begin(), weights_.end(), 0.0)),
        counter_(weights_) {
    n_ = options.max_viewpoints > 0 ? options.max_viewpoints : MaxViewpointsEq5(model);
    depth_ = AdmissibleDepthMm(model);
  }

  GeneticResult Run() {
    GeneticResult result;
    result.control_genes = n_;
    // Each gene starts active with the probability that makes the expected number of
    // views the lens area over the area one view can use (inside the field-of-view
    // margins, at the middle depth of the initial range, 0.85 x the admissible one):
    // the search starts near full coverage instead of at all-on or all-off.
    const LensSensor& sensor = model_.sensor();
    const double m = model_.options().fov_margin_px;
    const double usable =
        (sensor.width - 2 * m) * (sensor.height - 2 * m) *
        std::pow(sensor.MmPerPxAt(std::max(0.85 * depth_, sensor.min_distance_mm)), 2);
    const double expected = model_.lens_area_mm2() > 0 ? model_.lens_area_mm2() / usable : 0.5 * n_;
    const double p_active = std::clamp(expected / n_, 0.05, 1.0);
    std::vector<Chromosome> population(static_cast<std::size_t>(options_.population));
    for (Chromosome& c : population) {
      c.resize(static_cast<std::size_t>(n_));
      for (Gene& g : c) {
        g.active = rng_.Uniform() < p_active;
        g.viewpoint = Fresh();
      }
    }
    std::vector<double> fitness = Evaluate(population);
    for (int generation = 0;; ++generation) {
      std::vector<int> order(population.size());
      std::iota(order.begin(), order.end(), 0);
      std::stable_sort(order.begin(), order.end(),
                       [&](int a, int b) { return fitness[a] < fitness[b]; });
      result.best_fitness.push_back(fitness[order[0]]);
      if (generation == options_.generations) {
        final_population_ = std::move(population);
        final_order_ = std::move(order);
        break;
      }
      std::vector<Chromosome> next;
      next.reserve(population.size());
      for (int i = 0; i < options_.elite && i < static_cast<int>(order.size()); ++i)
        next.push_back(population[order[i]]);
      while (next.size() < population.size()) {
        Chromosome a = population[Tournament(fitness)];
        Chromosome b = population[Tournament(fitness)];
        // Uniform crossover of whole genes: a control gene travels with its
        // parametric gene, so a child inherits working viewpoints, not halves of them.
        if (rng_.Uniform() < options_.crossover_rate)
          for (int i = 0; i < n_; ++i)
            if (rng_.Uniform() < 0.5) std::swap(a[i], b[i]);
        Mutate(&a);
        Mutate(&b);
        next.push_back(std::move(a));
        if (next.size() < population.size()) next.push_back(std::move(b));
      }
      population = std::move(next);
      fitness = Evaluate(population);
    }
    // The finishing steps (header comment). Distinct chromosomes only: their active
    // viewpoints differ. Ties go to the better-ranked. Without the repair only the
    // paper's best chromosome is finished, so that dropping never lowers its coverage.
    const int tries = options_.repair_coverage ? kFinishCandidates : 1;
    std::vector<std::vector<Viewpoint>> tried;
    std::vector<Viewpoint> views;
    double views_weight = -1;
    for (int rank : final_order_) {
      if (static_cast<int>(tried.size()) == tries) break;
      std::vector<Viewpoint> start;
      for (const Gene& g : final_population_[static_cast<std::size_t>(rank)])
        if (g.active) start.push_back(g.viewpoint);
      if (std::find(tried.begin(), tried.end(), start) != tried.end()) continue;
      tried.push_back(start);
      std::vector<Viewpoint> finished = start;
      int repaired = 0;
      if (options_.repair_coverage) repaired = Repair(&finished);
      if (options_.drop_redundant) {
        DropRedundant(&finished);
        Reduce(&finished);
        ReducePairs(&finished);
      }
      const double weight = Weight(finished);
      const double tolerance = 1e-9 * std::max(1.0, total_weight_);
      if (views_weight < 0 || weight > views_weight + tolerance ||
          (weight > views_weight - tolerance && finished.size() < views.size())) {
        views = std::move(finished);
        views_weight = weight;
        result.views_before_drop = static_cast<int>(start.size());
        result.views_repaired = repaired;
      }
    }
    std::vector<const std::vector<int>*> rows;
    for (const Viewpoint& v : views) {
      result.views.push_back(model_.Decode(v));
      rows.push_back(&cache_.Row(v));
    }
    result.obj1 = static_cast<double>(views.size()) / n_;
    result.obj2 = total_weight_ > 0 ? std::min(1.0, counter_.Weight(rows) / total_weight_) : 0.0;
    result.fitness = options_.w1 * result.obj1 + options_.w2 * (1.0 - result.obj2);
    result.view_evaluations = cache_.evaluations();
    return result;
  }

 private:
  // A viewpoint over a random element, at a random depth of [0.7, 1] x the admissible
  // one: the deepest views see the most, the shallower ones still meet the resolution
  // where the lens curves away from the camera.
  Viewpoint Fresh() {
    const int e = rng_.Index(static_cast<int>(model_.elements().size()));
    const double depth = rng_.Uniform(0.7, 1.0) * depth_;
    return OnNormal(model_, e, depth, rng_.Uniform(-kPi, kPi));
  }

  std::vector<double> Evaluate(const std::vector<Chromosome>& population) {
    std::vector<Viewpoint> all;
    for (const Chromosome& c : population)
      for (const Gene& g : c)
        if (g.active) all.push_back(g.viewpoint);
    cache_.Ensure(all);
    std::vector<double> fitness;
    fitness.reserve(population.size());
    std::vector<const std::vector<int>*> rows;
    for (const Chromosome& c : population) {
      rows.clear();
      for (const Gene& g : c)
        if (g.active) rows.push_back(&cache_.Row(g.viewpoint));
      const double obj1 = static_cast<double>(rows.size()) / n_;  // eq. 7
      const double obj2 =
          total_weight_ > 0 ? std::min(1.0, counter_.Weight(rows) / total_weight_) : 0.0;
      fitness.push_back(options_.w1 * obj1 + options_.w2 * (1.0 - obj2));  // eq. 6
    }
    return fitness;
  }

  int Tournament(const std::vector<double>& fitness) {
    int best = rng_.Index(static_cast<int>(fitness.size()));
    for (int k = 1; k < options_.tournament; ++k) {
      const int other = rng_.Index(static_cast<int>(fitness.size()));
      if (fitness[other] < fitness[best] || (fitness[other] == fitness[best] && other < best))
        best = other;
    }
    return best;
  }

  // Per gene with the mutation rate, one of four with equal chance: flip C_i; Gaussian
  // steps on P_i; a fresh viewpoint; or (beyond the paper) a move of P_i towards an
  // element the chromosome leaves uncovered, which is what eq. 6 rewards most and what
  // random steps rarely find on a lens mostly covered already.
  void Mutate(Chromosome* c) {
    std::vector<int> uncovered;
    bool uncovered_known = false;
    // The chromosome as it came in: its active genes are all evaluated already.
    const Chromosome before = *c;
    for (Gene& g : *c) {
      if (!(rng_.Uniform() < options_.mutation_rate)) continue;
      const double kind = rng_.Uniform();
      if (kind < 0.25) {
        g.active = !g.active;
      } else if (kind < 0.5) {
        g.viewpoint.x += options_.position_sigma_mm * rng_.Normal();
        g.viewpoint.y += options_.position_sigma_mm * rng_.Normal();
        g.viewpoint.z += options_.position_sigma_mm * rng_.Normal();
        g.viewpoint.theta_z =
            WrapAngle(g.viewpoint.theta_z + options_.theta_sigma_rad * rng_.Normal());
      } else if (kind < 0.75) {
        g.viewpoint = Fresh();
      } else {
        if (!uncovered_known) {
          uncovered = Uncovered(before);
          uncovered_known = true;
        }
        if (uncovered.empty()) {
          g.viewpoint = Fresh();
          continue;
        }
        const int u =
            uncovered[static_cast<std::size_t>(rng_.Index(static_cast<int>(uncovered.size())))];
        const Eigen::Vector3d centre(g.viewpoint.x, g.viewpoint.y, g.viewpoint.z);
        const Eigen::Vector3d aim =
            model_.elements()[static_cast<std::size_t>(model_.NearestElement(centre))]
                .centre_in_lens;
        const Eigen::Vector3d target =
            model_.elements()[static_cast<std::size_t>(u)].centre_in_lens;
        const int e = model_.NearestElement(aim + rng_.Uniform(0.3, 1.0) * (target - aim));
        g.viewpoint = OnNormal(model_, e, (centre - aim).norm(), g.viewpoint.theta_z);
      }
    }
  }

  std::vector<int> Uncovered(const Chromosome& c) {
    std::vector<char> seen(weights_.size(), 0);
    for (const Gene& g : c)
      if (g.active)
        for (int e : cache_.Row(g.viewpoint)) seen[static_cast<std::size_t>(e)] = 1;
    std::vector<int> out;
    for (int e = 0; e < static_cast<int>(seen.size()); ++e)
      if (!seen[static_cast<std::size_t>(e)]) out.push_back(e);
    return out;
  }

  // Closes coverage gaps: moves the views (MoveToCover), then, while something is
  // still uncovered, adds the viewpoint on an uncovered element's normal (three depths,
  // four rotations) that covers the most uncovered weight and moves again, so that the
  // added view and its neighbours share the gap instead of the new view sitting on
  // its edge. Stops when no such viewpoint covers anything new (what is left may be
  // impossible). Returns how many views it added.
  int Repair(std::vector<Viewpoint>* views) {
    const int elements = static_cast<int>(weights_.size());
    int added = 0;
    constexpr double kDepths[] = {0.7, 0.85, 1.0};
    for (;;) {
      MoveToCover(views);
      cache_.Ensure(*views);
      std::vector<char> covered(static_cast<std::size_t>(elements), 0);
      for (const Viewpoint& v : *views)
        for (int e : cache_.Row(v)) covered[static_cast<std::size_t>(e)] = 1;
      std::vector<Viewpoint> trial;
      for (int e = 0; e < elements; ++e) {
        if (covered[static_cast<std::size_t>(e)]) continue;
        for (double d : kDepths)
          for (int r = 0; r < 4; ++r) trial.push_back(OnNormal(model_, e, d * depth_, r * kPi / 4));
      }
      if (trial.empty()) break;
      cache_.Ensure(trial);
      int best = -1;
      double best_gain = 0;
      for (int t = 0; t < static_cast<int>(trial.size()); ++t) {
        double gain = 0;
        for (int e : cache_.Row(trial[t]))
          if (!covered[static_cast<std::size_t>(e)])
            gain += weights_[static_cast<std::size_t>(e)] + 1e-9;
        if (gain > best_gain) {
          best_gain = gain;
          best = t;
        }
      }
      if (best < 0) break;
      views->push_back(trial[best]);
      ++added;
    }
    return added;
  }

  double Weight(const std::vector<Viewpoint>& views) {
    std::vector<const std::vector<int>*> rows;
    for (const Viewpoint& v : views) rows.push_back(&cache_.Row(v));
    return counter_.Weight(rows);
  }

  // Viewpoints that move view i towards uncovered elements: aimed at the element
  // nearest to a point a fraction of the way from its aim to an uncovered element, at
  // its own aim distance, with its own rotation or turned by pi/4 either way (and at the
  // admissible depth with its own rotation). At most
  // kTargets uncovered elements (evenly spread over the list) are tried per view.
  std::vector<Viewpoint> MovesToward(const Viewpoint& view, const std::vector<int>& uncovered) {
    constexpr int kTargets = 24;
    constexpr double kFractions[] = {0.35, 0.7, 1.0};
    const ViewPose pose = model_.Decode(view);
    const Eigen::Vector3d aim =
        model_.elements()[static_cast<std::size_t>(pose.aim_element)].centre_in_lens;
    std::vector<Viewpoint> out;
    const int n = static_cast<int>(uncovered.size());
    const int step = std::max(1, n / kTargets);
    for (int k = 0; k < n; k += step) {
      const Eigen::Vector3d target =
          model_.elements()[static_cast<std::size_t>(uncovered[static_cast<std::size_t>(k)])]
              .centre_in_lens;
      for (double f : kFractions) {
        const int e = model_.NearestElement(aim + f * (target - aim));
        for (double turn : {0.0, kPi / 4, -kPi / 4})
          out.push_back(OnNormal(model_, e, pose.aim_distance_mm, WrapAngle(view.theta_z + turn)));
        // Also at the admissible depth: seeing more is how a view absorbs a gap.
        if (std::abs(pose.aim_distance_mm - depth_) > 1.0)
          out.push_back(OnNormal(model_, e, depth_, view.theta_z));
      }
    }
    return out;
  }

  // Hill climbing at a fixed number of views: repeatedly replaces the one view by one
  // of its moves (MovesToward) that most increases the covered weight; stops when no
  // move gains or after max_rounds. Eq. 6 lets the GA leave a few per cent of the lens
  // uncovered to save a view; moving views before adding any often closes those gaps.
  void MoveToCover(std::vector<Viewpoint>* views, int max_rounds = 40) {
    const int elements = static_cast<int>(weights_.size());
    for (int round = 0; round < max_rounds && !views->empty(); ++round) {
      cache_.Ensure(*views);
      std::vector<int> count(static_cast<std::size_t>(elements), 0);
      for (const Viewpoint& v : *views)
        for (int e : cache_.Row(v)) ++count[static_cast<std::size_t>(e)];
      std::vector<int> uncovered;
      for (int e = 0; e < elements; ++e)
        if (count[static_cast<std::size_t>(e)] == 0) uncovered.push_back(e);
      if (uncovered.empty()) return;
      std::vector<std::vector<Viewpoint>> moves(views->size());
      std::vector<Viewpoint> all;
      for (std::size_t i = 0; i < views->size(); ++i) {
        moves[i] = MovesToward((*views)[i], uncovered);
        all.insert(all.end(), moves[i].begin(), moves[i].end());
      }
      cache_.Ensure(all);
      double best_gain = 1e-9;
      int best_i = -1;
      Viewpoint best_move;
      for (std::size_t i = 0; i < views->size(); ++i) {
        // Removing view i loses its unique elements; a move regains what it covers
        // among those and the uncovered ones.
        const std::vector<int>& own = cache_.Row((*views)[i]);
        double lost = 0;
        for (int e : own) {
          --count[static_cast<std::size_t>(e)];
          if (count[static_cast<std::size_t>(e)] == 0)
            lost += weights_[static_cast<std::size_t>(e)];
        }
        for (const Viewpoint& m : moves[i]) {
          double gained = 0;
          for (int e : cache_.Row(m))
            if (count[static_cast<std::size_t>(e)] == 0)
              gained += weights_[static_cast<std::size_t>(e)];
          if (gained - lost > best_gain) {
            best_gain = gained - lost;
            best_i = static_cast<int>(i);
            best_move = m;
          }
        }
        for (int e : own) ++count[static_cast<std::size_t>(e)];
      }
      if (best_i < 0) return;
      (*views)[static_cast<std::size_t>(best_i)] = best_move;
    }
  }

  // Tries to do with one view less: removes a view (the one covering the least weight
  // alone first) and lets MoveToCover close the gap; keeps the removal when the
  // coverage comes back to what it was. Never lowers coverage.
  void Reduce(std::vector<Viewpoint>* views) {
    for (bool removed = true; removed && views->size() > 1;) {
      removed = false;
      cache_.Ensure(*views);
      const double target = Weight(*views);
      std::vector<int> count(weights_.size(), 0);
      for (const Viewpoint& v : *views)
        for (int e : cache_.Row(v)) ++count[static_cast<std::size_t>(e)];
      std::vector<std::pair<double, int>> order;
      for (int i = 0; i < static_cast<int>(views->size()); ++i) {
        double alone = 0;
        for (int e : cache_.Row((*views)[i]))
          if (count[static_cast<std::size_t>(e)] == 1)
            alone += weights_[static_cast<std::size_t>(e)];
        order.emplace_back(alone, i);
      }
      std::sort(order.begin(), order.end());
      for (const auto& [alone, i] : order) {
        std::vector<Viewpoint> trial = *views;
        trial.erase(trial.begin() + i);
        MoveToCover(&trial);
        if (Weight(trial) >= target - 1e-9 * std::max(1.0, target)) {
          *views = std::move(trial);
          removed = true;
          break;
        }
      }
    }
  }

  // Tries to replace two neighbouring views (each view with its two nearest by aim)
  // by what Repair makes of the rest; keeps the result when it has fewer views and the
  // coverage is what it was. Closest pairs first. Never lowers coverage.
  void ReducePairs(std::vector<Viewpoint>* views) {
    for (bool improved = true; improved && views->size() > 2;) {
      improved = false;
      cache_.Ensure(*views);
      const double target = Weight(*views);
      std::vector<Eigen::Vector3d> aims;
      for (const Viewpoint& v : *views)
        aims.push_back(model_.elements()[static_cast<std::size_t>(model_.Decode(v).aim_element)]
                           .centre_in_lens);
      const int n = static_cast<int>(views->size());
      std::vector<std::pair<double, std::pair<int, int>>> pairs;
      for (int i = 0; i < n; ++i) {
        std::vector<std::pair<double, int>> near;
        for (int j = 0; j < n; ++j)
          if (j != i) near.emplace_back((aims[i] - aims[j]).norm(), j);
        std::sort(near.begin(), near.end());
        for (int k = 0; k < 2 && k < static_cast<int>(near.size()); ++k) {
          const auto key = std::minmax(i, near[k].second);
          pairs.push_back({near[k].first, {key.first, key.second}});
        }
      }
      std::sort(pairs.begin(), pairs.end());
      pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
      for (const auto& [distance, pair] : pairs) {
        std::vector<Viewpoint> trial;
        for (int k = 0; k < n; ++k)
          if (k != pair.first && k != pair.second)
            trial.push_back((*views)[static_cast<std::size_t>(k)]);
        Repair(&trial);
        if (trial.size() < views->size() &&
            Weight(trial) >= target - 1e-9 * std::max(1.0, target)) {
          *views = std::move(trial);
          DropRedundant(views);
          Reduce(views);
          improved = true;
          break;
        }
      }
    }
  }

  // Drops, one at a time, an active viewpoint whose elements all have another view;
  // among those the one whose least-covered element has the most other views (the
  // most redundant), ties to the smaller covered weight and then the later viewpoint.
  void DropRedundant(std::vector<Viewpoint>* views) {
    cache_.Ensure(*views);
    std::vector<int> count(weights_.size(), 0);
    for (const Viewpoint& v : *views)
      for (int e : cache_.Row(v)) ++count[static_cast<std::size_t>(e)];
    for (;;) {
      int best = -1, best_redundancy = -1;
      double best_weight = 0;
      for (int i = 0; i < static_cast<int>(views->size()); ++i) {
        const std::vector<int>& row = cache_.Row((*views)[i]);
        int redundancy = std::numeric_limits<int>::max();
        double weight = 0;
        for (int e : row) {
          redundancy = std::min(redundancy, count[static_cast<std::size_t>(e)] - 1);
          weight += weights_[static_cast<std::size_t>(e)];
        }
        if (redundancy < 1) continue;
        if (redundancy > best_redundancy ||
            (redundancy == best_redundancy && weight <= best_weight)) {
          best = i;
          best_redundancy = redundancy;
          best_weight = weight;
        }
      }
      if (best < 0) break;
      for (int e : cache_.Row((*views)[best])) --count[static_cast<std::size_t>(e)];
      views->erase(views->begin() + best);
    }
  }

  const LensPlanningModel& model_;
  const GeneticOptions& options_;
  Rng rng_;
  ViewCache cache_;
  std::vector<double> weights_;
  double total_weight_ = 0;
  CoverageCounter counter_;
  int n_ = 1;
  double depth_ = 0;
  std::vector<Chromosome> final_population_;
  std::vector<int> final_order_;  // best first
};

// Rows of a quality matrix as the set-cover problem: every element some row covers
// wants one view, and serving it scores its weight (so the greedy prefers area).
CoverProblem MakeCoverProblem(const QualityMatrix& q, const std::vector<double>& weights) {
  CoverProblem p;
  p.views = static_cast<int>(q.rows.size());
  p.elements = q.elements;
  p.demand.assign(static_cast<std::size_t>(q.elements), 0);
  p.serves.resize(q.rows.size());
  for (std::size_t v = 0; v < q.rows.size(); ++v)
    for (int e : q.rows[v]) {
      p.serves[v].emplace_back(
          e, weights[static_cast<std::size_t>(e)] > 0 ? weights[static_cast<std::size_t>(e)] : 1.0);
      p.demand[static_cast<std::size_t>(e)] = 1;
    }
  return p;
}

}  // namespace

void GeneticOptions::Check() const {
  if (population < 2) throw InputError(kGenetic, "population", "expected >= 2");
  if (generations < 0) throw InputError(kGenetic, "generations", "expected >= 0");
  if (!(std::isfinite(w1) && w1 >= 0)) throw InputError(kGenetic, "w1", "expected >= 0");
  if (!(std::isfinite(w2) && w2 >= 0)) throw InputError(kGenetic, "w2", "expected >= 0");
  if (!(w1 + w2 > 0)) throw InputError(kGenetic, "w2", "expected w1 + w2 > 0");
  if (!(crossover_rate >= 0 && crossover_rate <= 1))
    throw InputError(kGenetic, "crossover_rate", "expected 0..1");
  if (!(mutation_rate >= 0 && mutation_rate <= 1))
    throw InputError(kGenetic, "mutation_rate", "expected 0..1");
  if (!(std::isfinite(position_sigma_mm) && position_sigma_mm >= 0))
    throw InputError(kGenetic, "position_sigma_mm", "expected >= 0");
  if (!(std::isfinite(theta_sigma_rad) && theta_sigma_rad >= 0))
    throw InputError(kGenetic, "theta_sigma_rad", "expected >= 0");
  if (tournament < 1 || tournament > population)
    throw InputError(kGenetic, "tournament", "expected 1..population");
  if (elite < 0 || elite >= population)
    throw InputError(kGenetic, "elite", "expected 0..population-1");
  if (max_viewpoints < 0) throw InputError(kGenetic, "max_viewpoints", "expected >= 0 (0: eq. 5)");
}

void LensCandidateOptions::Check() const {
  if (!(std::isfinite(candidate_spacing_mm) && candidate_spacing_mm > 0))
    throw InputError(kCandidates, "candidate_spacing_mm", "expected > 0");
  if (candidate_depths.empty())
    throw InputError(kCandidates, "candidate_depths", "expected at least one");
  for (double d : candidate_depths)
    if (!(std::isfinite(d) && d > 0 && d <= 2))
      throw InputError(kCandidates, "candidate_depths", "expected fractions in (0, 2]");
  if (candidate_rotations < 1)
    throw InputError(kCandidates, "candidate_rotations", "expected >= 1");
}

void LensPlanOptions::Check() const {
  genetic.Check();
  candidates.Check();
  ilp.Check();
}

double AdmissibleDepthMm(const LensPlanningModel& model) {
  const LensSensor& s = model.sensor();
  const auto& required = model.required_mm_per_px();
  const double finest = *std::min_element(required.begin(), required.end());
  // Eq. 4 solved for h. When even the nearest depth is too coarse nothing meets the
  // finest requirement; the nearest depth is then the best there is.
  return std::clamp(finest * s.focal_mm / s.pixel_mm, s.min_distance_mm, s.max_distance_mm);
}

int MaxViewpointsEq5(const LensPlanningModel& model) {
  const double view = model.sensor().ViewAreaMm2At(AdmissibleDepthMm(model));
  const double n = std::ceil(2.0 * model.lens_area_mm2() / view - 1e-9);
  return std::max(1, static_cast<int>(std::min(n, 1e6)));
}

GeneticResult PlanGenetic(const LensPlanningModel& model, const GeneticOptions& options) {
  options.Check();
  Genetic genetic(model, options);
  return genetic.Run();
}

std::vector<ViewPose> CandidateViews(const LensPlanningModel& model,
                                     const LensCandidateOptions& options) {
  options.Check();
  const auto& elements = model.elements();
  const double s = options.candidate_spacing_mm;
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  for (const LensElement& e : elements) {
    x0 = std::min(x0, e.centre_in_lens.x());
    y0 = std::min(y0, e.centre_in_lens.y());
  }
  // One element per grid cell (in the lens x-y plane, the lens is a shallow shell
  // over it): the one nearest the cell's centre, ties to the lower index.
  std::map<std::pair<long long, long long>, std::pair<double, int>> cells;
  for (int i = 0; i < static_cast<int>(elements.size()); ++i) {
    const Eigen::Vector3d& c = elements[static_cast<std::size_t>(i)].centre_in_lens;
    const long long gx = static_cast<long long>(std::floor((c.x() - x0) / s));
    const long long gy = static_cast<long long>(std::floor((c.y() - y0) / s));
    const double d2 =
        std::pow(c.x() - (x0 + (gx + 0.5) * s), 2) + std::pow(c.y() - (y0 + (gy + 0.5) * s), 2);
    auto [it, inserted] = cells.try_emplace({gx, gy}, d2, i);
    if (!inserted && d2 < it->second.first) it->second = {d2, i};
  }
  const double depth = AdmissibleDepthMm(model);
  std::vector<ViewPose> out;
  for (const auto& [cell, nearest] : cells)
    for (double fraction : options.candidate_depths)
      for (int r = 0; r < options.candidate_rotations; ++r)
        out.push_back(model.Decode(OnNormal(model, nearest.second, fraction * depth,
                                            r * kPi / options.candidate_rotations)));
  return out;
}

LensPlan PlanLensViews(const LensPlanningModel& model, const LensPlanOptions& options) {
  options.Check();
  LensPlan plan;
  const std::vector<double> weights = ElementWeights(model);
  const int elements = static_cast<int>(weights.size());

  auto start = std::chrono::steady_clock::now();
  plan.genetic = PlanGenetic(model, options.genetic);
  plan.views = plan.genetic.views;
  plan.genetic_seconds = Seconds(start);

  start = std::chrono::steady_clock::now();
  const std::vector<ViewPose> candidates = CandidateViews(model, options.candidates);
  plan.candidates = static_cast<int>(candidates.size());
  const QualityMatrix q_candidates = BuildQualityMatrix(model, candidates);
  const QualityMatrix q_plan = BuildQualityMatrix(model, plan.views);
  const CoverSolution greedy = GreedyCover(MakeCoverProblem(q_candidates, weights));
  plan.greedy_views = static_cast<int>(greedy.views.size());
  for (int v : greedy.views) plan.greedy_plan.push_back(candidates[static_cast<std::size_t>(v)]);
  {
    std::vector<int> chosen(greedy.views);
    plan.greedy_complete = !chosen.empty() && q_candidates.CoveredCount(chosen) == elements;
  }
  plan.greedy_seconds = Seconds(start);

  // Impossible: a zero column of the matrix of every view considered.
  QualityMatrix q_all = q_candidates;
  q_all.rows.insert(q_all.rows.end(), q_plan.rows.begin(), q_plan.rows.end());
  plan.impossible = q_all.ZeroColumns();
  plan.uncovered = q_plan.ZeroColumns();

  start = std::chrono::steady_clock::now();
  if (!options.run_ilp) {
    plan.ilp_status = "not run";
  } else if (static_cast<int>(q_all.rows.size()) > options.ilp.max_views) {
    plan.ilp_status = "not solved: " + std::to_string(q_all.rows.size()) +
                      " views > ilp max_views " + std::to_string(options.ilp.max_views);
  } else {
    // Candidates first, then the GA's views: the ILP over both bounds the GA's plan.
    const std::optional<CoverSolution> ilp =
        IlpCover(MakeCoverProblem(q_all, weights), options.ilp);
    if (!ilp) {
      plan.ilp_status = "not solved: no views";
    } else {
      plan.ilp_status = ilp->status;
      if (ilp->complete) {
        plan.ilp_views = static_cast<int>(ilp->views.size());
        for (int v : ilp->views)
          plan.ilp_plan.push_back(v < plan.candidates
                                      ? candidates[static_cast<std::size_t>(v)]
                                      : plan.views[static_cast<std::size_t>(v - plan.candidates)]);
      }
    }
  }
  plan.ilp_seconds = Seconds(start);

  // Owner: the covering view with the finest mm/px at the element (eq. 4 at its depth).
  plan.owner.assign(static_cast<std::size_t>(elements), -1);
  std::vector<double> finest(static_cast<std::size_t>(elements),
                             std::numeric_limits<double>::infinity());
  for (int v = 0; v < static_cast<int>(plan.views.size()); ++v)
    for (int e : q_plan.rows[static_cast<std::size_t>(v)]) {
      const double h = (plan.views[static_cast<std::size_t>(v)].cam_from_lens *
                        model.elements()[static_cast<std::size_t>(e)].centre_in_lens)
                           .z();
      const double mm_per_px = model.sensor().MmPerPxAt(h);
      if (mm_per_px < finest[static_cast<std::size_t>(e)]) {
        finest[static_cast<std::size_t>(e)] = mm_per_px;
        plan.owner[static_cast<std::size_t>(e)] = v;
      }
    }
  return plan;
}

}  // namespace cadinspect
