// The one logging facade. Library code logs through it and never prints. The level
// comes from the environment variable CADINSPECT_LOG_LEVEL (trace, debug, info, warn,
// error, off; default info) or SetLogLevel().
#pragma once

#include <spdlog/spdlog.h>

#include <string>

namespace cadinspect {

spdlog::logger& Log();
void SetLogLevel(const std::string& level);

}  // namespace cadinspect
