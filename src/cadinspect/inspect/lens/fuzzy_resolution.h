// The Fuzzy Rule-Based System of paper 004, §3.1.1 c: it turns the inspection guideline
// and the zone of a surface element into the spatial resolution the camera must reach
// there, the bound l / p of the resolution constraint (eq. 4, x_s = h/f * p * x_c <= l)
// softened and modulated by the zone.
//
// A small Mamdani system with two inputs and one output:
//   - zone: red / yellow / green, crisp or as a membership triple (an element on the
//     border of two zones belongs to both);
//   - defect_mm: the zone's smallest accepted defect length (SmallestDefectMm of the
//     guideline: min(max_punctual_mm, max_linear_mm));
//   - resolution_mm_per_px: the required spatial resolution, millimetres of the lens
//     per pixel; smaller is finer.
// Rules "IF zone is Z AND defect_mm is D THEN resolution_mm_per_px is R": the firing
// strength is min(zone degree, D's membership); each rule clips R's membership function
// at its strength; the clipped sets are aggregated with max; the output is the centroid
// of the aggregate, integrated with the trapezoidal rule on grid_points equally spaced
// points of the output universe.
//
// File format "cadinspect.lens_rules/1" (data/lens/resolution_rules.json):
//   {"format": "cadinspect.lens_rules/1",
//    "grid_points": 2001,                          (optional, >= 3)
//    "defect_mm": {"universe": [lo, hi],
//                  "terms": [{"name": "small", "trapezoid": [a, b, c, d]},
//                            {"name": "medium", "triangle": [a, b, c]}, ...]},
//    "resolution_mm_per_px": {"universe": [lo, hi], "terms": [...]},
//    "rules": [{"zone": "red", "defect": "small", "resolution": "finest"}, ...]}
// A triangle needs a <= b <= c and a < c; a trapezoid a <= b <= c <= d and a < d (a = b
// or c = d make a shoulder). Output terms must overlap their universe.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "cadinspect/inspect/lens/guideline.h"

namespace cadinspect {

// A triangular (b == c) or trapezoidal membership function: 0 outside (a, d), 1 on
// [b, c], linear in between (a vertical side where a == b or c == d).
struct MembershipFunction {
  std::string name;
  double a = 0, b = 0, c = 0, d = 0;
  double operator()(double x) const;
};

struct FuzzyVariable {
  std::string name;
  double lo = 0, hi = 1;  // the universe of discourse
  std::vector<MembershipFunction> terms;
  // Index of the term called `name`, -1 if none.
  int Find(const std::string& name) const;
};

struct FuzzyRule {
  LensZone zone = LensZone::kRed;
  int defect_term = 0;      // index into FuzzyResolutionSystem::defect.terms
  int resolution_term = 0;  // index into FuzzyResolutionSystem::resolution.terms
};

struct FuzzyResolutionSystem {
  FuzzyVariable defect;      // "defect_mm"
  FuzzyVariable resolution;  // "resolution_mm_per_px"
  std::vector<FuzzyRule> rules;
  int grid_points = 2001;
  std::string source;  // the file it was read from (for messages and reports)
};

// The membership of a crisp zone: 1 for it, 0 for the others.
std::array<double, kLensZoneCount> CrispZone(LensZone zone);

struct FiredRule {
  int rule = 0;           // index into FuzzyResolutionSystem::rules
  double strength = 0;    // min(zone degree, defect membership), in (0, 1]
  std::string text;       // "IF zone is red AND defect_mm is medium THEN ... is fine"
};

struct FuzzyResolutionResult {
  // The centroid, mm/px; NaN when no rule fires (then `note` says so).
  double mm_per_px = 0;
  double defect_mm = 0;      // the input as used, after clamping
  bool clamped = false;      // the defect input lay outside its universe
  std::string note;          // why it was clamped / why nothing fired; empty otherwise
  std::vector<FiredRule> fired;  // rules with strength > 0, in rule order
};

// Reads and checks a rule file. InputError(file, key, ...) for: a missing key or wrong
// type, a membership function that is not monotone (a <= b <= c [<= d]) or is empty, an
// empty or inverted universe, duplicate term names, an empty rule set, and a rule with
// an unknown zone or linguistic term ("rules[3].defect": unknown term "huge" ...).
FuzzyResolutionSystem ReadFuzzyRules(const std::filesystem::path& path);
// The same from text; `file` names it in messages.
FuzzyResolutionSystem ParseFuzzyRules(const std::string& text, const std::string& file);

// Runs the system. zone_degrees: memberships of red, yellow, green, each in [0, 1]
// (InputError("<fuzzy resolution>", "zone", ...) otherwise). A defect outside the
// universe of defect_mm is clamped to it (result.clamped, result.note); a NaN defect
// is an InputError.
FuzzyResolutionResult EvaluateFuzzyResolution(
    const FuzzyResolutionSystem& system, const std::array<double, kLensZoneCount>& zone_degrees,
    double smallest_defect_mm);
FuzzyResolutionResult EvaluateFuzzyResolution(const FuzzyResolutionSystem& system,
                                              LensZone zone, double smallest_defect_mm);
// For the guideline's limits of `zone` (SmallestDefectMm).
FuzzyResolutionResult EvaluateFuzzyResolution(const FuzzyResolutionSystem& system,
                                              const LensGuideline& guideline, LensZone zone);

// The crisp value of EvaluateFuzzyResolution(system, zone, smallest_defect_mm).
double RequiredResolutionMmPerPx(const FuzzyResolutionSystem& system, LensZone zone,
                                 double smallest_defect_mm);

// "IF zone is red AND defect_mm is medium THEN resolution_mm_per_px is fine".
std::string DescribeRule(const FuzzyResolutionSystem& system, int rule);

}  // namespace cadinspect
