#include "cadinspect/io/truth_json.h"

#include "cadinspect/io/json_pose.h"

namespace cadinspect {

std::string ToString(PartState state) {
  switch (state) {
    case PartState::kPresent: return "present";
    case PartState::kMissing: return "missing";
    case PartState::kMisplaced: return "misplaced";
    case PartState::kWrongPart: return "wrong_part";
  }
  return "present";
}

std::optional<PartState> PartStateFromString(const std::string& text) {
  if (text == "present") return PartState::kPresent;
  if (text == "missing") return PartState::kMissing;
  if (text == "misplaced") return PartState::kMisplaced;
  if (text == "wrong_part") return PartState::kWrongPart;
  return std::nullopt;
}

std::map<std::string, PartTruth> ParseTruthParts(const JsonNode& parts) {
  std::map<std::string, PartTruth> out;
  if (!parts.IsObject()) parts.Fail("expected an object of parts");
  for (const std::string& name : parts.Keys()) {
    const JsonNode node = parts[name];
    if (!node.IsObject()) node.Fail("expected an object with a 'state'");
    PartTruth part;
    const std::string state = node["state"].AsString();
    const auto parsed = PartStateFromString(state);
    if (!parsed)
      node["state"].Fail("expected present, missing, misplaced or wrong_part, got \"" + state + "\"");
    part.state = *parsed;
    part.note = node.GetString("note", "");
    out[name] = part;
  }
  return out;
}

Truth ParseTruth(const JsonNode& root) {
  root.ExpectFormat(kTruthFormat);
  Truth truth;
  truth.parts = ParseTruthParts(root["parts"]);
  if (const auto poses = root.Find("cam_from_world")) {
    if (!poses->IsObject()) poses->Fail("expected an object of poses by view id");
    for (const std::string& id : poses->Keys()) truth.cam_from_world[id] = ParsePose((*poses)[id]);
  }
  if (const auto errors = root.Find("reprojection_error_px")) {
    if (!errors->IsObject()) errors->Fail("expected an object of numbers by view id");
    for (const std::string& id : errors->Keys()) {
      const double value = (*errors)[id].AsFiniteDouble();
      if (value < 0) (*errors)[id].Fail("expected a non-negative number");
      truth.reprojection_error_px[id] = value;
    }
  }
  for (auto it = root.value().begin(); it != root.value().end(); ++it) {
    if (it.key() != "format" && it.key() != "parts" && it.key() != "cam_from_world" &&
        it.key() != "reprojection_error_px")
      truth.extra[it.key()] = it.value();
  }
  return truth;
}

Truth ReadTruthJson(const std::filesystem::path& path) { return ParseTruth(JsonNode::Load(path)); }

Json TruthToJson(const Truth& truth) {
  Json json = truth.extra.is_object() ? truth.extra : Json::object();
  json["format"] = kTruthFormat;
  Json parts = Json::object();
  for (const auto& [name, part] : truth.parts) {
    Json entry = {{"state", ToString(part.state)}};
    if (!part.note.empty()) entry["note"] = part.note;
    parts[name] = entry;
  }
  json["parts"] = parts;
  Json poses = Json::object();
  for (const auto& [id, pose] : truth.cam_from_world) poses[id] = PoseToJson(pose);
  json["cam_from_world"] = poses;
  Json errors = Json::object();
  for (const auto& [id, error] : truth.reprojection_error_px) errors[id] = error;
  json["reprojection_error_px"] = errors;
  return json;
}

}  // namespace cadinspect
