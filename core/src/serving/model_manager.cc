#include "adpro/serving/model_manager.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include <spdlog/spdlog.h>

namespace adpro {
namespace {

namespace fs = std::filesystem;

// What identifies a version's files: a refused version is retried when this changes.
std::string FilesSignature(const std::string& directory) {
  std::string out;
  for (const char* name : {"config.json", "model.safetensors"}) {
    std::error_code e;
    const fs::path p = fs::path(directory) / name;
    const auto size = fs::file_size(p, e);
    const auto time = fs::last_write_time(p, e);
    out += std::string(name) + ":" + (e ? "missing" : std::to_string(size) + "@" +
                                                         std::to_string(time.time_since_epoch().count())) + ";";
  }
  return out;
}

}  // namespace

const char* VersionStateName(VersionState state) {
  switch (state) {
    case VersionState::kAvailable: return "available";
    case VersionState::kLoading: return "loading";
    case VersionState::kServing: return "serving";
    case VersionState::kLoaded: return "loaded";
    case VersionState::kRefused: return "refused";
  }
  return "unknown";
}

ModelManager::ModelManager(ModelManagerOptions options, ModelRegistry* registry)
    : options_(std::move(options)), registry_(registry) {
  loader_ = std::thread([this] { LoaderLoop(); });
  if (options_.poll_interval_s > 0) poller_ = std::thread([this] { PollLoop(); });
}

ModelManager::~ModelManager() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (poller_.joinable()) poller_.join();
  loader_.join();
}

void ModelManager::Submit(Task task) {
  std::lock_guard<std::mutex> lock(mutex_);
  tasks_.push_back(std::move(task));
  cv_.notify_all();
}

void ModelManager::LoaderLoop() {
  pthread_setname_np(pthread_self(), "adpro-loader");
  // Loading reads and checks megabytes and runs a canary: on a small machine that must not
  // take the CPU from requests being served (B5 measures the latency around swaps).
  setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), options_.loader_nice);
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || !tasks_.empty(); });
    if (tasks_.empty()) return;
    Task task = std::move(tasks_.front());
    tasks_.pop_front();
    lock.unlock();
    task();
    lock.lock();
  }
}

void ModelManager::PollLoop() {
  pthread_setname_np(pthread_self(), "adpro-poller");
  const auto period = std::chrono::duration<double>(options_.poll_interval_s);
  std::unique_lock<std::mutex> lock(mutex_);
  while (!cv_.wait_for(lock, period, [&] { return stop_; })) {
    const bool idle = tasks_.empty();
    lock.unlock();
    if (idle) RescanAsync();  // never pile up scans behind a slow load
    lock.lock();
  }
}

Status ModelManager::LoadVersion(const RepositoryVersion& v, bool serve) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    loading_ = v.version;
  }
  const std::string signature = FilesSignature(v.directory);
  auto model = LoadServedModel(options_.name, v.version, v.directory);
  std::lock_guard<std::mutex> lock(mutex_);
  loading_ = 0;
  if (!model.ok()) {
    refused_[v.version] = {model.status().message(), signature};
    ++refusals_;
    spdlog::error("model {} version {} refused, version {} keeps serving: {}", options_.name, v.version,
                  registry_->Serving(options_.name) ? registry_->Serving(options_.name)->version : 0,
                  model.status().message());
    return model.status();
  }
  refused_.erase(v.version);
  if (serve) {
    const auto before = registry_->Serving(options_.name);
    registry_->Serve(*model);
    ++swaps_;
    spdlog::info("model {} version {} checked and serving (was {})", options_.name, v.version,
                 before ? std::to_string(before->version) : std::string("none"));
  } else {
    registry_->Add(*model);
  }
  return Status::Ok();
}

StatusOr<std::uint64_t> ModelManager::LoadAndServeOnLoader(std::uint64_t version) {
  StatusOr<RepositoryVersion> v = Status(StatusCode::kNotFound, "");
  if (version == 0) {
    v = NewestRepositoryVersion(options_.repository, options_.name);
  } else {
    auto all = ListRepositoryVersions(options_.repository, options_.name);
    if (!all.ok()) return all.status();
    auto it = std::find_if(all->begin(), all->end(), [&](const RepositoryVersion& r) { return r.version == version; });
    if (it == all->end()) {
      return NotFound("version " + std::to_string(version) + " of '" + options_.name + "' is not in " +
                      options_.repository);
    }
    if (!it->complete) {
      return Status(StatusCode::kFailedPrecondition,
                    "version " + std::to_string(version) + " is incomplete (config.json or model.safetensors missing)");
    }
    v = *it;
  }
  if (!v.ok()) return v.status();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    rolled_back_from_.erase(v->version);  // an explicit load overrides an earlier rollback
  }
  // Already in memory: swap without reloading.
  if (registry_->ServeLoaded(options_.name, v->version).ok()) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++swaps_;
    spdlog::info("model {} version {} serving again (was loaded)", options_.name, v->version);
    return v->version;
  }
  if (Status s = LoadVersion(*v, /*serve=*/true); !s.ok()) return s;
  return v->version;
}

void ModelManager::RescanOnLoader() {
  auto versions = ListRepositoryVersions(options_.repository, options_.name);
  if (!versions.ok()) {
    spdlog::warn("model repository: {}", versions.status().message());
    return;
  }
  // Versions whose folder is gone leave memory (requests using them keep their reference).
  std::set<std::uint64_t> on_disk;
  for (const auto& v : *versions) on_disk.insert(v.version);
  const auto serving = registry_->Serving(options_.name);
  bool serving_removed = false;
  for (const LoadedVersion& l : registry_->Loaded()) {
    if (l.name != options_.name || on_disk.count(l.version) > 0) continue;
    if (l.serving) {
      serving_removed = true;
      continue;
    }
    if (!registry_->Remove(options_.name, l.version).ok()) continue;
    spdlog::info("model {} version {} removed from the repository: unloaded", options_.name, l.version);
  }
  // The newest complete candidate, newest first, skipping refused (unchanged) and rolled-back versions.
  for (auto it = versions->rbegin(); it != versions->rend(); ++it) {
    if (!it->complete) continue;
    const std::uint64_t current = serving ? serving->version : 0;
    if (it->version <= current && !serving_removed) break;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (rolled_back_from_.count(it->version) > 0) continue;
      auto refused = refused_.find(it->version);
      if (refused != refused_.end() && refused->second.signature == FilesSignature(it->directory)) continue;
    }
    if (serving_removed && registry_->ServeLoaded(options_.name, it->version).ok()) {
      spdlog::warn("model {} version {} was removed while serving; version {} serves now", options_.name, current,
                   it->version);
      serving_removed = false;
      break;
    }
    if (LoadVersion(*it, /*serve=*/true).ok()) {
      serving_removed = false;
      break;
    }
  }
  // Once something else serves, a removed version that was serving leaves memory too.
  for (const LoadedVersion& l : registry_->Loaded()) {
    if (l.name == options_.name && !l.serving && on_disk.count(l.version) == 0 &&
        registry_->Remove(options_.name, l.version).ok()) {
      spdlog::info("model {} version {} removed from the repository: unloaded", options_.name, l.version);
    }
  }
  if (serving_removed) {
    spdlog::warn("model {} version {} was removed from the repository and nothing else loads: it keeps serving "
                 "from memory",
                 options_.name, serving ? serving->version : 0);
  }
}

StatusOr<std::uint64_t> ModelManager::LoadAndServe(std::uint64_t version) {
  auto promise = std::make_shared<std::promise<StatusOr<std::uint64_t>>>();
  auto future = promise->get_future();
  Submit([this, version, promise] { promise->set_value(LoadAndServeOnLoader(version)); });
  return future.get();
}

StatusOr<std::uint64_t> ModelManager::Rollback() {
  auto promise = std::make_shared<std::promise<StatusOr<std::uint64_t>>>();
  auto future = promise->get_future();
  Submit([this, promise] {
    const auto before = registry_->Serving(options_.name);
    const Status s = registry_->Rollback(options_.name);
    if (!s.ok()) return promise->set_value(s);
    const auto after = registry_->Serving(options_.name);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (before) rolled_back_from_.insert(before->version);
      ++swaps_;
    }
    spdlog::info("model {}: rolled back from version {} to {}", options_.name, before ? before->version : 0,
                 after ? after->version : 0);
    promise->set_value(after ? after->version : 0);
  });
  return future.get();
}

void ModelManager::Rescan() {
  auto promise = std::make_shared<std::promise<void>>();
  auto future = promise->get_future();
  Submit([this, promise] {
    RescanOnLoader();
    promise->set_value();
  });
  future.get();
}

void ModelManager::RescanAsync() {
  Submit([this] { RescanOnLoader(); });
}

std::vector<VersionStatus> ModelManager::List() const {
  std::map<std::uint64_t, VersionStatus> out;
  auto versions = ListRepositoryVersions(options_.repository, options_.name);
  if (versions.ok()) {
    for (const auto& v : *versions) {
      VersionStatus& s = out[v.version];
      s.version = v.version;
      s.on_disk = true;
      if (!v.complete) {
        s.state = VersionState::kRefused;
        s.message = "incomplete: config.json or model.safetensors missing (write versions elsewhere and rename)";
      }
    }
  }
  for (const LoadedVersion& l : registry_->Loaded()) {
    if (l.name != options_.name) continue;
    VersionStatus& s = out[l.version];
    s.version = l.version;
    s.state = l.serving ? VersionState::kServing : VersionState::kLoaded;
    s.message.clear();
  }
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [version, refusal] : refused_) {
    VersionStatus& s = out[version];
    s.version = version;
    s.state = VersionState::kRefused;
    s.message = refusal.message;
  }
  if (loading_ != 0) out[loading_].version = loading_, out[loading_].state = VersionState::kLoading;
  std::vector<VersionStatus> list;
  for (auto& kv : out) list.push_back(kv.second);
  return list;
}

std::uint64_t ModelManager::serving_version() const {
  const auto serving = registry_->Serving(options_.name);
  return serving ? serving->version : 0;
}

std::uint64_t ModelManager::swaps() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return swaps_;
}

std::uint64_t ModelManager::refusals() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return refusals_;
}

}  // namespace adpro
