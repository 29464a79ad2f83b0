#include "adpro/serving/model_registry.h"

#include <algorithm>

namespace adpro {

ModelRegistry::ModelRegistry(ModelRegistryOptions options) : options_(std::move(options)) {}

void ModelRegistry::AddLocked(std::shared_ptr<const ServedModel> model) {
  Entry& entry = models_[model->name];
  entry.versions[model->version] = std::move(model);
}

void ModelRegistry::TrimLocked(Entry& entry) {
  const std::uint64_t previous = entry.history.empty() ? 0 : entry.history.back();
  while (entry.versions.size() > std::max<std::size_t>(options_.max_loaded_versions, 2)) {
    auto victim = std::find_if(entry.versions.begin(), entry.versions.end(), [&](const auto& kv) {
      return kv.first != entry.serving && kv.first != previous;
    });
    if (victim == entry.versions.end()) break;
    entry.versions.erase(victim);  // requests still running on it keep their own reference
  }
}

void ModelRegistry::Serve(std::shared_ptr<const ServedModel> model) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string name = model->name;
  const std::uint64_t version = model->version;
  AddLocked(std::move(model));
  Entry& entry = models_[name];
  if (entry.serving != 0 && entry.serving != version) entry.history.push_back(entry.serving);
  entry.serving = version;
  TrimLocked(entry);
}

void ModelRegistry::Add(std::shared_ptr<const ServedModel> model) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string name = model->name;
  AddLocked(std::move(model));
  TrimLocked(models_[name]);
}

Status ModelRegistry::Rollback(const std::string& name) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = models_.find(name);
  if (it == models_.end()) return NotFound("model '" + name + "' is not loaded");
  Entry& entry = it->second;
  while (!entry.history.empty() && entry.versions.count(entry.history.back()) == 0) entry.history.pop_back();
  if (entry.history.empty()) return NotFound("model '" + name + "' has no earlier version to roll back to");
  entry.serving = entry.history.back();
  entry.history.pop_back();
  return Status::Ok();
}

Status ModelRegistry::Remove(const std::string& name, std::uint64_t version) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = models_.find(name);
  if (it == models_.end() || it->second.versions.count(version) == 0) {
    return NotFound("version " + std::to_string(version) + " of model '" + name + "' is not loaded");
  }
  if (it->second.serving == version) {
    return FailedPrecondition("version " + std::to_string(version) + " of model '" + name + "' is serving");
  }
  it->second.versions.erase(version);
  return Status::Ok();
}

Status ModelRegistry::ServeLoaded(const std::string& name, std::uint64_t version) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = models_.find(name);
  if (it == models_.end() || it->second.versions.count(version) == 0) {
    return NotFound("version " + std::to_string(version) + " of model '" + name + "' is not loaded");
  }
  Entry& entry = it->second;
  if (entry.serving != version) entry.history.push_back(entry.serving);
  entry.serving = version;
  return Status::Ok();
}

StatusOr<std::shared_ptr<const ServedModel>> ModelRegistry::Resolve(const std::string& name,
                                                                    std::uint64_t version) const {
  const std::string& wanted = name.empty() ? options_.default_model : name;
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = models_.find(wanted);
  if (it == models_.end() || it->second.serving == 0) {
    return Status(StatusCode::kModelUnavailable, "model_name: '" + wanted + "' is not served here");
  }
  const Entry& entry = it->second;
  const std::uint64_t v = version == 0 ? entry.serving : version;
  auto found = entry.versions.find(v);
  if (found == entry.versions.end()) {
    std::string loaded;
    for (const auto& kv : entry.versions) loaded += (loaded.empty() ? "" : ", ") + std::to_string(kv.first);
    return Status(StatusCode::kModelUnavailable, "model_version: version " + std::to_string(v) + " of '" + wanted +
                                                     "' is not loaded (loaded: " + loaded + ")");
  }
  return found->second;
}

std::shared_ptr<const ServedModel> ModelRegistry::Serving(const std::string& name) const {
  const std::string& wanted = name.empty() ? options_.default_model : name;
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = models_.find(wanted);
  if (it == models_.end()) return nullptr;
  auto found = it->second.versions.find(it->second.serving);
  return found == it->second.versions.end() ? nullptr : found->second;
}

std::vector<LoadedVersion> ModelRegistry::Loaded() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<LoadedVersion> out;
  for (const auto& [name, entry] : models_) {
    for (const auto& kv : entry.versions) out.push_back({name, kv.first, kv.first == entry.serving});
  }
  return out;
}

}  // namespace adpro
