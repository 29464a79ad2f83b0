// ParseServerConfig: the server's YAML (deploy/server.yaml). Any text gives a config or a
// status, never an exception or a crash.
#include <cstddef>
#include <cstdint>
#include <string>

#include "server_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto config = adpro::server::ParseServerConfig(text, "/nonexistent/deploy");
  (void)config;
  return 0;
}
