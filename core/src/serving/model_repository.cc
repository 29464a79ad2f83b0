#include "adpro/serving/model_repository.h"

#include <algorithm>
#include <filesystem>

namespace adpro {

namespace fs = std::filesystem;

StatusOr<std::vector<RepositoryVersion>> ListRepositoryVersions(const std::string& root, const std::string& model) {
  const fs::path folder = fs::path(root) / model;
  std::error_code error;
  if (!fs::is_directory(folder, error)) return NotFound("model repository: no folder " + folder.string());
  std::vector<RepositoryVersion> out;
  for (const auto& entry : fs::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.size() > 18 || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    if (!entry.is_directory(error)) continue;
    RepositoryVersion v;
    v.version = std::stoull(name);
    if (v.version == 0) continue;
    v.directory = entry.path().string();
    v.complete = fs::is_regular_file(entry.path() / "config.json", error) &&
                 fs::is_regular_file(entry.path() / "model.safetensors", error);
    out.push_back(v);
  }
  if (error) return Internal("model repository: cannot list " + folder.string() + ": " + error.message());
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.version < b.version; });
  return out;
}

StatusOr<RepositoryVersion> NewestRepositoryVersion(const std::string& root, const std::string& model) {
  auto versions = ListRepositoryVersions(root, model);
  if (!versions.ok()) return versions.status();
  for (auto it = versions->rbegin(); it != versions->rend(); ++it) {
    if (it->complete) return *it;
  }
  return NotFound("model repository: no complete version under " + (fs::path(root) / model).string());
}

}  // namespace adpro
