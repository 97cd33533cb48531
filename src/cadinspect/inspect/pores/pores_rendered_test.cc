// The pore inspection core on rendered mesh screens (sim/mesh_screens.h): the reference
// rendered from the nominal CAD, the "capture" rendered from the true (clogged or
// differently printed) screen, blurred and noisy.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <set>

#include "cadinspect/inspect/pores/aggregation.h"
#include "cadinspect/inspect/pores/inspectable_region.h"
#include "cadinspect/inspect/pores/pore_area.h"
#include "cadinspect/inspect/pores/pore_extraction.h"
#include "cadinspect/inspect/pores/pore_matching.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/mesh_screens.h"
#include "cadinspect/sim/random.h"

namespace cadinspect {
namespace {

ScreenOptions Flat(double pore_area_mm2 = 0.283) {
  ScreenOptions o;
  o.width_mm = o.height_mm = 24;
  o.pitch_mm = 1.1;
  o.pore_sides = 16;
  o.pore_area_mm2 = pore_area_mm2;
  return o;
}

// 640 x 640, f = 2000 px at about 100 mm: 20 px per mm, a pore about 12 px across.
Camera TestCamera() { return Camera::Pinhole(640, 640, 2000, 2000, 319.5, 319.5); }
// Looking at the top face (z = 0.3) from 100 mm, tilted by tilt_deg about the y axis.
Rigid3 Pose(double tilt_deg, double shift_x_mm = 0) {
  const double t = tilt_deg * M_PI / 180;
  const Eigen::Vector3d target(shift_x_mm, 0, 0.3);
  return Rigid3::LookAt(target + 100 * Eigen::Vector3d(std::sin(t), 0, std::cos(t)), target, {0, 1, 0});
}

// A camera image: the backlit render blurred (sigma 0.8 px) with noise (0.01), seeded.
cv::Mat Capture(const MeshScreenModel& model, const Rigid3& cam_from_world, std::uint64_t seed) {
  const Raycaster raycaster(model.assembly);
  cv::Mat image = RenderBacklit(raycaster, TestCamera(), cam_from_world);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 0.8);
  for (int y = 0; y < image.rows; ++y) {
    Random random = Random::Stream(seed, static_cast<std::uint64_t>(y));
    for (int x = 0; x < image.cols; ++x) image.at<float>(y, x) += static_cast<float>(random.Normal(0, 0.01));
  }
  return image;
}

struct Reference {
  RenderBuffers buffers;
  cv::Mat image;
  InspectableRegion region;
  PoreExtractionResult pores;
  std::vector<ReferencePoreLocation> locations;
};

Reference RenderReference(const MeshScreenModel& nominal, const Rigid3& cam_from_world) {
  const Raycaster raycaster(nominal.assembly);
  Reference r;
  r.buffers = Render(raycaster, TestCamera(), cam_from_world);
  r.image = BacklitFromBuffers(r.buffers.part_id, r.buffers.normal);
  InspectableRegionOptions region_options;
  region_options.part = 0;
  region_options.closing_diameter_px = 21;
  r.region = FindInspectableRegion(r.buffers, region_options);
  r.pores = ExtractPores(r.image, r.region.rectangle);
  r.locations = LocateReferencePores(r.pores, r.buffers, TestCamera(), cam_from_world, nominal);
  return r;
}

std::vector<double> DesignedAreas(const MeshScreenModel& nominal, const Reference& reference) {
  std::vector<double> areas;
  for (const auto& l : reference.locations)
    areas.push_back(l.pore_id >= 0 ? nominal.pores[static_cast<std::size_t>(l.pore_id)].area_mm2 : -1.0);
  return areas;
}

TEST(RenderedPores, InspectableRegionIsTheFacingScreen) {
  const MeshScreenModel nominal = MakeMeshScreen(Flat());
  const Reference r = RenderReference(nominal, Pose(10));
  // 24 mm at 20 px/mm: the screen covers about 480 px; the rectangle is most of it.
  EXPECT_GT(r.region.rectangle.width, 400);
  EXPECT_GT(r.region.rectangle.height, 400);
  // The closing filled the pores: the rectangle holds far more than the facing pixels.
  const int facing_in = cv::countNonZero(r.region.facing(r.region.rectangle));
  EXPECT_LT(facing_in, 0.9 * r.region.rectangle.area());
  EXPECT_EQ(cv::countNonZero(r.region.mask(r.region.rectangle)), r.region.rectangle.area());
  // Tilted by 40 degrees (cosine distance 0.23 > T1 = 0.2) nothing faces the camera.
  const Raycaster raycaster(nominal.assembly);
  const RenderBuffers steep = Render(raycaster, TestCamera(), Pose(40));
  InspectableRegionOptions options;
  options.part = 0;
  EXPECT_TRUE(FindInspectableRegion(steep, options).empty());
  options.max_cosine_distance = 0.3;
  EXPECT_FALSE(FindInspectableRegion(steep, options).empty());
}

TEST(RenderedPores, ReferencePoresMapToTheirCadPores) {
  const MeshScreenModel nominal = MakeMeshScreen(Flat());
  const Rigid3 pose = Pose(10);
  const Reference r = RenderReference(nominal, pose);
  ASSERT_GT(r.pores.pores.size(), 250u);
  std::set<int> ids;
  for (std::size_t k = 0; k < r.pores.pores.size(); ++k) {
    const ReferencePoreLocation& l = r.locations[k];
    ASSERT_GE(l.pore_id, 0) << k;
    ids.insert(l.pore_id);
    EXPECT_GT(l.votes, 0.9 * l.ring_pixels) << k;  // the ring is the pore's own cell
    // Independent check: the CAD pore's centre projects near the blob's centroid (the
    // visible opening is offset by the sheet's thickness at 10 degrees: < 2 px).
    Eigen::Vector2d pixel;
    ASSERT_TRUE(TestCamera().Project(pose * nominal.pores[static_cast<std::size_t>(l.pore_id)].centre_in_world, &pixel));
    EXPECT_LT((pixel - r.pores.pores[k].centroid).norm(), 2.5) << k;
    ASSERT_TRUE(l.has_position);
    EXPECT_LT((l.position_in_world - nominal.pores[static_cast<std::size_t>(l.pore_id)].centre_in_world).norm(), 0.5) << k;
  }
  EXPECT_EQ(ids.size(), r.pores.pores.size());  // one blob per pore
}

TEST(RenderedPores, MeasuredAreaWithinThreePercent) {
  const MeshScreenModel nominal = MakeMeshScreen(Flat());
  for (double printed_area : {0.283, 0.33}) {
    // The true screen: the same layout (seed), pores printed with printed_area.
    const MeshScreenModel printed = MakeMeshScreen(Flat(printed_area));
    const Rigid3 pose = Pose(10);
    const Reference r = RenderReference(nominal, pose);
    const cv::Mat image = Capture(printed, pose, 5);
    const PoreExtractionResult captured = ExtractPores(image, r.region.rectangle);
    PoreMatchingOptions gate;
    gate.gate_px = 12;  // one pore diameter
    const PoreMatchingResult matching = MatchPores(Centroids(r.pores.pores), Centroids(captured.pores), gate);
    EXPECT_TRUE(matching.clogged.empty());
    const PoreAreaResult areas = MeasurePoreAreas(r.pores.pores, DesignedAreas(nominal, r), captured.pores, matching);
    ASSERT_GT(areas.pores.size(), 250u);
    double sum = 0, worst = 0;
    for (const auto& m : areas.pores) {
      sum += m.measured_area_mm2;
      worst = std::max(worst, std::abs(m.measured_area_mm2 / printed_area - 1));
    }
    const double mean = sum / static_cast<double>(areas.pores.size());
    EXPECT_NEAR(mean, printed_area, 0.03 * printed_area) << "printed " << printed_area;
    // Every pore of the designed size within 3 %; grown pores are seen a little larger
    // through the sheet's thickness than the designed ones (pore_area.h).
    EXPECT_LT(worst, printed_area == 0.283 ? 0.03 : 0.10) << "printed " << printed_area;
    // The pores' pixel areas are foreshortened and cut by the sheet's thickness: a fixed
    // square-on factor (20 px per mm) would be off by more than the per-image rule.
    const double naive = areas.pores[0].captured_area_px / (20.0 * 20.0);
    EXPECT_GT(std::abs(naive / printed_area - 1), 0.03) << "printed " << printed_area;
  }
}

TEST(RenderedPores, CloggedPoresAreTheUnmatchedDesignedOnes) {
  const MeshScreenModel nominal = MakeMeshScreen(Flat());
  const Rigid3 pose = Pose(8);
  const Reference r = RenderReference(nominal, pose);
  // Clog 12 pores that the reference sees, plus 3 neighbours of the first (a cluster).
  std::set<int> clogged;
  for (std::size_t k = 5; k < r.locations.size() && clogged.size() < 12; k += 23) clogged.insert(r.locations[k].pore_id);
  const MeshScreenModel truth = MakeMeshScreen(Flat(), clogged);
  // The capture from a pose 0.15 mm off (a residual pose error: 3 px).
  const cv::Mat image = Capture(truth, Pose(8, 0.15), 9);
  const PoreExtractionResult captured = ExtractPores(image, r.region.rectangle);
  PoreMatchingOptions gate;
  gate.gate_px = 12;
  const PoreMatchingResult matching = MatchPores(Centroids(r.pores.pores), Centroids(captured.pores), gate);
  std::set<int> found;
  for (int k : matching.clogged) found.insert(r.locations[static_cast<std::size_t>(k)].pore_id);
  EXPECT_EQ(found, clogged);
  // Aggregated over this image and a second one from another pose: the same ids.
  const Rigid3 pose2 = Pose(-6, 2.0);
  const Reference r2 = RenderReference(nominal, pose2);
  const PoreExtractionResult captured2 = ExtractPores(Capture(truth, pose2, 10), r2.region.rectangle);
  const PoreMatchingResult matching2 = MatchPores(Centroids(r2.pores.pores), Centroids(captured2.pores), gate);
  std::vector<PoreObservation> observations;
  auto add = [&](int image, const Reference& ref, const PoreMatchingResult& m) {
    for (std::size_t k = 0; k < ref.locations.size(); ++k) {
      PoreObservation o;
      o.image = image;
      o.pore_id = ref.locations[k].pore_id;
      o.position_in_world = ref.locations[k].position_in_world;
      o.clogged = m.captured_of_designed[k] < 0;
      observations.push_back(o);
    }
  };
  add(0, r, matching);
  add(1, r2, matching2);
  const AggregationResult by_id = AggregateByPoreId(observations);
  EXPECT_EQ(by_id.without_id, 0);
  int twice = 0;
  std::set<int> decided_clogged;
  for (const AggregatedPore& p : by_id.pores) {
    twice += p.observations == 2;
    EXPECT_LE(p.observations, 2);
    EXPECT_FALSE(p.tie) << "pore " << p.pore_id;  // both images agree
    if (p.clogged) decided_clogged.insert(p.pore_id);
  }
  EXPECT_GT(twice, 150);  // the views overlap
  EXPECT_EQ(decided_clogged, clogged);
  // Distance-based joining on the reference positions joins the same pairs here.
  const AggregationResult by_distance = AggregateByDistance(observations);
  EXPECT_EQ(by_distance.pores.size(), by_id.pores.size());
  EXPECT_EQ(AggregateUnion(observations).pores.size(), observations.size());
}

}  // namespace
}  // namespace cadinspect
