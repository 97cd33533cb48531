// truth.json (FORMATS.md, "cadinspect.truth/1"): ground truth for evaluation only.
// Never read by inspection.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

inline constexpr const char* kTruthFormat = "cadinspect.truth/1";

enum class PartState { kPresent, kMissing, kMisplaced, kWrongPart };

std::string ToString(PartState state);  // "present", "missing", "misplaced", "wrong_part"
std::optional<PartState> PartStateFromString(const std::string& text);
// Missing, misplaced or wrong part: a positive for scoring.
inline bool IsDefective(PartState state) { return state != PartState::kPresent; }

struct PartTruth {
  PartState state = PartState::kPresent;
  std::string note;
};

struct Truth {
  std::map<std::string, PartTruth> parts;
  std::map<std::string, Rigid3> cam_from_world;         // exact pose per view id
  std::map<std::string, double> reprojection_error_px;  // believed vs exact, RMS
  Json extra = Json::object();  // other keys, kept when writing
};

Truth ParseTruth(const JsonNode& root);
// A truth.json "parts" object (also a sequence truth's).
std::map<std::string, PartTruth> ParseTruthParts(const JsonNode& parts);
Truth ReadTruthJson(const std::filesystem::path& path);
Json TruthToJson(const Truth& truth);

}  // namespace cadinspect
