// A model repository laid out as Triton's: <root>/<model>/<version>/{config.json,
// model.safetensors}, versions being positive integers.
//
// The rule that keeps a half-written version from ever being loaded: a version directory
// appears under its final name only when it is complete. Write it as <root>/<model>/.<v>.tmp
// (or anywhere on the same file system), then rename it to <root>/<model>/<v> (rename(2) is
// atomic). Names that are not all digits are ignored, so the temporary never counts; a
// numbered directory without both files is reported as incomplete and skipped.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "adpro/status.h"

namespace adpro {

struct RepositoryVersion {
  std::uint64_t version = 0;
  std::string directory;
  bool complete = false;  // config.json and model.safetensors both present
};

// Every numbered version of `model`, ascending. kNotFound when <root>/<model> is missing.
StatusOr<std::vector<RepositoryVersion>> ListRepositoryVersions(const std::string& root, const std::string& model);

// The newest complete version, or kNotFound naming the folder.
StatusOr<RepositoryVersion> NewestRepositoryVersion(const std::string& root, const std::string& model);

}  // namespace adpro
