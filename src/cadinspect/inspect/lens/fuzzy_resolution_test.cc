#include "cadinspect/inspect/lens/fuzzy_resolution.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

FuzzyResolutionSystem Shipped() {
  return ReadFuzzyRules(testing::RepositoryDir() / "data" / "lens" / "resolution_rules.json");
}

constexpr LensZone kZones[] = {LensZone::kRed, LensZone::kYellow, LensZone::kGreen};

// One input term "x" = triangle [0, 1, 2] on [0, 2]; one output term "t" = triangle
// [0.2, 0.5, 1.1] on [0, 2]; one rule: green AND x -> t. The grid (step 0.001) has the
// kinks of every clip used below on grid points, so the trapezoidal rule is exact up
// to rounding.
Json SimpleRules() {
  return Json::parse(R"({
    "format": "cadinspect.lens_rules/1",
    "grid_points": 2001,
    "defect_mm": {"universe": [0, 2], "terms": [{"name": "x", "triangle": [0, 1, 2]}]},
    "resolution_mm_per_px": {"universe": [0, 2],
                             "terms": [{"name": "t", "triangle": [0.2, 0.5, 1.1]}]},
    "rules": [{"zone": "green", "defect": "x", "resolution": "t"}]
  })");
}

// The centroid of the triangle (a, b, c) of height 1 clipped at height h, by geometry:
// the whole triangle minus its top, a similar triangle scaled by (1 - h).
double ClippedTriangleCentroid(double a, double b, double c, double h) {
  const double area = (c - a) / 2;
  const double centroid = (a + b + c) / 3;
  const double top_area = area * (1 - h) * (1 - h);
  const double top_centroid = ((a + h * (b - a)) + b + (c - h * (c - b))) / 3;
  return (area * centroid - top_area * top_centroid) / (area - top_area);
}

void ExpectBadRules(const Json& json, const std::string& key, const std::string& words) {
  try {
    ParseFuzzyRules(json.dump(), "rules.json");
    ADD_FAILURE() << "no InputError for key " << key;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "rules.json");
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(FuzzyResolutionTest, ShippedRulesLoad) {
  const FuzzyResolutionSystem system = Shipped();
  EXPECT_EQ(system.rules.size(), 15u);
  EXPECT_EQ(system.defect.terms.size(), 5u);
  EXPECT_EQ(system.resolution.terms.size(), 11u);
  EXPECT_EQ(system.grid_points, 2001);
  // Every (zone, defect term) pair has exactly one rule: the rule table is complete.
  for (const LensZone zone : kZones)
    for (int term = 0; term < static_cast<int>(system.defect.terms.size()); ++term) {
      int count = 0;
      for (const FuzzyRule& rule : system.rules)
        count += rule.zone == zone && rule.defect_term == term;
      EXPECT_EQ(count, 1) << ToString(zone) << " " << system.defect.terms[term].name;
    }
}

TEST(FuzzyResolutionTest, CentroidOfAFullyFiredTriangle) {
  const FuzzyResolutionSystem system = ParseFuzzyRules(SimpleRules().dump(), "simple.json");
  const FuzzyResolutionResult result = EvaluateFuzzyResolution(system, LensZone::kGreen, 1.0);
  EXPECT_NEAR(result.mm_per_px, (0.2 + 0.5 + 1.1) / 3, 1e-9);
  ASSERT_EQ(result.fired.size(), 1u);
  EXPECT_DOUBLE_EQ(result.fired[0].strength, 1.0);
  EXPECT_FALSE(result.clamped);
}

TEST(FuzzyResolutionTest, CentroidOfAClippedTriangle) {
  const FuzzyResolutionSystem system = ParseFuzzyRules(SimpleRules().dump(), "simple.json");
  const double h = 0.4;
  const double expected = ClippedTriangleCentroid(0.2, 0.5, 1.1, h);
  // Clipped by the defect membership (x(0.4) = 0.4) ...
  const FuzzyResolutionResult by_defect = EvaluateFuzzyResolution(system, LensZone::kGreen, 0.4);
  ASSERT_EQ(by_defect.fired.size(), 1u);
  EXPECT_NEAR(by_defect.fired[0].strength, h, 1e-12);
  EXPECT_NEAR(by_defect.mm_per_px, expected, 1e-9);
  // ... or by the zone membership (min for AND): the same clip.
  const FuzzyResolutionResult by_zone = EvaluateFuzzyResolution(system, {0.0, 0.0, h}, 1.0);
  EXPECT_NEAR(by_zone.mm_per_px, expected, 1e-9);
  // The clip moves the centroid: this is not the full triangle's.
  EXPECT_GT(std::abs(expected - 0.6), 1e-3);
  // A red element fires no green rule: no output, and the note says so.
  const FuzzyResolutionResult red = EvaluateFuzzyResolution(system, LensZone::kRed, 1.0);
  EXPECT_TRUE(std::isnan(red.mm_per_px));
  EXPECT_TRUE(red.fired.empty());
  EXPECT_NE(red.note.find("no rule fires"), std::string::npos) << red.note;
}

TEST(FuzzyResolutionTest, MaxAggregationOfDisjointSets) {
  Json json = SimpleRules();
  json["defect_mm"]["terms"] = Json::parse(R"([{"name": "all", "trapezoid": [0, 0, 2, 2]}])");
  json["resolution_mm_per_px"]["terms"] = Json::parse(
      R"([{"name": "t1", "triangle": [0.0, 0.1, 0.2]}, {"name": "t2", "triangle": [1.0, 1.3, 1.9]}])");
  json["rules"] = Json::parse(R"([{"zone": "green", "defect": "all", "resolution": "t1"},
                                  {"zone": "green", "defect": "all", "resolution": "t2"}])");
  const FuzzyResolutionSystem system = ParseFuzzyRules(json.dump(), "two.json");
  // Areas 0.1 and 0.45, centroids 0.1 and 1.4.
  const double expected = (0.1 * 0.1 + 0.45 * 1.4) / (0.1 + 0.45);
  EXPECT_NEAR(RequiredResolutionMmPerPx(system, LensZone::kGreen, 1.0), expected, 1e-9);
}

TEST(FuzzyResolutionTest, MonotoneInTheDefectLimitAndTheZone) {
  const FuzzyResolutionSystem system = Shipped();
  double previous[3] = {0, 0, 0};
  for (int i = 0; i <= 900; ++i) {
    const double limit = 0.05 + 0.01 * i;  // 0.05 .. 9.05 mm, past both ends of the universe
    double value[3];
    for (int z = 0; z < 3; ++z) {
      value[z] = RequiredResolutionMmPerPx(system, kZones[z], limit);
      ASSERT_TRUE(std::isfinite(value[z])) << limit;
      // A smaller limit never asks a coarser resolution.
      if (i > 0) {
        EXPECT_GE(value[z], previous[z] - 1e-12) << ToString(kZones[z]) << " " << limit;
      }
      previous[z] = value[z];
    }
    // For the same limit a stricter zone asks a finer resolution.
    EXPECT_LT(value[0], value[1]) << limit;
    EXPECT_LT(value[1], value[2]) << limit;
  }
  // And the output grows over the range, it is not flat, below 0.5 mm included (the
  // "tiny" term).
  EXPECT_GT(RequiredResolutionMmPerPx(system, LensZone::kGreen, 5.0),
            3 * RequiredResolutionMmPerPx(system, LensZone::kGreen, 0.5));
  for (const LensZone zone : kZones) {
    EXPECT_LT(RequiredResolutionMmPerPx(system, zone, 0.2), 0.8 * RequiredResolutionMmPerPx(system, zone, 0.45))
        << ToString(zone);
  }
}

TEST(FuzzyResolutionTest, TheDefaultGuidelineZones) {
  const FuzzyResolutionSystem system = Shipped();
  const LensGuideline guideline = DefaultLensGuideline();
  double pixels[3];
  double mm_per_px[3];
  for (int z = 0; z < 3; ++z) {
    const FuzzyResolutionResult result = EvaluateFuzzyResolution(system, guideline, kZones[z]);
    EXPECT_FALSE(result.clamped);
    mm_per_px[z] = result.mm_per_px;
    pixels[z] = SmallestDefectMm(guideline[kZones[z]]) / result.mm_per_px;
  }
  // The red 1 mm spot: the "very_fine" term, fully fired: its triangle's centroid.
  EXPECT_NEAR(mm_per_px[0], (0.118 + 0.167 + 0.236) / 3, 1e-6);
  // Finer where stricter, in mm/px and in pixels across the smallest defect.
  EXPECT_LT(mm_per_px[0], mm_per_px[1]);
  EXPECT_LT(mm_per_px[1], mm_per_px[2]);
  EXPECT_GT(pixels[0], pixels[2]);
  // Roughly l / p with p about 3 px in green and more in the stricter zones.
  EXPECT_NEAR(pixels[2], 3.0, 0.3);
  for (int z = 0; z < 3; ++z) {
    EXPECT_GT(pixels[z], 2.5) << ToString(kZones[z]);
    EXPECT_LT(pixels[z], 8.0) << ToString(kZones[z]);
  }
}

TEST(FuzzyResolutionTest, FiredRulesForTheReport) {
  const FuzzyResolutionSystem system = Shipped();
  // 1.5 mm lies halfway between "medium" (peak 1) and "large" (peak 2).
  const FuzzyResolutionResult result = EvaluateFuzzyResolution(system, LensZone::kRed, 1.5);
  ASSERT_EQ(result.fired.size(), 2u);
  EXPECT_EQ(result.fired[0].text,
            "IF zone is red AND defect_mm is medium THEN resolution_mm_per_px is very_fine");
  EXPECT_EQ(result.fired[1].text,
            "IF zone is red AND defect_mm is large THEN resolution_mm_per_px is medium_fine");
  EXPECT_NEAR(result.fired[0].strength, 0.5, 1e-12);
  EXPECT_NEAR(result.fired[1].strength, 0.5, 1e-12);
  EXPECT_EQ(DescribeRule(system, result.fired[0].rule), result.fired[0].text);
}

TEST(FuzzyResolutionTest, ZoneMembershipTriple) {
  const FuzzyResolutionSystem system = Shipped();
  const double red = RequiredResolutionMmPerPx(system, LensZone::kRed, 1.0);
  const double green = RequiredResolutionMmPerPx(system, LensZone::kGreen, 1.0);
  // An element on the border of red and green belongs to both.
  const FuzzyResolutionResult border = EvaluateFuzzyResolution(system, {0.5, 0.0, 0.5}, 1.0);
  EXPECT_GT(border.mm_per_px, red);
  EXPECT_LT(border.mm_per_px, green);
  EXPECT_EQ(border.fired.size(), 2u);
  // Crisp triples are the crisp zones.
  EXPECT_DOUBLE_EQ(EvaluateFuzzyResolution(system, CrispZone(LensZone::kRed), 1.0).mm_per_px, red);
  EXPECT_THROW(EvaluateFuzzyResolution(system, {1.5, 0.0, 0.0}, 1.0), InputError);
  EXPECT_THROW(EvaluateFuzzyResolution(system, {-0.1, 0.0, 1.0}, 1.0), InputError);
  EXPECT_THROW(EvaluateFuzzyResolution(system, LensZone::kRed, std::nan("")), InputError);
}

TEST(FuzzyResolutionTest, InputsOutsideTheUniverseAreClamped) {
  const FuzzyResolutionSystem system = Shipped();
  const FuzzyResolutionResult low = EvaluateFuzzyResolution(system, LensZone::kRed, 0.01);
  EXPECT_TRUE(low.clamped);
  EXPECT_DOUBLE_EQ(low.defect_mm, system.defect.lo);
  EXPECT_NE(low.note.find("outside the universe"), std::string::npos) << low.note;
  EXPECT_NE(low.note.find("clamped"), std::string::npos) << low.note;
  EXPECT_DOUBLE_EQ(low.mm_per_px, RequiredResolutionMmPerPx(system, LensZone::kRed, system.defect.lo));

  const FuzzyResolutionResult high = EvaluateFuzzyResolution(system, LensZone::kGreen, 50.0);
  EXPECT_TRUE(high.clamped);
  EXPECT_DOUBLE_EQ(high.defect_mm, system.defect.hi);
  EXPECT_DOUBLE_EQ(high.mm_per_px, RequiredResolutionMmPerPx(system, LensZone::kGreen, system.defect.hi));
  EXPECT_LE(high.mm_per_px, system.resolution.hi);

  const FuzzyResolutionResult inside = EvaluateFuzzyResolution(system, LensZone::kGreen, 2.0);
  EXPECT_FALSE(inside.clamped);
  EXPECT_TRUE(inside.note.empty()) << inside.note;
}

TEST(FuzzyResolutionTest, BadRulesNameTheKey) {
  const Json good = SimpleRules();
  EXPECT_NO_THROW(ParseFuzzyRules(good.dump(), "rules.json"));
  {
    Json j = good;
    j["rules"][0]["defect"] = "huge";
    ExpectBadRules(j, "rules[0].defect", "unknown term \"huge\"");
  }
  {
    Json j = good;
    j["rules"][0]["resolution"] = "sharp";
    ExpectBadRules(j, "rules[0].resolution", "unknown term \"sharp\"");
  }
  {
    Json j = good;
    j["rules"][0]["zone"] = "blue";
    ExpectBadRules(j, "rules[0].zone", "blue");
  }
  {
    Json j = good;
    j["rules"][0].erase("zone");
    ExpectBadRules(j, "rules[0].zone", "missing");
  }
  {
    Json j = good;
    j["rules"] = Json::array();
    ExpectBadRules(j, "rules", "empty");
  }
  {
    Json j = good;
    j["defect_mm"]["terms"][0]["triangle"] = {1.0, 0.5, 2.0};
    ExpectBadRules(j, "defect_mm.terms[0].triangle", "a <= b <= c");
  }
  {
    Json j = good;
    j["resolution_mm_per_px"]["terms"][0].erase("triangle");
    j["resolution_mm_per_px"]["terms"][0]["trapezoid"] = {0.1, 0.3, 0.2, 0.5};
    ExpectBadRules(j, "resolution_mm_per_px.terms[0].trapezoid", "a <= b <= c <= d");
  }
  {
    Json j = good;
    j["defect_mm"]["terms"][0]["triangle"] = {1.0, 1.0, 1.0};
    ExpectBadRules(j, "defect_mm.terms[0].triangle", "empty");
  }
  {
    Json j = good;
    j["defect_mm"]["terms"][0]["triangle"] = {0.0, 1.0};
    ExpectBadRules(j, "defect_mm.terms[0].triangle", "3 numbers");
  }
  {
    Json j = good;
    j["defect_mm"]["terms"].push_back(j["defect_mm"]["terms"][0]);
    ExpectBadRules(j, "defect_mm.terms[1].name", "duplicate");
  }
  {
    Json j = good;
    j["defect_mm"]["universe"] = {2.0, 0.0};
    ExpectBadRules(j, "defect_mm.universe", "lo < hi");
  }
  {
    Json j = good;
    j["resolution_mm_per_px"]["terms"][0]["triangle"] = {3.0, 4.0, 5.0};
    ExpectBadRules(j, "resolution_mm_per_px.terms[0]", "does not overlap");
  }
  {
    Json j = good;
    j.erase("resolution_mm_per_px");
    ExpectBadRules(j, "resolution_mm_per_px", "missing");
  }
  {
    Json j = good;
    j["grid_points"] = 2;
    ExpectBadRules(j, "grid_points", "[3, 1000000]");
  }
  {
    Json j = good;
    j["format"] = "cadinspect.lens_rules/0";
    ExpectBadRules(j, "format", "cadinspect.lens_rules/1");
  }
}

}  // namespace
}  // namespace cadinspect
