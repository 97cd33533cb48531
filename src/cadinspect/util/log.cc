#include "cadinspect/util/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <cstdlib>
#include <memory>

namespace cadinspect {

spdlog::logger& Log() {
  static std::shared_ptr<spdlog::logger> logger = [] {
    auto made = std::make_shared<spdlog::logger>(
        "cadinspect", std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
    made->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
    const char* level = std::getenv("CADINSPECT_LOG_LEVEL");
    made->set_level(level ? spdlog::level::from_str(level) : spdlog::level::info);
    return made;
  }();
  return *logger;
}

void SetLogLevel(const std::string& level) { Log().set_level(spdlog::level::from_str(level)); }

}  // namespace cadinspect
