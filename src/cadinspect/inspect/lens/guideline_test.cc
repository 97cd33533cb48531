#include "cadinspect/inspect/lens/guideline.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <string>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

Json DefaultJson(const std::filesystem::path& folder) {
  const auto path = folder / "default.json";
  WriteLensGuideline(path, DefaultLensGuideline());
  return Json::parse(ReadFileToString(path));
}

// Writes `json` and expects ReadLensGuideline to throw an InputError naming the file
// and `key`, its message containing `words`.
void ExpectBad(const std::filesystem::path& folder, const Json& json, const std::string& key,
               const std::string& words = "") {
  const auto path = folder / "bad.json";
  WriteJsonFile(path, json);
  try {
    ReadLensGuideline(path);
    ADD_FAILURE() << "no InputError for key " << key;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(LensGuidelineTest, ZoneNamesRoundTrip) {
  for (const LensZone zone : {LensZone::kRed, LensZone::kYellow, LensZone::kGreen})
    EXPECT_EQ(LensZoneFromString(ToString(zone)), zone);
  EXPECT_EQ(ToString(LensZone::kYellow), "yellow");
  try {
    LensZoneFromString("blue", "f.json", "rules[1].zone");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "f.json");
    EXPECT_EQ(e.key(), "rules[1].zone");
    EXPECT_NE(std::string(e.what()).find("blue"), std::string::npos);
  }
}

TEST(LensGuidelineTest, DefaultIsTheCommercialLens) {
  const LensGuideline guideline = DefaultLensGuideline();
  EXPECT_NO_THROW(CheckLensGuideline(guideline));
  // The smallest defect to detect anywhere is a 1 mm punctual defect, in red.
  EXPECT_DOUBLE_EQ(guideline[LensZone::kRed].max_punctual_mm, 1.0);
  EXPECT_DOUBLE_EQ(SmallestDefectMm(guideline[LensZone::kRed]), 1.0);
  EXPECT_LT(SmallestDefectMm(guideline[LensZone::kRed]), SmallestDefectMm(guideline[LensZone::kYellow]));
  EXPECT_LT(SmallestDefectMm(guideline[LensZone::kYellow]), SmallestDefectMm(guideline[LensZone::kGreen]));
  EXPECT_DOUBLE_EQ(SmallestDefectMm(ZoneLimits{3.0, 0.5, 1.0, 1}), 0.5);  // a linear limit wins
}

TEST(LensGuidelineTest, WriteReadRoundTrip) {
  testing::TempDir dir;
  LensGuideline guideline = DefaultLensGuideline();
  guideline[LensZone::kRed].max_punctual_mm = 0.1 + 0.2;  // not representable in short decimal
  guideline[LensZone::kRed].max_surface_mm2 = 1.0 / 3.0;
  guideline[LensZone::kGreen].max_count = 7;
  const auto path = dir.path() / "guideline.json";
  WriteLensGuideline(path, guideline);
  const LensGuideline back = ReadLensGuideline(path);
  EXPECT_EQ(back, guideline);
  EXPECT_EQ(back[LensZone::kRed].max_punctual_mm, 0.1 + 0.2);
  EXPECT_NE(back, DefaultLensGuideline());
}

TEST(LensGuidelineTest, ShippedFileIsTheDefault) {
  const auto path = testing::RepositoryDir() / "data" / "lens" / "guideline.json";
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  EXPECT_EQ(ReadLensGuideline(path), DefaultLensGuideline());
}

TEST(LensGuidelineTest, BadInputNamesTheKey) {
  testing::TempDir dir;
  const Json good = DefaultJson(dir.path());
  {
    Json j = good;
    j["format"] = "cadinspect.lens_guideline/2";
    ExpectBad(dir.path(), j, "format", "cadinspect.lens_guideline/1");
  }
  {
    Json j = good;
    j.erase("zones");
    ExpectBad(dir.path(), j, "zones", "missing");
  }
  {
    Json j = good;
    j["zones"].erase("yellow");
    ExpectBad(dir.path(), j, "zones.yellow", "missing");
  }
  {
    Json j = good;
    j["zones"]["blue"] = j["zones"]["green"];
    ExpectBad(dir.path(), j, "zones.blue", "unknown lens zone");
  }
  {
    Json j = good;
    j["zones"]["red"].erase("max_linear_mm");
    ExpectBad(dir.path(), j, "zones.red.max_linear_mm", "missing");
  }
  {
    Json j = good;
    j["zones"]["green"]["max_punctual_mm"] = "2";
    ExpectBad(dir.path(), j, "zones.green.max_punctual_mm", "number");
  }
  {
    Json j = good;
    j["zones"]["red"]["max_surface_mm2"] = -0.5;
    ExpectBad(dir.path(), j, "zones.red.max_surface_mm2", ">= 0");
  }
  {
    Json j = good;
    j["zones"]["yellow"]["max_count"] = 1.5;
    ExpectBad(dir.path(), j, "zones.yellow.max_count", "integer");
  }
  {
    Json j = good;
    j["zones"]["red"]["max_count"] = -1;
    ExpectBad(dir.path(), j, "zones.red.max_count", ">= 0");
  }
  {
    Json j = good;
    j["zones"] = Json::array();
    ExpectBad(dir.path(), j, "zones", "object");
  }
}

TEST(LensGuidelineTest, StricterZoneAllowingMoreIsRejected) {
  testing::TempDir dir;
  const Json good = DefaultJson(dir.path());
  {
    // Red (strictest) accepts a 3 mm spot, green only 2 mm.
    Json j = good;
    j["zones"]["red"]["max_punctual_mm"] = 3.0;
    j["zones"]["yellow"]["max_punctual_mm"] = 3.0;
    ExpectBad(dir.path(), j, "zones.red.max_punctual_mm", "red zone is stricter than the green zone");
  }
  {
    Json j = good;
    j["zones"]["yellow"]["max_linear_mm"] = 6.0;
    ExpectBad(dir.path(), j, "zones.yellow.max_linear_mm", "accepts more");
  }
  {
    Json j = good;
    j["zones"]["red"]["max_count"] = 5;
    ExpectBad(dir.path(), j, "zones.red.max_count", "stricter");
  }
  // Equal limits are allowed.
  LensGuideline flat;
  EXPECT_NO_THROW(CheckLensGuideline(flat));
  // Writing refuses such a guideline too.
  LensGuideline inverted = DefaultLensGuideline();
  inverted[LensZone::kRed].max_linear_mm = 10.0;
  EXPECT_THROW(WriteLensGuideline(dir.path() / "inverted.json", inverted), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "inverted.json"));
}

}  // namespace
}  // namespace cadinspect
