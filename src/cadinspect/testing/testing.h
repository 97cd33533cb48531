// Helpers for tests: a fresh temporary folder per test and the shared data folder.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>
#include <functional>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <cstdlib>

#include "cadinspect/util/error.h"

namespace cadinspect::testing {

inline constexpr double kDeg = std::numbers::pi / 180.0;  // one degree, in radians

// The key of the InputError `call` throws, "" when it throws none; with `file`, also
// expects the error to name that file.
inline std::string InputErrorKey(const std::function<void()>& call, const std::string& file = "") {
  try {
    call();
  } catch (const InputError& error) {
    if (!file.empty()) {
      EXPECT_EQ(error.file(), file) << error.what();
    }
    return error.key();
  }
  return "";
}

// Expects `call` to throw an InputError whose key is `key`.
inline void ExpectInputErrorKey(const std::function<void()>& call, const std::string& key) {
  try {
    call();
    ADD_FAILURE() << "no InputError for " << key;
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), key) << error.what();
  }
}

// Expects `call` to throw an InputError naming `file` and `key`, saying what was expected,
// its message containing the key and, when given, `fragment`.
inline void ExpectInputErrorAt(const std::function<void()>& call, const std::string& file,
                               const std::string& key, const std::string& fragment = "") {
  try {
    call();
    ADD_FAILURE() << "no InputError for key " << key;
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), file);
    EXPECT_EQ(error.key(), key) << error.what();
    EXPECT_FALSE(error.expected().empty());
    EXPECT_NE(std::string(error.what()).find(key), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
  }
}

// ../shared next to the repository (CADINSPECT_SHARED_DIR at configure time), or the
// folder named by the environment variable CADINSPECT_SHARED_DIR.
inline std::filesystem::path SharedDir() {
  if (const char* env = std::getenv("CADINSPECT_SHARED_DIR")) return env;
  return CADINSPECT_SHARED_DIR;
}

// The repository's root folder (CADINSPECT_REPOSITORY_DIR at configure time), for the
// files the repository itself ships (data/).
inline std::filesystem::path RepositoryDir() { return CADINSPECT_REPOSITORY_DIR; }

inline std::filesystem::path SharedData(const std::string& relative) {
  return SharedDir() / "data" / relative;
}

// Skips the calling test with a clear message when shared data is absent.
#define CADINSPECT_REQUIRE_SHARED(relative)                                               \
  do {                                                                                    \
    if (!std::filesystem::exists(::cadinspect::testing::SharedData(relative)))            \
      GTEST_SKIP() << "shared data not found: "                                           \
                   << ::cadinspect::testing::SharedData(relative).string()                \
                   << " (tests on ../shared/data are skipped without it)";                \
  } while (0)

// A temporary folder removed when the object dies.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = info ? std::string(info->test_suite_name()) + "_" + info->name() : "t";
    for (auto& c : name)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() /
            ("cadinspect_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Decodes RFC 4648 base64 (images embedded in the HTML reports); throws on a bad character.
inline std::string Base64Decode(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  unsigned bits = 0;
  int count = 0;
  for (char c : text) {
    if (c == '=') break;
    const int v = value(c);
    if (v < 0) throw std::runtime_error(std::string("not base64: ") + c);
    bits = bits << 6 | static_cast<unsigned>(v);
    count += 6;
    if (count >= 8) {
      count -= 8;
      out += static_cast<char>(bits >> count & 0xff);
    }
  }
  return out;
}

// Non-overlapping occurrences of needle in haystack.
inline int Count(const std::string& haystack, const std::string& needle) {
  int n = 0;
  for (std::size_t at = haystack.find(needle); at != std::string::npos; at = haystack.find(needle, at + needle.size())) ++n;
  return n;
}

}  // namespace cadinspect::testing
