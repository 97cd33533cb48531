// The inspection guideline of a headlamp lens (paper 004, §2 and its figure 3): the
// lens is divided into coloured zones, each with the largest aesthetic defect of each
// kind that is accepted there. Red zones (the most visible) are the strictest.
//
// File format "cadinspect.lens_guideline/1":
//   {"format": "cadinspect.lens_guideline/1",
//    "zones": {"red":    {"max_punctual_mm": 1.0, "max_linear_mm": 1.0,
//                         "max_surface_mm2": 0.0, "max_count": 1},
//              "yellow": {...}, "green": {...}}}
// All three zones and all four keys are required; values are >= 0 (max_count an
// integer); each limit must not grow from a looser to a stricter zone
// (red <= yellow <= green), since red is the strictest by definition.
#pragma once

#include <array>
#include <filesystem>
#include <string>

namespace cadinspect {

enum class LensZone { kRed = 0, kYellow = 1, kGreen = 2 };
inline constexpr int kLensZoneCount = 3;
// "red", "yellow", "green".
std::string ToString(LensZone zone);
// The inverse of ToString; InputError(file, key, ...) for any other text.
LensZone LensZoneFromString(const std::string& text, const std::string& file = "<lens zone>",
                            const std::string& key = "");

// What is accepted in one zone. A defect larger than a limit rejects the lens; so do
// more defects in the zone than max_count.
struct ZoneLimits {
  double max_punctual_mm = 0.3;   // largest punctual defect (a spot), its diameter in mm
  double max_linear_mm = 1.0;     // largest linear defect (a scratch), its length in mm
  double max_surface_mm2 = 0.5;   // largest surface defect (a stain), its area in mm^2
  int max_count = 2;              // accepted defects in the zone, at most

  bool operator==(const ZoneLimits&) const = default;
};

struct LensGuideline {
  std::array<ZoneLimits, kLensZoneCount> zones;
  const ZoneLimits& operator[](LensZone zone) const { return zones[static_cast<int>(zone)]; }
  ZoneLimits& operator[](LensZone zone) { return zones[static_cast<int>(zone)]; }

  bool operator==(const LensGuideline&) const = default;
};

// The length l of the resolution constraint (paper eq. 4, x_s = h/f * p * x_c <= l) for
// a zone: the smallest accepted defect length, min(max_punctual_mm, max_linear_mm).
// Surface defects are left out: their limit is an area (0 in a red zone means "not
// visible", i.e. none accepted), and a stain large enough to matter is wider than the
// punctual limit, so it does not set the resolution.
double SmallestDefectMm(const ZoneLimits& limits);

// The guideline of the paper's commercial lens (§4: "the minimum defect size that has
// to be detected is a punctual defect of 1 mm of diameter"), shaped like figure 3:
//   zone    punctual  linear  surface  count
//   red     1.0 mm    1 mm    0.785 mm^2  1   (figure 3: surface "not visible")
//   yellow  1.5 mm    2 mm    6 mm^2   2
//   green   2.0 mm    5 mm    10 mm^2  3
// Linear and surface limits are figure 3's (its surface figures, given as "mm", are
// read as mm^2; red's "not visible" as no stain larger than the largest accepted spot,
// a 1 mm disc, pi / 4 mm^2, since every defect's area is judged); the punctual limits are figure 3's 0.7 / 1 / 1.5 scaled so that the
// smallest is the commercial lens's 1 mm. The counts are not in the paper.
LensGuideline DefaultLensGuideline();

// Reads a "cadinspect.lens_guideline/1" file. InputError naming the file and the key
// ("zones.red.max_linear_mm") for a missing key, a wrong type, a negative value, an
// unknown zone, or a stricter zone that accepts more than a looser one.
LensGuideline ReadLensGuideline(const std::filesystem::path& path);
// The same checks on a guideline in memory; `file` names it in the InputError.
void CheckLensGuideline(const LensGuideline& guideline, const std::string& file = "<guideline>");
// Writes atomically (WriteJsonFile); ReadLensGuideline reads back an equal guideline.
void WriteLensGuideline(const std::filesystem::path& path, const LensGuideline& guideline);

}  // namespace cadinspect
