// Helpers for tests: a fresh temporary folder per test and the shared data folder.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <unistd.h>
#include <cstdlib>

namespace cadinspect::testing {

// ../shared next to the repository (CADINSPECT_SHARED_DIR at configure time), or the
// folder named by the environment variable CADINSPECT_SHARED_DIR.
inline std::filesystem::path SharedDir() {
  if (const char* env = std::getenv("CADINSPECT_SHARED_DIR")) return env;
  return CADINSPECT_SHARED_DIR;
}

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

}  // namespace cadinspect::testing
