#include "cadinspect/inspect/lens/fuzzy_resolution.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

constexpr const char* kRulesFormat = "cadinspect.lens_rules/1";

std::string TermList(const FuzzyVariable& variable) {
  std::string list;
  for (const auto& term : variable.terms) list += (list.empty() ? "" : ", ") + term.name;
  return list;
}

MembershipFunction ReadTerm(const JsonNode& node) {
  if (!node.IsObject()) node.Fail("expected an object with \"name\" and \"triangle\" or \"trapezoid\"");
  MembershipFunction term;
  term.name = node["name"].AsString();
  if (term.name.empty()) node["name"].Fail("expected a non-empty term name");
  const bool triangle = node.Has("triangle");
  const bool trapezoid = node.Has("trapezoid");
  if (triangle == trapezoid)
    node.Fail("expected exactly one of \"triangle\" [a, b, c] or \"trapezoid\" [a, b, c, d]");
  if (triangle) {
    const JsonNode points = node["triangle"];
    const auto v = points.AsDoubles(3);
    if (!(v[0] <= v[1] && v[1] <= v[2]))
      points.Fail("expected a <= b <= c, got [" + MessageNumber(v[0]) + ", " + MessageNumber(v[1]) + ", " +
                  MessageNumber(v[2]) + "]");
    if (!(v[0] < v[2])) points.Fail("expected a < c (an empty triangle)");
    term.a = v[0];
    term.b = term.c = v[1];
    term.d = v[2];
  } else {
    const JsonNode points = node["trapezoid"];
    const auto v = points.AsDoubles(4);
    if (!(v[0] <= v[1] && v[1] <= v[2] && v[2] <= v[3]))
      points.Fail("expected a <= b <= c <= d, got [" + MessageNumber(v[0]) + ", " + MessageNumber(v[1]) +
                  ", " + MessageNumber(v[2]) + ", " + MessageNumber(v[3]) + "]");
    if (!(v[0] < v[3])) points.Fail("expected a < d (an empty trapezoid)");
    term.a = v[0];
    term.b = v[1];
    term.c = v[2];
    term.d = v[3];
  }
  return term;
}

FuzzyVariable ReadVariable(const JsonNode& root, const std::string& name) {
  const JsonNode node = root[name];
  if (!node.IsObject()) node.Fail("expected an object with \"universe\" and \"terms\"");
  FuzzyVariable variable;
  variable.name = name;
  const JsonNode universe = node["universe"];
  const auto range = universe.AsDoubles(2);
  if (!(range[0] < range[1]))
    universe.Fail("expected [lo, hi] with lo < hi, got [" + MessageNumber(range[0]) + ", " +
                  MessageNumber(range[1]) + "]");
  variable.lo = range[0];
  variable.hi = range[1];
  const JsonNode terms = node["terms"];
  if (!terms.IsArray() || terms.Size() == 0) terms.Fail("expected a non-empty array of terms");
  for (std::size_t i = 0; i < terms.Size(); ++i) {
    const JsonNode term_node = terms.At(i);
    MembershipFunction term = ReadTerm(term_node);
    if (variable.Find(term.name) >= 0)
      term_node["name"].Fail("duplicate term \"" + term.name + "\"");
    if (!(std::max(term.a, variable.lo) < std::min(term.d, variable.hi)))
      term_node.Fail("the term \"" + term.name + "\" does not overlap the universe [" +
                     MessageNumber(variable.lo) + ", " + MessageNumber(variable.hi) + "]");
    variable.terms.push_back(std::move(term));
  }
  return variable;
}

int ReadTermName(const JsonNode& rule, const std::string& key, const FuzzyVariable& variable) {
  const JsonNode node = rule[key];
  const std::string name = node.AsString();
  const int index = variable.Find(name);
  if (index < 0)
    node.Fail("unknown term \"" + name + "\" of " + variable.name + " (known: " +
              TermList(variable) + ")");
  return index;
}

}  // namespace

double MembershipFunction::operator()(double x) const {
  if (!(x >= a && x <= d)) return 0.0;
  if (x >= b && x <= c) return 1.0;
  if (x < b) return (x - a) / (b - a);  // here a <= x < b, so b > a
  return (d - x) / (d - c);             // here c < x <= d, so d > c
}

int FuzzyVariable::Find(const std::string& term_name) const {
  for (std::size_t i = 0; i < terms.size(); ++i)
    if (terms[i].name == term_name) return static_cast<int>(i);
  return -1;
}

std::array<double, kLensZoneCount> CrispZone(LensZone zone) {
  std::array<double, kLensZoneCount> degrees{};
  degrees[static_cast<int>(zone)] = 1.0;
  return degrees;
}

FuzzyResolutionSystem ParseFuzzyRules(const std::string& text, const std::string& file) {
  const JsonNode root = JsonNode::Parse(text, file);
  root.ExpectFormat(kRulesFormat);
  FuzzyResolutionSystem system;
  system.source = file;
  if (const auto grid = root.Find("grid_points")) {
    system.grid_points = grid->AsInt();
    if (system.grid_points < 3 || system.grid_points > 1000000)
      grid->Fail("expected an integer in [3, 1000000], got " + std::to_string(system.grid_points));
  }
  system.defect = ReadVariable(root, "defect_mm");
  system.resolution = ReadVariable(root, "resolution_mm_per_px");
  const JsonNode rules = root["rules"];
  if (!rules.IsArray()) rules.Fail("expected an array of rules");
  if (rules.Size() == 0) rules.Fail("expected at least one rule (the rule set is empty)");
  for (std::size_t i = 0; i < rules.Size(); ++i) {
    const JsonNode node = rules.At(i);
    if (!node.IsObject()) node.Fail("expected an object with \"zone\", \"defect\", \"resolution\"");
    FuzzyRule rule;
    const JsonNode zone = node["zone"];
    rule.zone = LensZoneFromString(zone.AsString(), file, zone.key());
    rule.defect_term = ReadTermName(node, "defect", system.defect);
    rule.resolution_term = ReadTermName(node, "resolution", system.resolution);
    system.rules.push_back(rule);
  }
  return system;
}

FuzzyResolutionSystem ReadFuzzyRules(const std::filesystem::path& path) {
  return ParseFuzzyRules(ReadFileToString(path), path.string());
}

std::string DescribeRule(const FuzzyResolutionSystem& system, int rule) {
  CADINSPECT_CHECK(rule >= 0 && rule < static_cast<int>(system.rules.size())) << rule;
  const FuzzyRule& r = system.rules[rule];
  return "IF zone is " + ToString(r.zone) + " AND " + system.defect.name + " is " +
         system.defect.terms.at(r.defect_term).name + " THEN " + system.resolution.name +
         " is " + system.resolution.terms.at(r.resolution_term).name;
}

FuzzyResolutionResult EvaluateFuzzyResolution(
    const FuzzyResolutionSystem& system, const std::array<double, kLensZoneCount>& zone_degrees,
    double smallest_defect_mm) {
  for (int z = 0; z < kLensZoneCount; ++z) {
    if (!(zone_degrees[z] >= 0.0 && zone_degrees[z] <= 1.0))
      throw InputError("<fuzzy resolution>", "zone",
                       "expected memberships in [0, 1], got " + MessageNumber(zone_degrees[z]) +
                           " for " + ToString(static_cast<LensZone>(z)));
  }
  if (std::isnan(smallest_defect_mm))
    throw InputError("<fuzzy resolution>", "smallest_defect_mm", "expected a number, got NaN");
  CADINSPECT_CHECK_GE(system.grid_points, 3);

  FuzzyResolutionResult result;
  result.defect_mm = std::clamp(smallest_defect_mm, system.defect.lo, system.defect.hi);
  if (result.defect_mm != smallest_defect_mm) {
    result.clamped = true;
    result.note = system.defect.name + " " + MessageNumber(smallest_defect_mm) +
                  " lies outside the universe [" + MessageNumber(system.defect.lo) + ", " +
                  MessageNumber(system.defect.hi) + "] of " + system.source + ": clamped to " +
                  MessageNumber(result.defect_mm);
  }

  // Firing strengths; the strongest clip per output term is all max aggregation needs.
  std::vector<double> clip(system.resolution.terms.size(), 0.0);
  for (std::size_t i = 0; i < system.rules.size(); ++i) {
    const FuzzyRule& rule = system.rules[i];
    const double strength =
        std::min(zone_degrees[static_cast<int>(rule.zone)],
                 system.defect.terms.at(rule.defect_term)(result.defect_mm));
    if (strength <= 0) continue;
    result.fired.push_back({static_cast<int>(i), strength, DescribeRule(system, static_cast<int>(i))});
    double& c = clip.at(rule.resolution_term);
    c = std::max(c, strength);
  }

  // Centroid of the aggregate, trapezoidal rule on the grid.
  const int n = system.grid_points;
  const double lo = system.resolution.lo;
  const double step = (system.resolution.hi - lo) / (n - 1);
  double area = 0, moment = 0;
  for (int i = 0; i < n; ++i) {
    const double x = i == n - 1 ? system.resolution.hi : lo + i * step;
    double mu = 0;
    for (std::size_t t = 0; t < clip.size(); ++t)
      if (clip[t] > 0) mu = std::max(mu, std::min(clip[t], system.resolution.terms[t](x)));
    const double w = (i == 0 || i == n - 1) ? 0.5 : 1.0;
    area += w * mu;
    moment += w * mu * x;
  }
  if (!(area > 0)) {
    result.mm_per_px = std::numeric_limits<double>::quiet_NaN();
    if (!result.note.empty()) result.note += "; ";
    result.note += result.fired.empty()
                       ? "no rule fires for this zone and " + system.defect.name + " " +
                             MessageNumber(result.defect_mm)
                       : "the fired output terms have no area on the grid";
    return result;
  }
  result.mm_per_px = moment / area;
  return result;
}

FuzzyResolutionResult EvaluateFuzzyResolution(const FuzzyResolutionSystem& system,
                                              LensZone zone, double smallest_defect_mm) {
  return EvaluateFuzzyResolution(system, CrispZone(zone), smallest_defect_mm);
}

FuzzyResolutionResult EvaluateFuzzyResolution(const FuzzyResolutionSystem& system,
                                              const LensGuideline& guideline, LensZone zone) {
  return EvaluateFuzzyResolution(system, zone, SmallestDefectMm(guideline[zone]));
}

double RequiredResolutionMmPerPx(const FuzzyResolutionSystem& system, LensZone zone,
                                 double smallest_defect_mm) {
  return EvaluateFuzzyResolution(system, zone, smallest_defect_mm).mm_per_px;
}

}  // namespace cadinspect
