// Logging setup shared by every adpro executable. Logging itself goes through spdlog
// directly (spdlog::info(...)); this only turns a level name from the command line or a
// config file into spdlog's level, with an error that names the accepted values.
#pragma once

#include <string>

#include "adpro/status.h"

namespace adpro {

// The names accepted by SetLogLevel, for help texts: "trace|debug|info|warn|error|critical|off".
const char* LogLevelNames();

// Sets the level of spdlog's default logger (which writes to stderr in every adpro tool).
Status SetLogLevel(const std::string& level_name);

}  // namespace adpro
