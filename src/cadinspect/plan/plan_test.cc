#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/plan/plan_json.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/testing/scenes.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

using testing::MakeScene;
using testing::PlacedMesh;

Rigid3 At(double x, double y, double z) { return Rigid3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(x, y, z)); }

// A 300 x 300 plate (context), a 30 mm cube element at the origin, and a tall wall
// (context) 25 mm from it on the +x side: 10 mm thick, 200 mm wide, 120 mm high.
Assembly WallScene() {
  Assembly a = MakeScene({{MakeBox({300, 300, 10}, {-150, -150, -10}), Rigid3()},
                          {MakeBox({30, 30, 30}, {-15, -15, 0}), Rigid3()},
                          {MakeBox({10, 200, 120}, {40, -100, 0}), Rigid3()}});
  a.parts[1].inspect = true;
  return a;
}

Camera PlanCamera() { return DefaultInspectionCamera(); }

TEST(CandidatesTest, EvenlyOnTheSphereLookingAtTheCentre) {
  const Assembly a = WallScene();
  const Raycaster raycaster(a);
  CandidateOptions options;
  options.radius_mm = 400;
  const std::vector<Candidate> c = MakeCandidates(a, raycaster, 1, PlanCamera(), options);
  // Colatitudes 0, 10, ..., 70: one candidate at the pole, 24 longitudes on the others.
  ASSERT_EQ(c.size(), 1u + 7u * 24u);
  const Eigen::Vector3d centre = ElementCentre(a, 1);
  EXPECT_NEAR(centre.z(), 15, 1e-9);
  for (const Candidate& k : c) {
    EXPECT_NEAR((k.eye_in_world - centre).norm(), 400, 1e-6);
    const double colatitude = std::acos((k.eye_in_world - centre).normalized().z()) * 180 / std::numbers::pi;
    EXPECT_NEAR(colatitude, k.colatitude_deg, 1e-6);
    Eigen::Vector2d pixel;
    ASSERT_TRUE(PlanCamera().Project(k.cam_from_world * centre, &pixel));
    EXPECT_NEAR(pixel.x(), PlanCamera().cx(), 1e-6);
    EXPECT_NEAR(pixel.y(), PlanCamera().cy(), 1e-6);
  }
}

TEST(CandidatesTest, TheWallBlocksTheViewsBehindIt) {
  const Assembly a = WallScene();
  const Raycaster raycaster(a);
  CandidateOptions options;
  options.radius_mm = 400;
  options.colatitude_min_deg = 60;
  options.colatitude_max_deg = 80;
  int blocked = 0, open_side_blocked = 0;
  for (const Candidate& k : MakeCandidates(a, raycaster, 1, PlanCamera(), options)) {
    const double x = k.eye_in_world.x();
    if (!k.accessible) {
      ++blocked;
      EXPECT_EQ(k.blocked_by, "line of sight cut by part2") << k.longitude_deg << " " << k.colatitude_deg;
      if (x < 0) ++open_side_blocked;
    }
    // Low and straight behind the wall: the wall is in the way.
    if (k.longitude_deg == 0 && k.colatitude_deg >= 70) {
      EXPECT_FALSE(k.accessible);
    }
    if (k.longitude_deg == 180) {
      EXPECT_TRUE(k.accessible);
    }
  }
  EXPECT_GT(blocked, 0);
  EXPECT_EQ(open_side_blocked, 0);
}

TEST(CandidatesTest, ACameraInsideAPartIsNotAccessible) {
  // The element sits in a closed 1 m box; every candidate is inside it.
  Assembly a = MakeScene({{MakeCenteredBox({1000, 1000, 1000}), Rigid3()},
                          {MakeCenteredBox({20, 20, 20}), At(300, 0, 0)}});
  a.parts[1].inspect = true;
  const Raycaster raycaster(a);
  CandidateOptions options;
  options.radius_mm = 100;
  for (const Candidate& k : MakeCandidates(a, raycaster, 1, PlanCamera(), options)) {
    EXPECT_FALSE(k.accessible);
    EXPECT_EQ(k.blocked_by, "inside part0");
  }
  EXPECT_TRUE(IsInsideGeometry(raycaster, Eigen::Vector3d(0, 0, 0)));
  EXPECT_FALSE(IsInsideGeometry(raycaster, Eigen::Vector3d(0, 0, 600)));
}

TEST(CandidatesTest, BadOptionsNameTheField) {
  CandidateOptions options;
  options.longitude_step_deg = 0;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("longitude"), std::string::npos);
  }
}

// The paper's table 10: views ordered by f_score. Here, with the tall wall next to the
// element: a grazing view over the wall's top < an oblique, low view from the open
// side < a clear view from the open side; and the best candidate does not look past
// the wall.
TEST(ViewScoringTest, GrazingObliqueClearOrderNextToATallPart) {
  const Assembly a = WallScene();
  PlanOptions options;
  options.candidates.radius_mm = 400;
  const PlanResult plan = PlanInspection(a, PlanCamera(), options);
  ASSERT_EQ(plan.elements.size(), 1u);
  const ElementPlan& element = plan.elements[0];
  ASSERT_TRUE(element.inspectable);
  auto score_at = [&](double longitude, double colatitude) {
    for (const ScoredCandidate& s : element.candidates)
      if (s.candidate.longitude_deg == longitude && s.candidate.colatitude_deg == colatitude) {
        EXPECT_TRUE(s.candidate.accessible) << longitude << " " << colatitude << " " << s.candidate.blocked_by;
        return s.score.f_score;
      }
    ADD_FAILURE() << "no candidate at " << longitude << ", " << colatitude;
    return -1.0;
  };
  // Over the wall's top (the steepest the wall lets through): the wall hides the cube's
  // near side and its top edge runs along the cube's, making most edgelets parasitic.
  const double grazing = score_at(0, 20);
  const double oblique = score_at(180, 70);  // open side, low: the top face foreshortened
  const double clear = score_at(180, 50);    // open side, well above
  EXPECT_LT(grazing, oblique);
  EXPECT_LT(oblique, clear);
  const Candidate& best = element.candidates[static_cast<std::size_t>(element.best_candidate)].candidate;
  EXPECT_LT(best.eye_in_world.x(), 0.0) << "the best view looks past the wall: longitude " << best.longitude_deg
                                        << ", colatitude " << best.colatitude_deg;
  // Normalised figures: the best of each is 1 over the inspectable candidates.
  double max_v = 0, max_p = 0;
  for (const ScoredCandidate& s : element.candidates)
    if (s.candidate.accessible && s.figures.inspectable) {
      max_v = std::max(max_v, s.score.f_visibility);
      max_p = std::max(max_p, s.score.f_parasite);
    }
  EXPECT_DOUBLE_EQ(max_v, 1.0);
  EXPECT_DOUBLE_EQ(max_p, 1.0);
}

TEST(ViewScoringTest, VisibilityCountsTheElementsPixels) {
  // Straight down onto a 30 x 30 mm top face from 400 mm: (30 * f / 370)^2 pixels.
  const Assembly a = WallScene();
  const Raycaster raycaster(a);
  ViewScoreOptions options;
  options.max_visibility_rays = 100000;  // every pixel
  const ViewEvaluator evaluator(a, raycaster, options);
  const Camera camera = PlanCamera();
  const Rigid3 pose = Rigid3::LookAt({0, 0, 400}, {0, 0, 0}, {0, 1, 0});
  const ViewFigures f = evaluator.Evaluate(1, camera, pose);
  const double side = 30 * camera.fx() / 370.0;
  EXPECT_NEAR(f.visibility_px, side * side, 0.03 * side * side);
  EXPECT_TRUE(f.inspectable);
  // Sampled (the default ray budget) within a few per cent.
  const ViewEvaluator sampled(a, raycaster, ViewScoreOptions{});
  EXPECT_NEAR(sampled.Evaluate(1, camera, pose).visibility_px, f.visibility_px, 0.06 * f.visibility_px);
}

TEST(SetCoverTest, GreedyMeetsDemandsAndTheIlpFindsTheOptimum) {
  // The classic case where greedy is not optimal: elements 0..5; views A = {0,1,2},
  // B = {3,4,5} (optimum 2) and C = {0,1,3,4}, which greedy takes first.
  CoverProblem p;
  p.views = 3;
  p.elements = 6;
  p.serves = {{{0, 1}, {1, 1}, {2, 1}}, {{3, 1}, {4, 1}, {5, 1}}, {{0, 1}, {1, 1}, {3, 1}, {4, 1}}};
  p.demand.assign(6, 1);
  const CoverSolution greedy = GreedyCover(p);
  EXPECT_TRUE(greedy.complete);
  EXPECT_EQ(greedy.views, (std::vector<int>{2, 0, 1}));
  const auto ilp = IlpCover(p);
  ASSERT_TRUE(ilp);
  EXPECT_EQ(ilp->status, "optimal");
  EXPECT_EQ(ilp->views, (std::vector<int>{0, 1}));
  // Demand 2 on element 0: only A and C serve it.
  p.demand[0] = 2;
  const auto ilp2 = IlpCover(p);
  ASSERT_TRUE(ilp2);
  EXPECT_EQ(ilp2->views.size(), 3u);
  // Too large for the ILP option: not run.
  IlpOptions small;
  small.max_views = 2;
  EXPECT_FALSE(IlpCover(p, small));
}

TEST(PathTest, TwoOptUntanglesACrossing) {
  // Four corners of a square far above an empty scene... with a tiny part far away so
  // that the scene has bounds.
  const Assembly a = MakeScene({{MakeCenteredBox({1, 1, 1}), At(0, 0, -1000)}});
  const Raycaster raycaster(a);
  PathOptions options;
  options.closed = true;
  const std::vector<Eigen::Vector3d> corners = {{0, 0, 0}, {100, 100, 0}, {100, 0, 0}, {0, 100, 0}};
  const PathResult path = PlanPath(raycaster, corners, options);
  EXPECT_NEAR(path.length_mm, 400, 1e-6);  // the square's perimeter, no crossing
  EXPECT_EQ(path.order.front(), 0);
  EXPECT_NEAR(path.cycle_time_s, 400 / 250.0 + 4 * options.dwell_s, 1e-9);
}

TEST(PathTest, LegsThroughTheAssemblyGoOverIt) {
  const Assembly a = MakeScene({{MakeCenteredBox({100, 100, 100}), Rigid3()}});
  const Raycaster raycaster(a);
  PathOptions options;
  options.safe_height_mm = 50;
  // Through the box: up 100 to z = 100, across 400, down 100.
  EXPECT_NEAR(LegLength(raycaster, {-200, 0, 0}, {200, 0, 0}, options), 600, 1e-6);
  // Above it: straight.
  EXPECT_NEAR(LegLength(raycaster, {-200, 0, 80}, {200, 0, 80}, options), 400, 1e-6);
}

TEST(PlannerTest, TheSampleAssemblyGetsKViewsPerElementFromFewViews) {
  SampleAssemblyOptions sample;
  sample.seed = 1;
  const Assembly a = MakeSampleAssembly(sample);
  PlanOptions options;
  const PlanResult plan = PlanInspection(a, PlanCamera(), options);
  ASSERT_EQ(plan.elements.size(), a.InspectedPartIndices().size());
  EXPECT_TRUE(plan.complete);
  int demand = 0;
  for (const ElementPlan& e : plan.elements) {
    EXPECT_TRUE(e.inspectable) << e.name << ": " << e.reason;
    EXPECT_EQ(e.demand, options.views_per_element) << e.name;
    EXPECT_GE(static_cast<int>(e.views.size()), e.demand) << e.name;
    demand += e.demand;
  }
  // Views are shared: fewer than one per element and demand.
  EXPECT_LT(static_cast<int>(plan.views.size()), demand);
  ASSERT_TRUE(plan.ilp_views);
  EXPECT_LE(*plan.ilp_views, plan.greedy_views);
  EXPECT_EQ(plan.ToViewSet().views.size(), plan.views.size());
  // Deterministic.
  const PlanResult again = PlanInspection(a, PlanCamera(), options);
  ASSERT_EQ(again.views.size(), plan.views.size());
  for (std::size_t v = 0; v < plan.views.size(); ++v)
    EXPECT_TRUE(again.views[v].cam_from_world.matrix() == plan.views[v].cam_from_world.matrix());
}

TEST(PlannerTest, AnElementWithNoEdgesLeftIsNotInspectable) {
  // An element entirely inside a closed context box is hidden from every candidate
  // (which are themselves outside the box).
  Assembly a = MakeScene({{MakeCenteredBox({200, 200, 200}), Rigid3()}, {MakeCenteredBox({20, 20, 20}), Rigid3()}});
  a.parts[1].inspect = true;
  PlanOptions options;
  options.candidates.radius_mm = 400;
  const PlanResult plan = PlanInspection(a, PlanCamera(), options);
  ASSERT_EQ(plan.elements.size(), 1u);
  EXPECT_FALSE(plan.elements[0].inspectable);
  EXPECT_FALSE(plan.elements[0].reason.empty());
  EXPECT_TRUE(plan.views.empty());
}

TEST(PlanJsonTest, ViewsRoundTripAndBadInputNamesTheKey) {
  SampleAssemblyOptions sample;
  sample.seed = 2;
  sample.elements = 4;
  const Assembly a = MakeSampleAssembly(sample);
  const PlanOptions options;
  const PlanResult plan = PlanInspection(a, PlanCamera(), options);
  ASSERT_FALSE(plan.views.empty());
  const Json json = PlanToJson(plan, options);
  EXPECT_EQ(json["format"], kPlanFormat);
  EXPECT_EQ(json["views"].size(), plan.views.size());
  EXPECT_EQ(json["elements"].size(), plan.elements.size());
  EXPECT_EQ(json["path"]["order"].size(), plan.views.size());
  const ViewSet views = ParsePlanViews(JsonNode::Parse(json.dump(), "plan.json"));
  ASSERT_EQ(views.views.size(), plan.views.size());
  const Camera& camera = views.cameras.at("inspection");
  EXPECT_EQ(camera.width(), PlanCamera().width());
  EXPECT_DOUBLE_EQ(camera.fx(), PlanCamera().fx());
  for (std::size_t v = 0; v < plan.views.size(); ++v) {
    EXPECT_EQ(views.views[v].id, plan.views[v].id);
    EXPECT_EQ(views.views[v].image, "images/" + plan.views[v].id + ".png");
    EXPECT_TRUE(views.views[v].cam_from_world.matrix().isApprox(plan.views[v].cam_from_world.matrix(), 1e-9));
  }
  // Every element served by a view lists that view.
  for (const auto& [name, element] : json["elements"].items())
    for (const auto& id : element["views"]) {
      bool listed = false;
      for (const auto& view : json["views"])
        if (view["id"] == id)
          for (const auto& s : view["serves"]) listed |= s["element"] == name;
      EXPECT_TRUE(listed) << name << " " << id;
    }
  auto error_of = [](const Json& j) {
    try {
      ParsePlanViews(JsonNode::Parse(j.dump(), "plan.json"));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  Json bad = json;
  bad["format"] = "cadinspect.views/1";
  EXPECT_NE(error_of(bad).find("format"), std::string::npos) << error_of(bad);
  bad = json;
  bad["views"][0]["id"] = "../x";
  EXPECT_NE(error_of(bad).find("views[0].id"), std::string::npos) << error_of(bad);
  bad = json;
  bad["views"][1]["id"] = json["views"][0]["id"];
  EXPECT_NE(error_of(bad).find("unique"), std::string::npos) << error_of(bad);
  bad = json;
  bad["views"][0]["cam_from_world"][0] = 2.0;
  EXPECT_NE(error_of(bad).find("cam_from_world"), std::string::npos) << error_of(bad);
}

}  // namespace
}  // namespace cadinspect
