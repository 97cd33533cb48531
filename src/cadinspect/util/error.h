// The three kinds of failure (docs/ARCHITECTURE.md):
//  - InternalError: a caller's bug, thrown by CADINSPECT_CHECK with file:line;
//  - InputError: bad input or configuration; names the file, the key and what was
//    expected. The CLI prints it on one line and exits 2;
//  - expected outcomes (no inliers, not inspectable) are values in result structs,
//    never exceptions.
// RuntimeError is for failures of the environment (cannot write a file): exit 1.
#pragma once

#include <stdexcept>
#include <string>

namespace cadinspect {

class InternalError : public std::logic_error {
 public:
  explicit InternalError(const std::string& what) : std::logic_error(what) {}
};

class InputError : public std::runtime_error {
 public:
  // file: the file (or "<option>" for a command-line option); key: the JSON key path
  // or option name, may be empty; expected: what was expected, or what is wrong.
  InputError(std::string file, std::string key, std::string expected);

  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }
  const std::string& expected() const { return expected_; }

 private:
  std::string file_;
  std::string key_;
  std::string expected_;
};

class RuntimeError : public std::runtime_error {
 public:
  explicit RuntimeError(const std::string& what) : std::runtime_error(what) {}
};

// A number as an ostream writes it by default (6 significant digits: 0.25, 1e+06), for
// messages such as "expected <= 0.25, got 0.3".
std::string MessageNumber(double value);

}  // namespace cadinspect
