// Test helper: publish a model version into a repository the way docs/server.md says a
// deployment must (write <model>/.<v>.tmp, then rename it to <model>/<v>), so that a
// watching server never sees a half-written version.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

namespace adpro::testing {

// Copies config.json and model.safetensors of `source_version` into `model_dir`/<version>;
// `spoil`, when given, may damage the copy before it is renamed into place.
inline void PublishModelVersion(const std::filesystem::path& source_version, const std::filesystem::path& model_dir,
                                std::uint64_t version,
                                const std::function<void(const std::filesystem::path&)>& spoil = {}) {
  namespace fs = std::filesystem;
  const fs::path tmp = model_dir / ("." + std::to_string(version) + ".tmp");
  fs::create_directories(tmp);
  for (const char* f : {"config.json", "model.safetensors"}) fs::copy_file(source_version / f, tmp / f);
  if (spoil) spoil(tmp);
  fs::rename(tmp, model_dir / std::to_string(version));
}

}  // namespace adpro::testing
