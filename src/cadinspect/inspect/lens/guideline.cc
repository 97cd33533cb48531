#include "cadinspect/inspect/lens/guideline.h"

#include <numbers>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "cadinspect/util/error.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

constexpr const char* kGuidelineFormat = "cadinspect.lens_guideline/1";
constexpr LensZone kZones[kLensZoneCount] = {LensZone::kRed, LensZone::kYellow, LensZone::kGreen};

double ReadLimit(const JsonNode& zone, const std::string& key) {
  const JsonNode node = zone[key];
  const double value = node.AsFiniteDouble();
  if (value < 0) node.Fail("expected a number >= 0, got " + MessageNumber(value));
  return value;
}

}  // namespace

std::string ToString(LensZone zone) {
  switch (zone) {
    case LensZone::kRed: return "red";
    case LensZone::kYellow: return "yellow";
    case LensZone::kGreen: return "green";
  }
  return "zone(" + std::to_string(static_cast<int>(zone)) + ")";
}

LensZone LensZoneFromString(const std::string& text, const std::string& file,
                            const std::string& key) {
  for (const LensZone zone : kZones)
    if (ToString(zone) == text) return zone;
  throw InputError(file, key, "expected a lens zone (red, yellow or green), got \"" + text + "\"");
}

double SmallestDefectMm(const ZoneLimits& limits) {
  return std::min(limits.max_punctual_mm, limits.max_linear_mm);
}

LensGuideline DefaultLensGuideline() {
  LensGuideline guideline;
  // Figure 3's red "not visible" surface limit, read as: no stain larger than the
  // largest spot accepted there (a 1 mm disc). A limit of 0 would reject every spot,
  // however small, through its area.
  guideline[LensZone::kRed] = ZoneLimits{1.0, 1.0, 0.25 * std::numbers::pi, 1};
  guideline[LensZone::kYellow] = ZoneLimits{1.5, 2.0, 6.0, 2};
  guideline[LensZone::kGreen] = ZoneLimits{2.0, 5.0, 10.0, 3};
  return guideline;
}

void CheckLensGuideline(const LensGuideline& guideline, const std::string& file) {
  struct Field {
    const char* key;
    double (*get)(const ZoneLimits&);
    const char* unit;
  };
  const Field fields[] = {
      {"max_punctual_mm", [](const ZoneLimits& z) { return z.max_punctual_mm; }, " mm"},
      {"max_linear_mm", [](const ZoneLimits& z) { return z.max_linear_mm; }, " mm"},
      {"max_surface_mm2", [](const ZoneLimits& z) { return z.max_surface_mm2; }, " mm^2"},
      {"max_count", [](const ZoneLimits& z) { return static_cast<double>(z.max_count); }, ""},
  };
  for (const Field& field : fields) {
    for (const LensZone zone : kZones) {
      const double value = field.get(guideline[zone]);
      const std::string key = "zones." + ToString(zone) + "." + field.key;
      if (!std::isfinite(value) || value < 0)
        throw InputError(file, key, "expected a number >= 0, got " + MessageNumber(value));
    }
    // Stricter zones come first: a limit may only stay or grow towards green.
    for (int stricter = 0; stricter < kLensZoneCount; ++stricter) {
      for (int looser = stricter + 1; looser < kLensZoneCount; ++looser) {
        const double a = field.get(guideline.zones[stricter]);
        const double b = field.get(guideline.zones[looser]);
        if (a > b)
          throw InputError(file, "zones." + ToString(kZones[stricter]) + "." + field.key,
                           "the " + ToString(kZones[stricter]) + " zone is stricter than the " +
                               ToString(kZones[looser]) + " zone but accepts more: " +
                               MessageNumber(a) + field.unit + " > " + MessageNumber(b) + field.unit +
                               " (zones." + ToString(kZones[looser]) + "." + field.key + ")");
      }
    }
  }
}

LensGuideline ReadLensGuideline(const std::filesystem::path& path) {
  const JsonNode root = JsonNode::Load(path);
  root.ExpectFormat(kGuidelineFormat);
  const JsonNode zones = root["zones"];
  if (!zones.IsObject()) zones.Fail("expected an object with the zones red, yellow and green");
  for (const std::string& name : zones.Keys()) {
    bool known = false;
    for (const LensZone zone : kZones) known = known || ToString(zone) == name;
    if (!known) zones[name].Fail("unknown lens zone (expected red, yellow or green)");
  }
  LensGuideline guideline;
  for (const LensZone zone : kZones) {
    const JsonNode node = zones[ToString(zone)];
    if (!node.IsObject()) node.Fail("expected an object");
    ZoneLimits& limits = guideline[zone];
    limits.max_punctual_mm = ReadLimit(node, "max_punctual_mm");
    limits.max_linear_mm = ReadLimit(node, "max_linear_mm");
    limits.max_surface_mm2 = ReadLimit(node, "max_surface_mm2");
    const JsonNode count = node["max_count"];
    limits.max_count = count.AsInt();
    if (limits.max_count < 0)
      count.Fail("expected an integer >= 0, got " + std::to_string(limits.max_count));
  }
  CheckLensGuideline(guideline, path.string());
  return guideline;
}

void WriteLensGuideline(const std::filesystem::path& path, const LensGuideline& guideline) {
  CheckLensGuideline(guideline, path.string());
  Json zones = Json::object();
  for (const LensZone zone : kZones) {
    const ZoneLimits& limits = guideline[zone];
    zones[ToString(zone)] = {{"max_punctual_mm", limits.max_punctual_mm},
                             {"max_linear_mm", limits.max_linear_mm},
                             {"max_surface_mm2", limits.max_surface_mm2},
                             {"max_count", limits.max_count}};
  }
  WriteJsonFile(path, Json{{"format", kGuidelineFormat}, {"zones", zones}});
}

}  // namespace cadinspect
