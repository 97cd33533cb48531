#include "cadinspect/util/json.h"

#include <cmath>
#include <limits>

#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {

JsonNode JsonNode::Parse(const std::string& text, const std::string& file) {
  auto root = std::make_shared<Json>();
  try {
    *root = Json::parse(text);
  } catch (const Json::exception& e) {  // parse_error, and out_of_range for numbers too large

    std::string detail = e.what();
    const auto at = detail.find("parse error");
    if (at != std::string::npos) detail = detail.substr(at);
    throw InputError(file, "", "not valid JSON (" + detail + ")");
  }
  const Json* node = root.get();
  return JsonNode(std::move(root), node, std::make_shared<const std::string>(file), "");
}

JsonNode JsonNode::Load(const std::filesystem::path& path) {
  return Parse(ReadFileToString(path), path.string());
}

void JsonNode::Fail(const std::string& expected) const {
  throw InputError(*file_, key_.empty() ? "<root>" : key_, expected);
}

void JsonNode::ExpectFormat(const char* format) const {
  if (!IsObject()) Fail("expected a JSON object");
  const std::string found = (*this)["format"].AsString();
  if (found != format) (*this)["format"].Fail(std::string("expected \"") + format + "\", got \"" + found + "\"");
}

bool JsonNode::Has(const std::string& key) const {
  return node_->is_object() && node_->contains(key);
}

JsonNode JsonNode::operator[](const std::string& key) const {
  if (!node_->is_object()) Fail("expected an object");
  const auto it = node_->find(key);
  const std::string path = key_.empty() ? key : key_ + "." + key;
  if (it == node_->end()) throw InputError(*file_, path, "missing required key");
  return JsonNode(root_, &*it, file_, path);
}

std::optional<JsonNode> JsonNode::Find(const std::string& key) const {
  if (!Has(key)) return std::nullopt;
  return (*this)[key];
}

JsonNode JsonNode::At(std::size_t index) const {
  if (!node_->is_array()) Fail("expected an array");
  const std::string path = key_ + "[" + std::to_string(index) + "]";
  if (index >= node_->size()) throw InputError(*file_, path, "index out of range");
  return JsonNode(root_, &(*node_)[index], file_, path);
}

std::size_t JsonNode::Size() const {
  if (!node_->is_array() && !node_->is_object()) Fail("expected an array or an object");
  return node_->size();
}

std::vector<std::string> JsonNode::Keys() const {
  if (!node_->is_object()) Fail("expected an object");
  std::vector<std::string> keys;
  for (auto it = node_->begin(); it != node_->end(); ++it) keys.push_back(it.key());
  return keys;
}

double JsonNode::AsDouble() const {
  if (!node_->is_number()) Fail("expected a number");
  return node_->get<double>();
}

double JsonNode::AsFiniteDouble() const {
  const double value = AsDouble();
  if (!std::isfinite(value)) Fail("expected a finite number");
  return value;
}

int JsonNode::AsInt() const {
  if (node_->is_number_integer()) {
    const auto value = node_->get<long long>();
    if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max())
      Fail("integer out of range");
    return static_cast<int>(value);
  }
  if (node_->is_number_float()) {
    const double value = node_->get<double>();
    if (value == std::floor(value) && std::abs(value) < 2e9) return static_cast<int>(value);
  }
  Fail("expected an integer");
}

bool JsonNode::AsBool() const {
  if (!node_->is_boolean()) Fail("expected true or false");
  return node_->get<bool>();
}

std::string JsonNode::AsString() const {
  if (!node_->is_string()) Fail("expected a string");
  return node_->get<std::string>();
}

std::vector<double> JsonNode::AsDoubles(std::size_t count) const {
  const std::string what =
      count > 0 ? "expected an array of " + std::to_string(count) + " numbers"
                : "expected an array of numbers";
  if (!node_->is_array()) Fail(what);
  if (count > 0 && node_->size() != count) Fail(what + ", got " + std::to_string(node_->size()));
  std::vector<double> values;
  values.reserve(node_->size());
  for (const auto& element : *node_) {
    if (!element.is_number()) Fail(what);
    const double value = element.get<double>();
    if (!std::isfinite(value)) Fail(what + " (finite)");
    values.push_back(value);
  }
  return values;
}

double JsonNode::GetDouble(const std::string& key, double fallback) const {
  const auto child = Find(key);
  return child ? child->AsFiniteDouble() : fallback;
}

std::string JsonNode::GetString(const std::string& key, const std::string& fallback) const {
  const auto child = Find(key);
  return child ? child->AsString() : fallback;
}

bool JsonNode::GetBool(const std::string& key, bool fallback) const {
  const auto child = Find(key);
  return child ? child->AsBool() : fallback;
}

void WriteJsonFile(const std::filesystem::path& path, const Json& json) {
  WriteFileAtomically(path, json.dump(1) + "\n");
}

}  // namespace cadinspect
