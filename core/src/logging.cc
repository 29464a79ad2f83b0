#include "adpro/logging.h"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

namespace adpro {

const char* LogLevelNames() { return "trace|debug|info|warn|error|critical|off"; }

Status SetLogLevel(const std::string& level_name) {
  // spdlog::level::from_str maps unknown names to "off", which would silently hide
  // every message: check the name explicitly.
  const auto level = spdlog::level::from_str(level_name);
  if (level == spdlog::level::off && level_name != "off") {
    return InvalidArgument("log level '" + level_name + "' is not one of " + LogLevelNames());
  }
  // Tools print their results on stdout; diagnostics go to stderr.
  static const bool installed = [] {
    spdlog::set_default_logger(spdlog::stderr_color_mt("adpro"));
    return true;
  }();
  (void)installed;
  spdlog::set_level(level);
  return Status::Ok();
}

}  // namespace adpro
