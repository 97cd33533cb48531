#include "cadinspect/inspect/lens/view_planning.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/parallel.h"

namespace cadinspect {
namespace {

// A lens-like patch p(u, v), (u, v) in [-1, 1]^2, meshed with cells_u x cells_v grid
// cells (two triangles each, outer normal +z-ish); the elements are blocks of
// per_element x per_element cells, with area-weighted centre and normal.
struct TestLens {
  std::shared_ptr<const Mesh> mesh;
  std::vector<LensElement> elements;
};

TestLens MakeLens(const std::function<Eigen::Vector3d(double, double)>& p, int cells_u, int cells_v,
                  int per_element) {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Triangle> triangles;
  for (int j = 0; j <= cells_v; ++j)
    for (int i = 0; i <= cells_u; ++i)
      vertices.push_back(p(-1.0 + 2.0 * i / cells_u, -1.0 + 2.0 * j / cells_v).cast<float>());
  const auto vertex = [&](int i, int j) {
    return static_cast<std::uint32_t>(j * (cells_u + 1) + i);
  };
  const int elements_u = cells_u / per_element, elements_v = cells_v / per_element;
  std::vector<Eigen::Vector3d> centre(elements_u * elements_v, Eigen::Vector3d::Zero());
  std::vector<Eigen::Vector3d> normal(centre.size(), Eigen::Vector3d::Zero());
  std::vector<double> area(centre.size(), 0);
  for (int j = 0; j < cells_v; ++j)
    for (int i = 0; i < cells_u; ++i) {
      const Triangle t[2] = {{vertex(i, j), vertex(i + 1, j), vertex(i + 1, j + 1)},
                             {vertex(i, j), vertex(i + 1, j + 1), vertex(i, j + 1)}};
      const int e = std::min(j / per_element, elements_v - 1) * elements_u +
                    std::min(i / per_element, elements_u - 1);
      for (const Triangle& tri : t) {
        triangles.push_back(tri);
        const Eigen::Vector3d a = vertices[tri[0]].cast<double>(),
                              b = vertices[tri[1]].cast<double>(),
                              c = vertices[tri[2]].cast<double>();
        const Eigen::Vector3d cross = (b - a).cross(c - a);
        const double s = 0.5 * cross.norm();
        centre[e] += s * (a + b + c) / 3;
        normal[e] += 0.5 * cross;
        area[e] += s;
      }
    }
  TestLens lens;
  lens.mesh = std::make_shared<const Mesh>(Mesh::FromIndexed(vertices, triangles, "test lens"));
  for (std::size_t e = 0; e < centre.size(); ++e) {
    LensElement element;
    element.centre_in_lens = centre[e] / area[e];
    element.normal_in_lens = normal[e].normalized();
    element.area_mm2 = area[e];
    lens.elements.push_back(element);
  }
  return lens;
}

// The small lens of the tests: 200 x 120 mm, gently curved, 10 mm elements (240), and a
// sensor of 800 x 600 px whose resolution limit (0.12 mm/px at 645 mm) makes one view
// see about 96 x 72 mm: several views are needed.
LensSensor SmallSensor() {
  LensSensor s;
  s.width = 800;
  s.height = 600;
  return s;
}

LensPlanningModel SmallLensModel(const ConstraintOptions& options = {}) {
  const TestLens lens = MakeLens(
      [](double u, double v) {
        return Eigen::Vector3d(100 * u, 60 * v, 10 * (1 - u * u) + 6 * (1 - v * v));
      },
      40, 24, 2);
  return LensPlanningModel(lens.mesh, lens.elements,
                           std::vector<double>(lens.elements.size(), 0.12), SmallSensor(), options);
}

GeneticOptions SmallGenetic(std::uint64_t seed = 1) {
  GeneticOptions g;
  g.population = 30;
  g.generations = 40;
  g.seed = seed;
  return g;
}

std::vector<Viewpoint> Viewpoints(const std::vector<ViewPose>& views) {
  std::vector<Viewpoint> out;
  for (const ViewPose& v : views) out.push_back(v.viewpoint);
  return out;
}

// A flat 200 x 100 mm plate (area 20000 mm^2) for the hand cases.
LensPlanningModel Plate(double required, const LensSensor& sensor = {}) {
  const TestLens lens =
      MakeLens([](double u, double v) { return Eigen::Vector3d(100 * u, 50 * v, 0); }, 20, 10, 1);
  return LensPlanningModel(lens.mesh, lens.elements,
                           std::vector<double>(lens.elements.size(), required), sensor);
}

TEST(ViewPlanningTest, AdmissibleDepthHandCases) {
  // 0.1 mm/px with f = 25 mm, x_c = 0.00465 mm: h = 0.1 * 25 / 0.00465 = 537.63 mm.
  EXPECT_NEAR(AdmissibleDepthMm(Plate(0.1)), 537.634408602, 1e-6);
  // Coarse requirements: the sensor's far limit; too fine ones: its near limit.
  EXPECT_DOUBLE_EQ(AdmissibleDepthMm(Plate(1.0)), 650);
  EXPECT_DOUBLE_EQ(AdmissibleDepthMm(Plate(0.01)), 300);
}

TEST(ViewPlanningTest, MaxViewpointsEq5HandCase) {
  // At 0.1 mm/px one view sees 103.4 x 77.8 mm = 8044.52 mm^2; N = ceil(2 * 20000 /
  // 8044.52) = ceil(4.97) = 5.
  EXPECT_EQ(MaxViewpointsEq5(Plate(0.1)), 5);
  // At 650 mm (0.1209 mm/px): 125.01 x 94.06 mm = 11758.6 mm^2, N = ceil(3.40) = 4.
  EXPECT_EQ(MaxViewpointsEq5(Plate(1.0)), 4);
  // At 300 mm (0.0558 mm/px): 57.70 x 43.41 = 2504.8 mm^2, N = ceil(15.97) = 16.
  EXPECT_EQ(MaxViewpointsEq5(Plate(0.01)), 16);
}

TEST(ViewPlanningTest, BadOptionsNameTheField) {
  GeneticOptions g;
  g.population = 1;
  testing::ExpectInputErrorKey([&] { g.Check(); }, "population");
  g = {};
  g.mutation_rate = 2;
  testing::ExpectInputErrorKey([&] { g.Check(); }, "mutation_rate");
  g = {};
  g.elite = 60;
  testing::ExpectInputErrorKey([&] { g.Check(); }, "elite");
  g = {};
  g.w1 = -1;
  testing::ExpectInputErrorKey([&] { g.Check(); }, "w1");
  LensCandidateOptions c;
  c.candidate_depths = {};
  testing::ExpectInputErrorKey([&] { c.Check(); }, "candidate_depths");
  c = {};
  c.candidate_spacing_mm = 0;
  testing::ExpectInputErrorKey([&] { c.Check(); }, "candidate_spacing_mm");
  c = {};
  c.candidate_rotations = 0;
  testing::ExpectInputErrorKey([&] { c.Check(); }, "candidate_rotations");
  LensPlanOptions p;
  p.genetic.tournament = 0;
  testing::ExpectInputErrorKey([&] { p.Check(); }, "tournament");
}

TEST(ViewPlanningTest, PlanCoversTheSmallLens) {
  const LensPlanningModel model = SmallLensModel();
  LensPlanOptions options;
  options.genetic = SmallGenetic();
  const LensPlan plan = PlanLensViews(model, options);
  const int elements = static_cast<int>(model.elements().size());
  std::cout << "small lens: N " << plan.genetic.control_genes << ", GA " << plan.views.size()
            << " (before drop " << plan.genetic.views_before_drop << ", repaired "
            << plan.genetic.views_repaired << "), greedy " << plan.greedy_views << ", ILP "
            << plan.ilp_views << " (" << plan.ilp_status << "), candidates " << plan.candidates
            << ", evaluations " << plan.genetic.view_evaluations << "; s: " << plan.genetic_seconds
            << " " << plan.greedy_seconds << " " << plan.ilp_seconds << "\n";
  EXPECT_TRUE(plan.impossible.empty());
  EXPECT_TRUE(plan.uncovered.empty());
  EXPECT_DOUBLE_EQ(plan.genetic.obj2, 1.0);
  EXPECT_GE(plan.views.size(), 3u);
  EXPECT_TRUE(plan.greedy_complete);
  EXPECT_EQ(static_cast<int>(plan.greedy_plan.size()), plan.greedy_views);
  ASSERT_EQ(plan.ilp_status, "optimal");
  ASSERT_GT(plan.ilp_views, 0);
  EXPECT_GE(static_cast<int>(plan.views.size()), plan.ilp_views);
  EXPECT_LE(static_cast<int>(plan.views.size()), plan.ilp_views + 3);
  EXPECT_GE(plan.greedy_views, plan.ilp_views);
  // The ILP's views cover every element, checked on their own quality matrix.
  ASSERT_EQ(static_cast<int>(plan.ilp_plan.size()), plan.ilp_views);
  EXPECT_TRUE(BuildQualityMatrix(model, plan.ilp_plan).ZeroColumns().empty());
  EXPECT_TRUE(BuildQualityMatrix(model, plan.greedy_plan).ZeroColumns().empty());
  // Each element's owner covers it with the finest resolution among the plan's views.
  const QualityMatrix q = BuildQualityMatrix(model, plan.views);
  ASSERT_EQ(static_cast<int>(plan.owner.size()), elements);
  for (int e = 0; e < elements; ++e) {
    const int owner = plan.owner[e];
    ASSERT_GE(owner, 0);
    const auto& row = q.rows[owner];
    EXPECT_TRUE(std::binary_search(row.begin(), row.end(), e));
    const double h = (plan.views[owner].cam_from_lens * model.elements()[e].centre_in_lens).z();
    for (int v = 0; v < static_cast<int>(plan.views.size()); ++v) {
      if (std::binary_search(q.rows[v].begin(), q.rows[v].end(), e)) {
        EXPECT_LE(h, (plan.views[v].cam_from_lens * model.elements()[e].centre_in_lens).z() + 1e-9);
      }
    }
  }
  EXPECT_EQ(plan.genetic.best_fitness.size(), 41u);
  for (std::size_t g = 1; g < plan.genetic.best_fitness.size(); ++g)
    EXPECT_LE(plan.genetic.best_fitness[g], plan.genetic.best_fitness[g - 1] + 1e-12) << "elitism";
}

TEST(ViewPlanningTest, GeneticIsDeterministicForASeed) {
  const LensPlanningModel model = SmallLensModel();
  const GeneticResult a = PlanGenetic(model, SmallGenetic(5));
  const GeneticResult b = PlanGenetic(model, SmallGenetic(5));
  EXPECT_EQ(Viewpoints(a.views), Viewpoints(b.views));
  EXPECT_EQ(a.best_fitness, b.best_fitness);
  EXPECT_EQ(a.view_evaluations, b.view_evaluations);
  const GeneticResult c = PlanGenetic(model, SmallGenetic(6));
  EXPECT_NE(Viewpoints(a.views), Viewpoints(c.views));
  EXPECT_DOUBLE_EQ(c.obj2, 1.0);
  // The cache: without the finishing steps, far fewer rows than the genes of the 41
  // populations evaluated.
  GeneticOptions bare = SmallGenetic(5);
  bare.repair_coverage = false;
  bare.drop_redundant = false;
  const GeneticResult d = PlanGenetic(model, bare);
  EXPECT_GT(d.view_evaluations, 0);
  EXPECT_LT(d.view_evaluations, 30LL * d.control_genes * 41 / 3);
  // The same GA generations: the finishing steps only come after them.
  EXPECT_EQ(d.best_fitness, a.best_fitness);
}

TEST(ViewPlanningTest, GeneticDoesNotDependOnTheThreadCount) {
  const LensPlanningModel model = SmallLensModel();
  const GeneticResult all = PlanGenetic(model, SmallGenetic(9));
  GeneticResult one;
  {
    const ThreadLimit limit(1);
    one = PlanGenetic(model, SmallGenetic(9));
  }
  EXPECT_EQ(Viewpoints(all.views), Viewpoints(one.views));
  EXPECT_EQ(all.best_fitness, one.best_fitness);
}

TEST(ViewPlanningTest, FitnessTradeOff) {
  const LensPlanningModel model = SmallLensModel();
  GeneticOptions balanced = SmallGenetic();
  balanced.repair_coverage = false;
  balanced.drop_redundant = false;
  GeneticOptions views_only = balanced;
  views_only.w2 = 0;  // only OBJ1 counts: no viewpoint is the best plan
  const GeneticResult with_coverage = PlanGenetic(model, balanced);
  const GeneticResult without = PlanGenetic(model, views_only);
  EXPECT_LT(without.views.size(), with_coverage.views.size());
  EXPECT_LE(without.views.size(), 1u);
  EXPECT_GT(with_coverage.obj2, 0.9);
}

TEST(ViewPlanningTest, DropRedundantNeverLowersCoverage) {
  const LensPlanningModel model = SmallLensModel();
  for (std::uint64_t seed : {1, 2, 3}) {
    // Without the repair: the paper's best chromosome, then dropping alone.
    GeneticOptions keep = SmallGenetic(seed);
    keep.generations = 15;
    keep.repair_coverage = false;
    keep.drop_redundant = false;
    GeneticOptions drop = keep;
    drop.drop_redundant = true;
    const GeneticResult kept = PlanGenetic(model, keep);
    const GeneticResult dropped = PlanGenetic(model, drop);
    EXPECT_EQ(kept.views_before_drop, dropped.views_before_drop);
    EXPECT_EQ(static_cast<int>(kept.views.size()), kept.views_before_drop);
    EXPECT_LE(dropped.views.size(), kept.views.size());
    // Dropping keeps the coverage; the reduction steps may move views and gain some.
    EXPECT_GE(dropped.obj2, kept.obj2);
    EXPECT_GE(BuildQualityMatrix(model, dropped.views).CoveredCount(),
              BuildQualityMatrix(model, kept.views).CoveredCount());
    // With the repair (the default): complete either way, never more views.
    keep.repair_coverage = drop.repair_coverage = true;
    const GeneticResult repaired = PlanGenetic(model, keep);
    const GeneticResult finished = PlanGenetic(model, drop);
    EXPECT_DOUBLE_EQ(repaired.obj2, 1.0);
    EXPECT_DOUBLE_EQ(finished.obj2, 1.0);
    EXPECT_LE(finished.views.size(), repaired.views.size());
  }
}

TEST(ViewPlanningTest, CandidatesAreOnElementNormals) {
  const LensPlanningModel model = SmallLensModel();
  LensCandidateOptions options;
  options.candidate_spacing_mm = 20;
  options.candidate_depths = {1.0};
  options.candidate_rotations = 2;
  const std::vector<ViewPose> candidates = CandidateViews(model, options);
  // 200 x 120 mm on a 20 mm grid: 10 x 6 cells, each with one element, two rotations.
  EXPECT_EQ(candidates.size(), 120u);
  for (const ViewPose& c : candidates) {
    EXPECT_NEAR(c.aim_distance_mm, AdmissibleDepthMm(model), 1.0);
    const Eigen::Vector3d axis = c.cam_from_lens.rotation().row(2).transpose();
    EXPECT_GT(-axis.dot(model.elements()[c.aim_element].normal_in_lens), 0.999);
  }
}

// The real-lens figures (not a test): a 320 x 150 mm freeform lens with ~760 elements of
// 8 mm, 0.174 mm/px required everywhere, default options. Run with
// --gtest_also_run_disabled_tests --gtest_filter='*RealLens*'.
TEST(ViewPlanningTest, DISABLED_RealLensFigures) {
  const TestLens lens = MakeLens(
      [](double u, double v) {
        return Eigen::Vector3d(
            160 * u, 75 * v * (1 - 0.25 * std::pow(u, 6)),
            18 * (1 - v * v) + 22 * (1 - u * u) - 70 * std::pow(std::max(0.0, u), 3));
      },
      160, 76, 4);
  const LensPlanningModel model(lens.mesh, lens.elements,
                                std::vector<double>(lens.elements.size(), 0.174), {});
  for (std::uint64_t seed : {1, 2, 3, 4, 5, 6}) {
    LensPlanOptions options;
    options.genetic.seed = seed;
    const auto start = std::chrono::steady_clock::now();
    const LensPlan plan = PlanLensViews(model, options);
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "real lens seed " << seed << ": " << model.elements().size() << " elements, area "
              << model.lens_area_mm2() << " mm^2, N " << plan.genetic.control_genes << "; GA "
              << plan.views.size() << " views (best chromosome " << plan.genetic.views_before_drop
              << ", repaired " << plan.genetic.views_repaired << ", obj2 " << plan.genetic.obj2
              << ", evaluations " << plan.genetic.view_evaluations << "), greedy "
              << plan.greedy_views << (plan.greedy_complete ? "" : " incomplete") << ", ILP "
              << plan.ilp_views << " (" << plan.ilp_status << "), candidates " << plan.candidates
              << ", impossible " << plan.impossible.size() << "; seconds GA "
              << plan.genetic_seconds << ", greedy " << plan.greedy_seconds << ", ILP "
              << plan.ilp_seconds << ", total " << total << "\n";
  }
}

}  // namespace
}  // namespace cadinspect
