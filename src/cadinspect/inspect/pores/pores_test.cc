// Reference-based pore inspection on synthetic truth: blobs drawn with known areas and
// centres, masks with brute-force answers, matchings against an exhaustive solver,
// constructed per-image results.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>

#include "cadinspect/inspect/pores/aggregation.h"
#include "cadinspect/inspect/pores/inspectable_region.h"
#include "cadinspect/inspect/pores/pore_area.h"
#include "cadinspect/inspect/pores/pore_extraction.h"
#include "cadinspect/inspect/pores/pore_matching.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// ---------------------------------------------------------------- extraction

struct Drawn {
  cv::Point centre;
  int radius;
  int area;  // pixels cv::circle filled
};

// Dark image (0.1) with bright (0.9) filled circles; each circle's pixel count measured
// on its own mask.
cv::Mat DrawCircles(cv::Size size, const std::vector<std::pair<cv::Point, int>>& circles, std::vector<Drawn>* drawn) {
  cv::Mat image(size, CV_32F, cv::Scalar(0.1));
  for (const auto& [centre, radius] : circles) {
    cv::Mat own = cv::Mat::zeros(size, CV_8U);
    cv::circle(own, centre, radius, cv::Scalar(1), cv::FILLED, cv::LINE_8);
    image.setTo(0.9, own);
    drawn->push_back({centre, radius, cv::countNonZero(own)});
  }
  return image;
}

TEST(ExtractPores, CirclesGiveTheirAreaAndCentre) {
  std::vector<Drawn> drawn;
  const cv::Mat image = DrawCircles({200, 120}, {{{30, 25}, 6}, {{100, 30}, 8}, {{60, 80}, 4}, {{150, 90}, 10}}, &drawn);
  const PoreExtractionResult result = ExtractPores(image, cv::Rect(0, 0, 200, 120));
  ASSERT_EQ(result.pores.size(), 4u);
  EXPECT_FALSE(result.low_contrast);
  EXPECT_GT(result.threshold, 0.1);
  EXPECT_LT(result.threshold, 0.9);
  // Row-major order of first pixel: (30,19), (100,22), (60,76), (150,80).
  const int order[] = {0, 1, 2, 3};
  for (int k : order) {
    const ExtractedPore& p = result.pores[static_cast<std::size_t>(k)];
    EXPECT_EQ(p.area_px, drawn[static_cast<std::size_t>(k)].area) << k;
    EXPECT_NEAR(p.centroid.x(), drawn[static_cast<std::size_t>(k)].centre.x, 1e-9) << k;  // symmetric discs
    EXPECT_NEAR(p.centroid.y(), drawn[static_cast<std::size_t>(k)].centre.y, 1e-9) << k;
    EXPECT_EQ(p.label, k + 1);
    const int r = drawn[static_cast<std::size_t>(k)].radius;
    EXPECT_EQ(p.bbox, cv::Rect(drawn[static_cast<std::size_t>(k)].centre.x - r, drawn[static_cast<std::size_t>(k)].centre.y - r, 2 * r + 1, 2 * r + 1));
  }
  EXPECT_EQ(cv::countNonZero(result.labels == 2), drawn[1].area);
}

TEST(ExtractPores, DropsBorderAndSmallBlobsAndWorksInAnOffsetRoi) {
  std::vector<Drawn> drawn;
  cv::Mat image = DrawCircles({200, 150}, {{{60, 50}, 6}, {{40, 90}, 5}, {{120, 100}, 7}}, &drawn);
  image(cv::Rect(150, 40, 2, 2)).setTo(0.9);  // a 4-px speck
  // ROI from (37, 21): the circle at (40, 90) crosses its left edge (x = 37).
  const cv::Rect roi(37, 21, 140, 110);
  PoreExtractionOptions options;
  options.min_area_px = 5;
  const PoreExtractionResult result = ExtractPores(image, roi, options);
  EXPECT_EQ(result.components, 4);
  EXPECT_EQ(result.dropped_border, 1);
  EXPECT_EQ(result.dropped_small, 1);
  ASSERT_EQ(result.pores.size(), 2u);
  EXPECT_NEAR(result.pores[0].centroid.x(), 60, 1e-9);  // image, not ROI, coordinates
  EXPECT_NEAR(result.pores[0].centroid.y(), 50, 1e-9);
  EXPECT_NEAR(result.pores[1].centroid.x(), 120, 1e-9);
  EXPECT_EQ(result.pores[1].area_px, drawn[2].area);
  EXPECT_EQ(result.roi, roi);
  // Keeping border blobs and specks gives all four.
  options.drop_border = false;
  options.min_area_px = 0;
  EXPECT_EQ(ExtractPores(image, roi, options).pores.size(), 4u);
}

TEST(ExtractPores, EightBitAndFloatImagesAgree) {
  std::vector<Drawn> drawn;
  const cv::Mat image = DrawCircles({160, 100}, {{{40, 40}, 7}, {{110, 60}, 9}}, &drawn);
  cv::Mat image8;
  image.convertTo(image8, CV_8U, 255.0);
  const auto a = ExtractPores(image, cv::Rect(0, 0, 160, 100));
  const auto b = ExtractPores(image8, cv::Rect(0, 0, 160, 100));
  ASSERT_EQ(a.pores.size(), 2u);
  ASSERT_EQ(b.pores.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(a.pores[static_cast<std::size_t>(k)].area_px, b.pores[static_cast<std::size_t>(k)].area_px);
    EXPECT_EQ(a.pores[static_cast<std::size_t>(k)].centroid, b.pores[static_cast<std::size_t>(k)].centroid);
  }
}

TEST(ExtractPores, UniformRegionHasNoPores) {
  const cv::Mat dark(80, 80, CV_32F, cv::Scalar(0.15));
  cv::Mat noisy = dark.clone();
  Random random(3);
  for (int y = 0; y < noisy.rows; ++y)
    for (int x = 0; x < noisy.cols; ++x) noisy.at<float>(y, x) += static_cast<float>(random.Normal(0, 0.01));
  for (const cv::Mat* m : {&dark, static_cast<const cv::Mat*>(&noisy)}) {
    const auto r = ExtractPores(*m, cv::Rect(0, 0, 80, 80));
    EXPECT_TRUE(r.low_contrast);
    EXPECT_TRUE(r.pores.empty());
  }
  // The same noise with a fixed threshold above it: no pores either, and not "low contrast".
  PoreExtractionOptions fixed;
  fixed.method = PoreExtractionOptions::Threshold::kFixed;
  fixed.threshold = 0.5;
  const auto r = ExtractPores(noisy, cv::Rect(0, 0, 80, 80), fixed);
  EXPECT_FALSE(r.low_contrast);
  EXPECT_TRUE(r.pores.empty());
}

TEST(ExtractPores, DarkPoresAndIntensityWeightedCentroid) {
  cv::Mat image(20, 20, CV_32F, cv::Scalar(0.0));
  for (int x = 0; x < 5; ++x) image.at<float>(10, 5 + x) = 0.6f + 0.1f * static_cast<float>(x);
  PoreExtractionOptions options;
  options.method = PoreExtractionOptions::Threshold::kFixed;
  options.threshold = 0.5;
  options.min_area_px = 1;
  const auto plain = ExtractPores(image, cv::Rect(0, 0, 20, 20), options);
  ASSERT_EQ(plain.pores.size(), 1u);
  EXPECT_NEAR(plain.pores[0].centroid.x(), 7.0, 1e-9);
  options.intensity_weighted = true;
  const auto weighted = ExtractPores(image, cv::Rect(0, 0, 20, 20), options);
  ASSERT_EQ(weighted.pores.size(), 1u);
  EXPECT_NEAR(weighted.pores[0].centroid.x(), 5.0 + 4.0 / 1.5, 1e-5);  // weights 0.1..0.5
  EXPECT_NEAR(weighted.pores[0].centroid.y(), 10.0, 1e-9);
  // Inverted image, dark pores.
  cv::Mat inverted = 1.0 - image;
  options.intensity_weighted = false;
  options.bright_pores = false;
  const auto dark = ExtractPores(inverted, cv::Rect(0, 0, 20, 20), options);
  ASSERT_EQ(dark.pores.size(), 1u);
  EXPECT_EQ(dark.pores[0].area_px, 5);
}

TEST(ExtractPores, OptionsNameTheBadField) {
  PoreExtractionOptions options;
  options.connectivity = 6;
  try {
    options.Check();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "connectivity");
  }
  options.connectivity = 8;
  options.threshold = 2;
  EXPECT_THROW(options.Check(), InputError);
}

// ---------------------------------------------------------------- inspectable region

// Every all-ones rectangle, ordered as LargestInscribedRectangle promises: largest area,
// then the smallest bottom row, the smallest left column, the greatest height.
cv::Rect BruteForceRectangle(const cv::Mat& mask) {
  cv::Rect best;
  auto key = [](const cv::Rect& r) { return std::make_tuple(-r.area(), r.y + r.height - 1, r.x, -r.height); };
  for (int y0 = 0; y0 < mask.rows; ++y0)
    for (int y1 = y0; y1 < mask.rows; ++y1)
      for (int x0 = 0; x0 < mask.cols; ++x0)
        for (int x1 = x0; x1 < mask.cols; ++x1) {
          const cv::Rect r(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
          if (cv::countNonZero(mask(r)) != r.area()) continue;
          if (best.area() == 0 || key(r) < key(best)) best = r;
        }
  return best;
}

TEST(LargestInscribedRectangle, EqualsBruteForceOnRandomMasks) {
  Random random(11);
  int nonempty = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int w = 1 + static_cast<int>(random.Below(12)), h = 1 + static_cast<int>(random.Below(10));
    const double density = random.Uniform(0.3, 0.95);
    cv::Mat mask(h, w, CV_8U);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) mask.at<std::uint8_t>(y, x) = random.Uniform() < density ? 1 : 0;
    const cv::Rect fast = LargestInscribedRectangle(mask);
    const cv::Rect brute = BruteForceRectangle(mask);
    ASSERT_EQ(fast.area(), brute.area()) << "trial " << trial;
    EXPECT_EQ(fast, brute) << "trial " << trial << " (tie rule)";
    if (fast.area() > 0) {
      ++nonempty;
      EXPECT_EQ(cv::countNonZero(mask(fast)), fast.area());
    }
  }
  EXPECT_GT(nonempty, 250);
  EXPECT_EQ(LargestInscribedRectangle(cv::Mat::zeros(5, 7, CV_8U)).area(), 0);
}

TEST(LargestInscribedRectangle, FindsAPlantedRectangle) {
  cv::Mat mask = cv::Mat::zeros(120, 160, CV_8U);
  Random random(5);
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) mask.at<std::uint8_t>(y, x) = random.Uniform() < 0.5 ? 1 : 0;
  mask(cv::Rect(31, 17, 90, 70)).setTo(1);
  const cv::Rect r = LargestInscribedRectangle(mask);
  EXPECT_GE(r.area(), 90 * 70);
  EXPECT_TRUE((r & cv::Rect(31, 17, 90, 70)).area() >= 89 * 69);  // the planted one, possibly grown by a random line
  EXPECT_EQ(cv::countNonZero(mask(r)), r.area());
}

// Normals: columns 0..59 face the camera (n = (0, 0, -1)), 60..99 tilted by `tilt_deg`
// about y. Pore holes (background, n = 0) of 9 px in the facing part.
cv::Mat SyntheticNormals(double tilt_deg, cv::Mat* part_id) {
  cv::Mat normal(80, 100, CV_32FC3, cv::Scalar(0, 0, -1));
  const double t = tilt_deg * M_PI / 180;
  normal(cv::Rect(60, 0, 40, 80)).setTo(cv::Scalar(std::sin(t), 0, -std::cos(t)));
  *part_id = cv::Mat::zeros(80, 100, CV_32S);
  for (int y = 10; y < 80; y += 15)
    for (int x = 10; x < 60; x += 15) {
      cv::circle(normal, {x, y}, 4, cv::Scalar(0, 0, 0), cv::FILLED);
      cv::circle(*part_id, {x, y}, 4, cv::Scalar(-1), cv::FILLED);
    }
  return normal;
}

TEST(InspectableRegion, KeepsFacesWithinT1AndClosesPoreHoles) {
  cv::Mat part_id;
  // 40°: cosine distance 0.234 > 0.2, left out; the rectangle is the facing left part.
  const cv::Mat steep = SyntheticNormals(40, &part_id);
  InspectableRegionOptions options;
  options.closing_diameter_px = 15;
  const InspectableRegion a = FindInspectableRegion(steep, part_id, options);
  EXPECT_EQ(a.rectangle, cv::Rect(0, 0, 60, 80));
  EXPECT_LT(a.facing_pixels, 60 * 80);  // the holes
  EXPECT_EQ(a.mask_pixels, 60 * 80);    // closed
  // 30°: 0.134 <= 0.2, inside: the whole image.
  const cv::Mat gentle = SyntheticNormals(30, &part_id);
  EXPECT_EQ(FindInspectableRegion(gentle, part_id, options).rectangle, cv::Rect(0, 0, 100, 80));
  // T1 = 0.1 leaves the 30° faces out again.
  options.max_cosine_distance = 0.1;
  EXPECT_EQ(FindInspectableRegion(gentle, part_id, options).rectangle, cv::Rect(0, 0, 60, 80));
  // Without closing the holes cut the rectangle down.
  options.closing_diameter_px = 0;
  EXPECT_LT(FindInspectableRegion(gentle, part_id, options).rectangle.area(), 60 * 80 / 2);
  // Only part 1: nothing.
  options.closing_diameter_px = 15;
  options.part = 1;
  EXPECT_TRUE(FindInspectableRegion(gentle, part_id, options).empty());
  // Part 0 with part 1 on the right 20 columns.
  part_id(cv::Rect(80, 0, 20, 80)).setTo(1);
  options.part = 0;
  options.max_cosine_distance = 0.2;
  EXPECT_EQ(FindInspectableRegion(gentle, part_id, options).rectangle, cv::Rect(0, 0, 80, 80));
}

// ---------------------------------------------------------------- matching

// Exhaustive: maximum cardinality of gated pairs, then minimum total distance.
struct Exhaustive {
  int best_count = -1;
  double best_cost = 0;
};
void Search(const std::vector<Eigen::Vector2d>& d, const std::vector<Eigen::Vector2d>& c, double gate, std::size_t i,
            std::vector<char>* used, int count, double cost, Exhaustive* best) {
  if (i == d.size()) {
    if (count > best->best_count || (count == best->best_count && cost < best->best_cost)) {
      best->best_count = count;
      best->best_cost = cost;
    }
    return;
  }
  Search(d, c, gate, i + 1, used, count, cost, best);  // i unmatched
  for (std::size_t j = 0; j < c.size(); ++j) {
    const double distance = (d[i] - c[j]).norm();
    if ((*used)[j] || distance > gate) continue;
    (*used)[j] = 1;
    Search(d, c, gate, i + 1, used, count + 1, cost + distance, best);
    (*used)[j] = 0;
  }
}

TEST(MatchPores, EqualsExhaustiveSolverOnSmallRandomCases) {
  Random random(2024);
  int with_unmatched = 0, with_components = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int m = static_cast<int>(random.Below(8)), n = static_cast<int>(random.Below(8));
    std::vector<Eigen::Vector2d> designed, captured;
    for (int i = 0; i < m; ++i) designed.emplace_back(random.Uniform(0, 60), random.Uniform(0, 60));
    for (int j = 0; j < n; ++j) captured.emplace_back(random.Uniform(0, 60), random.Uniform(0, 60));
    PoreMatchingOptions options;
    options.gate_px = random.Uniform(8, 30);
    const PoreMatchingResult r = MatchPores(designed, captured, options);
    Exhaustive best;
    std::vector<char> used(captured.size(), 0);
    Search(designed, captured, options.gate_px, 0, &used, 0, 0, &best);
    ASSERT_EQ(static_cast<int>(r.matches.size()), best.best_count) << "trial " << trial;
    EXPECT_NEAR(r.total_distance_px, best.best_cost, 1e-9) << "trial " << trial;
    // Consistency and the gate.
    EXPECT_EQ(r.matches.size() + r.clogged.size(), designed.size());
    EXPECT_EQ(r.matches.size() + r.unmatched_captured.size(), captured.size());
    for (const PoreMatch& match : r.matches) {
      EXPECT_LE(match.distance_px, options.gate_px);
      EXPECT_EQ(r.captured_of_designed[static_cast<std::size_t>(match.designed)], match.captured);
      EXPECT_EQ(r.designed_of_captured[static_cast<std::size_t>(match.captured)], match.designed);
    }
    if (!r.clogged.empty() && !r.unmatched_captured.empty()) ++with_unmatched;
    if (r.components > 1) ++with_components;
  }
  EXPECT_GT(with_unmatched, 50);   // the gate did reject pairs
  EXPECT_GT(with_components, 50);  // and split graphs
}

TEST(MatchPores, GateIsRespected) {
  PoreMatchingOptions options;
  options.gate_px = 20;
  const std::vector<Eigen::Vector2d> designed = {{0, 0}};
  auto r = MatchPores(designed, {{21, 0}}, options);
  EXPECT_TRUE(r.matches.empty());
  EXPECT_EQ(r.clogged, std::vector<int>{0});
  EXPECT_EQ(r.unmatched_captured, std::vector<int>{0});
  EXPECT_EQ(r.gate_pairs, 0);
  r = MatchPores(designed, {{19, 0}}, options);
  ASSERT_EQ(r.matches.size(), 1u);
  EXPECT_NEAR(r.matches[0].distance_px, 19, 1e-12);
  EXPECT_TRUE(r.clogged.empty());
  // Gate exactly at the distance: matched (the gate is inclusive).
  options.gate_px = 19;
  EXPECT_EQ(MatchPores(designed, {{19, 0}}, options).matches.size(), 1u);
  EXPECT_TRUE(MatchPores({}, {}, options).matches.empty());
  EXPECT_EQ(MatchPores(designed, {}, options).clogged, std::vector<int>{0});
}

TEST(MatchPores, MoreMatchesBeatLessDistance) {
  // c0 is 2 px from d1 but 10 px from d0; c1 is 10 px from d1 only. Minimum distance
  // alone would pair d1-c0 and leave one match; the maximum matching is d0-c0, d1-c1.
  PoreMatchingOptions options;
  options.gate_px = 11;
  const auto r = MatchPores({{0, 0}, {12, 0}}, {{10, 0}, {22, 0}}, options);
  ASSERT_EQ(r.matches.size(), 2u);
  EXPECT_EQ(r.captured_of_designed, (std::vector<int>{0, 1}));
  EXPECT_NEAR(r.total_distance_px, 20, 1e-12);
  EXPECT_EQ(r.components, 1);
}

TEST(MatchPores, JitteredGridWithRemovedPoresFindsExactlyTheRemoved) {
  Random random(7);
  std::vector<Eigen::Vector2d> designed, captured;
  std::vector<int> truth_of_captured;
  std::set<int> removed;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) {
      // Non-uniform pitch 20..28 px, designed jitter, captured displaced up to 6 px.
      const Eigen::Vector2d p(x * 24 + 4 * std::sin(0.3 * y) + random.Uniform(-2, 2), y * 24 + 4 * std::cos(0.2 * x) + random.Uniform(-2, 2));
      const int id = static_cast<int>(designed.size());
      designed.push_back(p);
      if (random.Uniform() < 0.1) {
        removed.insert(id);
        continue;
      }
      captured.push_back(p + Eigen::Vector2d(random.Uniform(-4, 4), random.Uniform(-4, 4)));
      truth_of_captured.push_back(id);
    }
  PoreMatchingOptions options;
  options.gate_px = 12;
  const auto r = MatchPores(designed, captured, options);
  EXPECT_EQ(std::set<int>(r.clogged.begin(), r.clogged.end()), removed);
  EXPECT_TRUE(r.unmatched_captured.empty());
  for (std::size_t j = 0; j < captured.size(); ++j) EXPECT_EQ(r.designed_of_captured[j], truth_of_captured[j]);
  EXPECT_GT(r.components, 100);  // sparse: many small components
  EXPECT_LT(r.largest_component, 20);
  // Deterministic.
  const auto again = MatchPores(designed, captured, options);
  EXPECT_EQ(again.captured_of_designed, r.captured_of_designed);
  EXPECT_EQ(again.total_distance_px, r.total_distance_px);
}

// ---------------------------------------------------------------- area

TEST(MeasurePoreAreas, PerPoreAndPerImageConversions) {
  std::vector<Drawn> ref_drawn, cap_drawn;
  const cv::Mat reference = DrawCircles({200, 100}, {{{40, 40}, 6}, {{140, 60}, 9}}, &ref_drawn);
  const cv::Mat captured = DrawCircles({200, 100}, {{{41, 40}, 7}, {{139, 61}, 9}}, &cap_drawn);
  const auto ref = ExtractPores(reference, cv::Rect(0, 0, 200, 100));
  const auto cap = ExtractPores(captured, cv::Rect(0, 0, 200, 100));
  const auto matching = MatchPores(Centroids(ref.pores), Centroids(cap.pores));
  ASSERT_EQ(matching.matches.size(), 2u);
  const std::vector<double> designed = {0.283, 0.283};
  const auto per_pore = MeasurePoreAreas(ref.pores, designed, cap.pores, matching);
  ASSERT_EQ(per_pore.pores.size(), 2u);
  // Pore 0 grew from r 6 to 7: measured proportionally larger; pore 1 unchanged: designed.
  EXPECT_NEAR(per_pore.pores[0].measured_area_mm2, 0.283 * cap_drawn[0].area / ref_drawn[0].area, 1e-12);
  EXPECT_GT(per_pore.pores[0].measured_area_mm2, 0.283 * 1.2);
  EXPECT_NEAR(per_pore.pores[1].measured_area_mm2, 0.283, 1e-12);
  const double image_factor = 0.566 / (ref_drawn[0].area + ref_drawn[1].area);
  EXPECT_NEAR(per_pore.image_mm2_per_px, image_factor, 1e-15);
  PoreAreaOptions options;
  options.conversion = PoreAreaOptions::Conversion::kPerImage;
  const auto per_image = MeasurePoreAreas(ref.pores, designed, cap.pores, matching, options);
  EXPECT_NEAR(per_image.pores[1].measured_area_mm2, cap_drawn[1].area * image_factor, 1e-12);
  EXPECT_GT(per_image.pores[1].measured_area_mm2, 0.283 * 1.3);  // a big reference pore: the image factor is off for it
  // Unknown designed area: not measured.
  const auto partial = MeasurePoreAreas(ref.pores, {0.283, -1}, cap.pores, matching);
  EXPECT_EQ(partial.pores.size(), 1u);
  EXPECT_EQ(partial.without_design, 1);
}

// ---------------------------------------------------------------- aggregation

PoreObservation Observation(int image, int id, Eigen::Vector3d p, bool clogged, double area = NAN) {
  PoreObservation o;
  o.image = image;
  o.pore_id = id;
  o.position_in_world = p;
  o.clogged = clogged;
  o.measured_area_mm2 = area;
  return o;
}

TEST(Aggregation, MajorityVoteByPoreIdWithTieRule) {
  const std::vector<PoreObservation> obs = {
      Observation(0, 7, {1, 0, 0}, true), Observation(0, 5, {0, 0, 0}, true, 0.30),
      Observation(1, 5, {0.1, 0, 0}, true), Observation(1, 7, {1.1, 0, 0}, false),
      Observation(2, 5, {0.2, 0, 0}, false, 0.26), Observation(2, -1, {5, 5, 5}, true),
      Observation(2, 9, {2, 0, 0}, false, 0.29)};
  AggregationResult r = AggregateByPoreId(obs);
  ASSERT_EQ(r.pores.size(), 3u);
  EXPECT_EQ(r.without_id, 1);
  EXPECT_EQ(r.observations, 7);
  EXPECT_EQ(r.pores[0].pore_id, 5);
  EXPECT_EQ(r.pores[0].observations, 3);
  EXPECT_EQ(r.pores[0].clogged_votes, 2);
  EXPECT_TRUE(r.pores[0].clogged);
  EXPECT_FALSE(r.pores[0].tie);
  EXPECT_NEAR(r.pores[0].measured_area_mm2, 0.28, 1e-12);  // median of 0.30, 0.26
  EXPECT_EQ(r.pores[0].members, (std::vector<int>{1, 2, 4}));
  EXPECT_EQ(r.pores[1].pore_id, 7);
  EXPECT_TRUE(r.pores[1].tie);
  EXPECT_TRUE(r.pores[1].clogged);  // default: ties are clogged
  EXPECT_EQ(r.ties, 1);
  EXPECT_FALSE(r.pores[2].clogged);
  AggregationOptions open;
  open.tie = AggregationOptions::Tie::kOpen;
  r = AggregateByPoreId(obs, open);
  EXPECT_FALSE(r.pores[1].clogged);
  EXPECT_TRUE(r.pores[0].clogged);
}

TEST(Aggregation, DistanceJoiningAndUnionForComparison) {
  // Pores 0..2 on a 1 mm pitch, seen in 3 images; image 2's positions are off by 0.7 mm
  // (a pose error beyond the radius): distance-based joining splits them, ids do not.
  std::vector<PoreObservation> obs;
  const bool clogged_in[3][3] = {{true, false, false}, {true, false, true}, {false, false, false}};
  for (int image = 0; image < 3; ++image)
    for (int pore = 0; pore < 3; ++pore) {
      const Eigen::Vector3d shift = image == 2 ? Eigen::Vector3d(0, 0.7, 0) : Eigen::Vector3d(0.05 * image, 0, 0);
      obs.push_back(Observation(image, pore, Eigen::Vector3d(pore, 0, 0) + shift, clogged_in[image][pore]));
    }
  const AggregationResult by_id = AggregateByPoreId(obs);
  ASSERT_EQ(by_id.pores.size(), 3u);
  EXPECT_TRUE(by_id.pores[0].clogged);   // 2 of 3
  EXPECT_FALSE(by_id.pores[1].clogged);  // 0 of 3
  EXPECT_FALSE(by_id.pores[2].clogged);  // 1 of 3: the distance result would say otherwise

  AggregationOptions options;
  options.join_radius_mm = 0.6;
  const AggregationResult by_distance = AggregateByDistance(obs, options);
  ASSERT_EQ(by_distance.pores.size(), 6u);  // 3 joined pairs + 3 split off
  EXPECT_EQ(by_distance.pores[0].members, (std::vector<int>{0, 3}));
  EXPECT_EQ(by_distance.pores[2].members, (std::vector<int>{2, 5}));
  EXPECT_EQ(by_distance.pores[2].pore_id, 2);
  EXPECT_TRUE(by_distance.pores[2].tie);
  EXPECT_TRUE(by_distance.pores[2].clogged);  // tie (1 of 2) goes to clogged
  // With a radius of 0.8 mm image 2 joins too: every pore gets its three votes.
  options.join_radius_mm = 0.8;
  const AggregationResult wide = AggregateByDistance(obs, options);
  ASSERT_EQ(wide.pores.size(), 3u);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(wide.pores[static_cast<std::size_t>(k)].clogged, by_id.pores[static_cast<std::size_t>(k)].clogged);

  // Two observations of one image closer than the radius stay apart.
  const AggregationResult same_image = AggregateByDistance(
      {Observation(0, -1, {0, 0, 0}, true), Observation(0, -1, {0.3, 0, 0}, false), Observation(1, -1, {0.25, 0, 0}, false)});
  ASSERT_EQ(same_image.pores.size(), 2u);
  EXPECT_EQ(same_image.pores[1].members, (std::vector<int>{1, 2}));  // the nearer of the two

  const AggregationResult all = AggregateUnion(obs);
  EXPECT_EQ(all.pores.size(), obs.size());
  int clogged = 0;
  for (const auto& p : all.pores) clogged += p.clogged;
  EXPECT_EQ(clogged, 3);  // every clogged observation counts, repeats included
}

TEST(Aggregation, LocateReferencePoresReadsTheRingsTriangles) {
  // Two bright blobs; around each, triangles of "cells": triangle t belongs to pore t / 100.
  std::vector<Drawn> drawn;
  const cv::Mat image = DrawCircles({120, 60}, {{{30, 30}, 6}, {{90, 30}, 6}}, &drawn);
  RenderBuffers buffers;
  buffers.part_id = cv::Mat::zeros(60, 120, CV_32S);
  buffers.triangle_id = cv::Mat(60, 120, CV_32S);
  buffers.depth = cv::Mat(60, 120, CV_32F, cv::Scalar(200));
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 120; ++x) buffers.triangle_id.at<int>(y, x) = (x < 60 ? 300 : 400) + (x + y) % 7;
  // A few ring pixels of the right blob belong to pore 5 (a neighbour's cell): outvoted.
  buffers.triangle_id(cv::Rect(83, 24, 2, 12)).setTo(517);
  // The blobs themselves are background (the backlight through the hole).
  for (const auto& d : drawn) {
    cv::circle(buffers.part_id, d.centre, d.radius, cv::Scalar(-1), cv::FILLED);
    cv::circle(buffers.triangle_id, d.centre, d.radius, cv::Scalar(-1), cv::FILLED);
    cv::circle(buffers.depth, d.centre, d.radius, cv::Scalar(0), cv::FILLED);
  }
  const auto reference = ExtractPores(image, cv::Rect(0, 0, 120, 60));
  ASSERT_EQ(reference.pores.size(), 2u);
  const Camera camera = Camera::Pinhole(120, 60, 100, 100, 60, 30);
  const Rigid3 cam_from_world;  // identity
  const auto locations = LocateReferencePores(reference, buffers, camera, cam_from_world,
                                              [](int part, int triangle) { return part == 0 ? triangle / 100 : -1; });
  ASSERT_EQ(locations.size(), 2u);
  EXPECT_EQ(locations[0].pore_id, 3);
  EXPECT_EQ(locations[0].votes, locations[0].ring_pixels);
  EXPECT_EQ(locations[1].pore_id, 4);
  EXPECT_LT(locations[1].votes, locations[1].ring_pixels);
  EXPECT_GT(locations[1].votes, locations[1].ring_pixels / 2);
  ASSERT_TRUE(locations[0].has_position);
  // Pixel (30, 30) at depth 200: x = (30 - 60) / 100 * 200 = -60.
  EXPECT_NEAR(locations[0].position_in_world.x(), -60, 1e-9);
  EXPECT_NEAR(locations[0].position_in_world.y(), 0, 1e-9);
  EXPECT_NEAR(locations[0].position_in_world.z(), 200, 1e-9);
  // The ring lies just outside: a wider ring has more pixels.
  PoreLocationOptions wide;
  wide.ring_px = 4;
  const auto wider = LocateReferencePores(reference, buffers, camera, cam_from_world,
                                          [](int, int triangle) { return triangle / 100; }, wide);
  EXPECT_GT(wider[0].ring_pixels, locations[0].ring_pixels);
}

}  // namespace
}  // namespace cadinspect
