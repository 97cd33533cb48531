// Edgelet matching, context filtering and Shape Context on cases with known answers.
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <numeric>
#include <random>

#include "cadinspect/compare/edgelet_matching.h"
#include "cadinspect/compare/image_edges.h"
#include "cadinspect/compare/shape_context.h"
#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"

namespace cadinspect {
namespace {

std::vector<Eigen::Vector2d> Outline(int n, double sx, double sy, const Eigen::Vector2d& offset) {
  // An L-shaped outline sampled evenly.
  std::vector<Eigen::Vector2d> corners = {{0, 0}, {sx, 0}, {sx, sy * 0.3}, {sx * 0.3, sy * 0.3}, {sx * 0.3, sy}, {0, sy}};
  std::vector<Eigen::Vector2d> points;
  for (int i = 0; i < n; ++i) {
    const double t = 6.0 * i / n;
    const int k = static_cast<int>(t);
    const double f = t - k;
    points.push_back(offset + (1 - f) * corners[k] + f * corners[(k + 1) % 6]);
  }
  return points;
}

TEST(ShapeContextTest, IdenticalAndTranslatedShapesAreSimilar) {
  const auto a = Outline(80, 100, 60, {0, 0});
  EXPECT_NEAR(CompareShapes(a, a).similarity, 1.0, 1e-12);
  EXPECT_NEAR(CompareShapes(a, Outline(80, 100, 60, {37, -12})).similarity, 1.0, 0.01);  // bin-boundary rounding
  // 70 % of the outline is still the same shape (counting what is missing is the
  // matched ratio's job, not the similarity's).
  std::vector<Eigen::Vector2d> most(a.begin(), a.begin() + 56);
  EXPECT_GT(CompareShapes(a, most).similarity, 0.8);
}

TEST(ShapeContextTest, DifferentShapesAreNot) {
  const auto a = Outline(80, 100, 60, {0, 0});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 100);
  std::vector<Eigen::Vector2d> scatter;
  for (int i = 0; i < 80; ++i) scatter.emplace_back(u(rng), u(rng));
  EXPECT_LT(CompareShapes(a, scatter).similarity, 0.7);
  std::vector<Eigen::Vector2d> line;
  for (int i = 0; i < 80; ++i) line.emplace_back(i * 1.2, 0.0);
  EXPECT_LT(CompareShapes(a, line).similarity, 0.6);
  EXPECT_EQ(CompareShapes(a, {{0, 0}, {1, 1}}).similarity, 0.0);  // too few points
}

TEST(ShapeContextTest, IndependentOfPointOrder) {
  auto a = Outline(60, 100, 60, {0, 0});
  auto b = Outline(50, 90, 70, {5, 5});
  const double s = CompareShapes(a, b).similarity;
  std::mt19937 rng(5);
  std::shuffle(b.begin(), b.end(), rng);
  EXPECT_NEAR(CompareShapes(a, b).similarity, s, 1e-12);
}

TEST(AssignmentTest, EqualsBruteForceOnSmallCases) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + trial % 5, columns = rows + trial % 3;
    std::vector<double> cost(static_cast<std::size_t>(rows * columns));
    for (auto& c : cost) c = u(rng);
    const auto assignment = SolveAssignment(cost, rows, columns);
    double solved = 0;
    std::vector<int> used;
    for (int r = 0; r < rows; ++r) {
      solved += cost[static_cast<std::size_t>(r * columns + assignment[static_cast<std::size_t>(r)])];
      used.push_back(assignment[static_cast<std::size_t>(r)]);
    }
    std::sort(used.begin(), used.end());
    EXPECT_EQ(std::unique(used.begin(), used.end()), used.end()) << "columns used once";
    std::vector<int> perm(static_cast<std::size_t>(columns));
    std::iota(perm.begin(), perm.end(), 0);
    double best = 1e9;
    do {
      double total = 0;
      for (int r = 0; r < rows; ++r) total += cost[static_cast<std::size_t>(r * columns + perm[static_cast<std::size_t>(r)])];
      best = std::min(best, total);
    } while (std::next_permutation(perm.begin(), perm.end()));
    EXPECT_NEAR(solved, best, 1e-12);
  }
}

TEST(MatchingTest, FindsTheStepEdgeAtSubPixelAccuracyAndChecksOrientation) {
  // A vertical step edge between x = 50 and x = 51 (the edge at x = 50.5), blurred.
  cv::Mat image(100, 100, CV_8U, cv::Scalar(60));
  image.colRange(51, 100).setTo(200);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.0);
  const ImageEdges edges = DetectEdges(image);
  MatchOptions options;
  ProjectedEdgelet e;
  e.pixel = {47.0, 40.0};
  e.normal = {1.0, 0.0};
  e.in_image = true;
  EdgeMatch m = MatchAlongNormal(edges, e, options);
  ASSERT_TRUE(m.found);
  EXPECT_NEAR(m.offset_px, 3.5, 0.3);
  EXPECT_NEAR(m.weight, std::exp(-0.5 * m.offset_px * m.offset_px / 9.0), 1e-12);
  e.normal = {-1.0, 0.0};  // the other way along the same line
  m = MatchAlongNormal(edges, e, options);
  ASSERT_TRUE(m.found);
  EXPECT_NEAR(m.offset_px, -3.5, 0.3);
  // An edgelet whose search line runs along the edge (normal (0, 1)) sees no edge of
  // its orientation.
  e.pixel = {50.5, 40.0};
  e.normal = {0.0, 1.0};
  EXPECT_FALSE(MatchAlongNormal(edges, e, options).found);
  // Beyond the search line: nothing.
  e.pixel = {30.0, 40.0};
  e.normal = {1.0, 0.0};
  EXPECT_FALSE(MatchAlongNormal(edges, e, options).found);
}

// The sample assembly seen from `count` orbit views, 640 x 480.
struct OrbitScene {
  explicit OrbitScene(int count) : views(MakeOrbitViews(assembly, camera, Orbit(count))) {}
  static OrbitOptions Orbit(int count) {
    OrbitOptions orbit;
    orbit.count = count;
    return orbit;
  }
  Assembly assembly = MakeSampleAssembly({});
  Raycaster raycaster{assembly};
  Camera camera = Camera::Pinhole(640, 480, 900, 900, 319.5, 239.5);
  ViewSet views;
};

TEST(FilterTest, SparseRaysGiveTheSameAnswerAsDenseContextImages) {
  const OrbitScene scene(3);
  const Assembly& assembly = scene.assembly;
  const Raycaster& raycaster = scene.raycaster;
  const Camera& camera = scene.camera;
  const ViewSet& views = scene.views;
  FilterOptions filter;
  const double half_length = 12;
  int parasitic = 0, hidden = 0, considered = 0;
  for (const View& view : views.views) {
    for (int part : assembly.InspectedPartIndices()) {
      const Part& p = assembly.parts[static_cast<std::size_t>(part)];
      const EdgeletModel model = ComputeEdgeletModel(*p.mesh);
      const auto projected = ProjectEdgelets(model.static_edgelets, p.world_from_part, camera, view.cam_from_world, filter);
      const auto sparse = FilterEdgelets(raycaster, camera, view.cam_from_world, part, projected, half_length, filter);
      RenderOptions context;
      context.hidden_parts = {part};
      context.shaded = false;
      context.triangle_id = false;
      const RenderBuffers buffers = Render(raycaster, camera, view.cam_from_world, context);
      const auto dense = FilterEdgeletsDense(raycaster, camera, view.cam_from_world, part, projected, buffers, half_length, filter);
      ASSERT_EQ(sparse.size(), dense.size());
      for (std::size_t i = 0; i < sparse.size(); ++i) {
        ASSERT_EQ(sparse[i], dense[i]) << p.name << " edgelet " << i << " in " << view.id;
        parasitic += sparse[i] == EdgeletStatus::kParasitic;
        hidden += sparse[i] == EdgeletStatus::kHidden;
        considered += sparse[i] == EdgeletStatus::kConsidered;
      }
    }
  }
  // All three outcomes occur, so the comparison is not vacuous.
  EXPECT_GT(parasitic, 50);
  EXPECT_GT(hidden, 50);
  EXPECT_GT(considered, 500);
}

// A sampler that keeps its samples answers as the rays do, casts each pixel once, and
// gives the filters the same answer at every placement of a pose search as casting
// the search lines afresh.
TEST(ContextSamplerTest, KeptSamplesEqualFreshRaysAndAreCastOnce) {
  const OrbitScene scene(2);
  const int part = scene.assembly.InspectedPartIndices().front();
  const Part& p = scene.assembly.parts[static_cast<std::size_t>(part)];
  const EdgeletModel model = ComputeEdgeletModel(*p.mesh);
  FilterOptions filter;
  std::mt19937 random(5);
  for (const View& view : scene.views.views) {
    const ContextSampler kept(scene.raycaster, scene.camera, view.cam_from_world, part);
    // A block of pixels, then the same block shuffled (answered from the kept samples).
    std::vector<Eigen::Vector2i> pixels;
    for (int y = 200; y < 260; ++y)
      for (int x = 280; x < 360; ++x) pixels.emplace_back(x, y);
    std::vector<ContextSample> first, again;
    kept.Sample(pixels, &first);
    EXPECT_EQ(kept.rays_cast(), pixels.size());
    std::shuffle(pixels.begin(), pixels.end(), random);
    kept.Sample(pixels, &again);
    EXPECT_EQ(kept.rays_cast(), std::size_t{80 * 60}) << "nothing cast twice";
    // Against the rays themselves, cast here (the element hidden).
    const Rigid3 world_from_cam = view.cam_from_world.Inverse();
    std::vector<Ray3> rays;
    for (const auto& px : pixels) rays.push_back(PixelRay(scene.camera, world_from_cam, scene.raycaster, px));
    RayQuery query;
    query.hidden_parts = {part};
    const std::vector<RayHit> hits = scene.raycaster.Cast(rays, query);
    int on_context = 0;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      ASSERT_EQ(again[i].part, hits[i].part) << pixels[i].transpose();
      if (!hits[i].hit()) continue;
      ++on_context;
      const Eigen::Vector3d point = rays[i].origin + static_cast<double>(hits[i].distance) * rays[i].direction.normalized();
      EXPECT_NEAR(again[i].depth, (view.cam_from_world * point).z(), 1e-3);
      EXPECT_NEAR(std::abs(again[i].normal.dot(hits[i].normal_in_world)), 1.0, 1e-6);
      EXPECT_LE(again[i].normal.dot(rays[i].direction.cast<float>()), 0.0f) << "turned to face the scene.camera";
    }
    EXPECT_GT(on_context, 100);
    // The filter at placements of a pose search, with and without the kept samples.
    const std::size_t before = kept.rays_cast();
    std::size_t lines = 0;
    for (int k = 0; k < 6; ++k) {
      const Rigid3 moved = Rigid3::Translation({0.3 * k, -0.2 * k, 0.1 * k}) *
                           Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), 0.002 * k);
      const auto projected =
          ProjectEdgelets(model.static_edgelets, moved * p.world_from_part, scene.camera, view.cam_from_world, filter);
      const auto fresh = FilterEdgeletsAtPose(scene.raycaster, scene.camera, view.cam_from_world, part, moved, projected, 4, filter);
      const auto with_kept =
          FilterEdgeletsAtPose(scene.raycaster, scene.camera, view.cam_from_world, part, moved, projected, 4, filter, &kept);
      ASSERT_EQ(fresh, with_kept) << "placement " << k << " in " << view.id;
      if (k == 0) {
        EXPECT_EQ(FilterEdgelets(scene.raycaster, scene.camera, view.cam_from_world, part, projected, 4, filter, &kept), fresh);
      }
      for (EdgeletStatus s : fresh) lines += s != EdgeletStatus::kOutside && s != EdgeletStatus::kHidden;
    }
    EXPECT_GT(lines, 200u);
    EXPECT_LT(kept.rays_cast() - before, lines * 9 / 2) << "nearby placements share most search-line pixels";
  }
}

// Two boxes seen from above, the front one covering the back one's left edge.
struct TwoBoxes {
  static Assembly Make() {
    Assembly assembly;
    Part back;
    back.name = "back";
    back.mesh = std::make_shared<const Mesh>(MakeCenteredBox({40, 40, 10}));
    back.inspect = true;
    assembly.AddPart(back);
    Part front = back;
    front.name = "front";
    front.mesh = std::make_shared<const Mesh>(MakeCenteredBox({30, 60, 10}));
    front.world_from_part = Rigid3::Translation({-20, 0, 30});
    assembly.AddPart(front);
    return assembly;
  }
  Assembly assembly = Make();
  Raycaster raycaster{assembly};
  Camera camera = Camera::Pinhole(400, 400, 500, 500, 199.5, 199.5);
  Rigid3 cam_from_world = Rigid3::LookAt({0, 0, 300}, {0, 0, 0}, {0, 1, 0});
  EdgeletModel model = ComputeEdgeletModel(*assembly.parts[0].mesh);
  // The back box's edgelets with the box moved by `moved` (world frame).
  std::vector<ProjectedEdgelet> Projected(const Rigid3& moved) const {
    return ProjectEdgelets(model.static_edgelets, moved * assembly.parts[0].world_from_part, camera, cam_from_world, {});
  }
  std::vector<EdgeletStatus> Filter(const std::vector<ProjectedEdgelet>& edgelets, double search_px) const {
    return FilterEdgelets(raycaster, camera, cam_from_world, 0, edgelets, search_px, {});
  }
  std::vector<EdgeletStatus> FilterAt(const Rigid3& moved, const std::vector<ProjectedEdgelet>& edgelets,
                                      double search_px) const {
    return FilterEdgeletsAtPose(raycaster, camera, cam_from_world, 0, moved, edgelets, search_px, {});
  }
};

TEST(FilterTest, AnEdgeletBehindAnotherPartIsHidden) {
  const TwoBoxes boxes;
  const auto projected = boxes.Projected(Rigid3());
  const auto status = boxes.Filter(projected, 12);
  for (std::size_t i = 0; i < status.size(); ++i) {
    const Eigen::Vector3d p = projected[i].point_in_world;
    if (p.z() < 3) {  // (within the visibility tolerance of the top face, points are not hidden)
      EXPECT_EQ(status[i], EdgeletStatus::kHidden) << "bottom edges are behind the box's own top";
    } else if (p.x() < -6 && std::abs(p.y()) < 29) {
      EXPECT_EQ(status[i], EdgeletStatus::kHidden) << "under the front box";
    } else if (p.x() > 8 && std::abs(p.y()) < 15) {
      EXPECT_EQ(status[i], EdgeletStatus::kConsidered) << "the right edge is free";
    }
  }
}

TEST(FilterTest, AtAMovedPlacementTheElementsOwnSurfaceMovesWithIt) {
  // The back box lifted above the front one: nothing hides its top edges any more,
  // while its own top still hides its bottom edges.
  const TwoBoxes boxes;
  const auto projected = boxes.Projected(Rigid3());
  EXPECT_EQ(boxes.FilterAt(Rigid3(), projected, 12), boxes.Filter(projected, 12));
  const Rigid3 lifted = Rigid3::Translation({0, 0, 50});
  const auto moved = boxes.Projected(lifted);
  const auto status = boxes.FilterAt(lifted, moved, 0);
  int top = 0;
  for (std::size_t i = 0; i < status.size(); ++i) {
    const Eigen::Vector3d p = moved[i].point_in_world;
    if (p.z() < 53) {
      EXPECT_EQ(status[i], EdgeletStatus::kHidden) << "bottom edges stay behind the box's own top";
    } else if (std::abs(p.x()) < 19 || std::abs(p.y()) < 19) {
      EXPECT_EQ(status[i], EdgeletStatus::kConsidered) << "above the front box, nothing hides the top";
      ++top;
    }
  }
  EXPECT_GT(top, 100);
}

}  // namespace
}  // namespace cadinspect
