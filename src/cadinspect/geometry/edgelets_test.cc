// Edgelets come from edges an image can show: a box keeps all its creases; a dense,
// noisy mesh (as a scan gives) loses its short tessellation creases and the small
// silhouette loops of its bumps, and keeps its outer contour.
#include "cadinspect/geometry/edgelets.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

double TotalCreaseLength(const EdgeletModel& model, const Mesh& mesh) {
  double length = 0;
  for (const MeshEdge& e : model.edges)
    if (e.crease) length += (mesh.vertices()[e.b] - mesh.vertices()[e.a]).norm();
  return length;
}

// An icosphere whose vertices are moved radially by Gaussian noise, as a scanned surface.
Mesh NoisySphere(double radius, int subdivisions, double noise_mm, unsigned seed) {
  const Mesh sphere = MakeIcosphere(radius, subdivisions);
  std::mt19937 random(seed);
  std::normal_distribution<float> normal(0, static_cast<float>(noise_mm));
  std::vector<Eigen::Vector3f> vertices = sphere.vertices();
  for (auto& v : vertices) v *= 1 + normal(random) / static_cast<float>(radius);
  return Mesh::FromIndexed(vertices, sphere.triangles(), "noisy sphere");
}

TEST(EdgeletsTest, ABoxKeepsAllTwelveCreases) {
  const Mesh box = MakeCenteredBox({30, 20, 10});
  const EdgeletModel model = ComputeEdgeletModel(box);
  EXPECT_EQ(model.short_creases, 0);
  EXPECT_NEAR(TotalCreaseLength(model, box), 4 * (30 + 20 + 10), 1e-3);
  // Sampled every 0.5 mm along all 240 mm.
  EXPECT_NEAR(static_cast<double>(model.static_edgelets.size()), 240 / 0.5, 12);
}

TEST(EdgeletsTest, ShortCreasesOfANoisyDenseMeshAreNoFeatures) {
  const Mesh scan = NoisySphere(30, 4, 0.4, 3);
  EdgeletOptions all;
  all.min_feature_length_mm = 0;
  const EdgeletModel unfiltered = ComputeEdgeletModel(scan, all);
  const EdgeletModel filtered = ComputeEdgeletModel(scan);
  ASSERT_GT(unfiltered.static_edgelets.size(), 200u) << "the noise must make creases for the test to mean anything";
  EXPECT_GT(filtered.short_creases, 0);
  EXPECT_LT(filtered.static_edgelets.size(), unfiltered.static_edgelets.size() / 3);
}

// A 60 x 60 mm height field at 0.5 mm (a scan's resolution) with single-vertex spikes
// (0.5 mm high), as a scan's noise, and one long ridge across it (a real fold).
Mesh BumpyPlate() {
  const int n = 121;
  std::vector<Eigen::Vector3f> vertices;
  auto height = [](double x, double y) {
    double z = 0;
    for (int by = 0; by < 5; ++by)
      for (int bx = 0; bx < 5; ++bx)
        if (std::abs(x - (8 + 11 * bx)) < 0.1 && std::abs(y - (8 + 11 * by)) < 0.1) z += 0.5;
    z += 8 * std::exp(-(x - 30) * (x - 30) / (2 * 1.5 * 1.5));  // the ridge along y
    return z;
  };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) vertices.emplace_back(0.5f * i, 0.5f * j, static_cast<float>(height(0.5 * i, 0.5 * j)));
  std::vector<Triangle> triangles;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const auto v = [&](int a, int b) { return static_cast<std::uint32_t>(b * n + a); };
      triangles.push_back({v(i, j), v(i + 1, j), v(i + 1, j + 1)});
      triangles.push_back({v(i, j), v(i + 1, j + 1), v(i, j + 1)});
    }
  return Mesh::FromIndexed(vertices, triangles, "bumpy plate");
}

TEST(EdgeletsTest, SilhouetteKeepsALongFoldAndDropsSmallLoops) {
  const Mesh plate = BumpyPlate();
  // Seen low along +x: the bumps' far sides and the ridge's far side turn away.
  const Eigen::Vector3d eye(-400, 30, 60);
  EdgeletOptions all;
  all.min_feature_length_mm = 0;
  const std::vector<Edgelet> unfiltered = SilhouetteEdgelets(ComputeEdgeletModel(plate, all), plate, eye);
  const std::vector<Edgelet> filtered = SilhouetteEdgelets(ComputeEdgeletModel(plate), plate, eye);
  int bumps_before = 0, bumps_after = 0, ridge_after = 0;
  for (const Edgelet& e : unfiltered) bumps_before += std::abs(e.point.x() - 30) > 5;
  for (const Edgelet& e : filtered) {
    bumps_after += std::abs(e.point.x() - 30) > 5;
    ridge_after += std::abs(e.point.x() - 30) <= 5;
  }
  ASSERT_GE(bumps_before, 10) << "the bumps must make silhouette loops for the test to mean anything";
  EXPECT_EQ(bumps_after, 0);
  EXPECT_GT(ridge_after, 60);  // the ridge's contour runs the plate's 60 mm
}

TEST(EdgeletsTest, BadFeatureOptionsNameTheirField) {
  EdgeletOptions options;
  options.feature_turn_deg = 0;
  EXPECT_THROW(options.Check(), InputError);
  options = {};
  options.min_feature_length_mm = -1;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace cadinspect
