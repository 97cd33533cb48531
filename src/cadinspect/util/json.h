// Reading JSON with errors that name the file, the key path and what was expected
// ("views.json: key 'views[2].cam_from_world': expected 16 numbers").
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace cadinspect {

using Json = nlohmann::json;

// A node of a parsed JSON document that knows its file and key path.
class JsonNode {
 public:
  // InputError(file, "", ...) when the text is not valid JSON.
  static JsonNode Parse(const std::string& text, const std::string& file);
  static JsonNode Load(const std::filesystem::path& path);

  const std::string& file() const { return *file_; }
  const std::string& key() const { return key_; }
  const Json& value() const { return *node_; }

  bool IsObject() const { return node_->is_object(); }
  bool IsArray() const { return node_->is_array(); }
  bool Has(const std::string& key) const;
  // The member `key` of an object. InputError when this is not an object or the key is
  // missing.
  JsonNode operator[](const std::string& key) const;
  std::optional<JsonNode> Find(const std::string& key) const;
  // Element i of an array.
  JsonNode At(std::size_t index) const;
  std::size_t Size() const;  // of an array or object; InputError otherwise
  std::vector<std::string> Keys() const;  // of an object

  double AsDouble() const;
  double AsFiniteDouble() const;
  int AsInt() const;
  bool AsBool() const;
  std::string AsString() const;
  // An array of numbers; with count > 0, of exactly that many.
  std::vector<double> AsDoubles(std::size_t count = 0) const;

  // Shortcuts for members with a default.
  double GetDouble(const std::string& key, double fallback) const;
  std::string GetString(const std::string& key, const std::string& fallback) const;
  bool GetBool(const std::string& key, bool fallback) const;

  [[noreturn]] void Fail(const std::string& expected) const;
  // A document: an object whose "format" is `format` (FORMATS.md). InputError otherwise.
  void ExpectFormat(const char* format) const;

 private:
  JsonNode(std::shared_ptr<const Json> root, const Json* node,
           std::shared_ptr<const std::string> file, std::string key)
      : root_(std::move(root)), node_(node), file_(std::move(file)), key_(std::move(key)) {}

  std::shared_ptr<const Json> root_;
  const Json* node_;
  std::shared_ptr<const std::string> file_;
  std::string key_;
};

// Serialises with two-space indentation and a trailing newline, and writes atomically.
void WriteJsonFile(const std::filesystem::path& path, const Json& json);

}  // namespace cadinspect
