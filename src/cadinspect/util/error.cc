#include "cadinspect/util/error.h"

#include <sstream>
#include <utility>

namespace cadinspect {
namespace {

std::string Format(const std::string& file, const std::string& key, const std::string& expected) {
  std::string message = file;
  if (!key.empty()) message += ": key '" + key + "'";
  message += ": " + expected;
  return message;
}

}  // namespace

InputError::InputError(std::string file, std::string key, std::string expected)
    : std::runtime_error(Format(file, key, expected)),
      file_(std::move(file)),
      key_(std::move(key)),
      expected_(std::move(expected)) {}

std::string MessageNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

}  // namespace cadinspect
