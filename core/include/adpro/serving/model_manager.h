// Hot swap (issue 7): watches a model repository (model_repository.h) and swaps checked
// versions into the ModelRegistry while the server serves.
//
// A version is loaded and checked off the serving path, on the manager's own low-priority
// thread: every tensor present with its shape, finite values, a config consistent with the
// tensors (NoisePredictor::Load), then a canary inference with finite outputs
// (LoadServedModel). Only then is it swapped in, atomically (ModelRegistry::Serve): requests
// in flight finish on the version they started with, and a version is freed when its last
// request ends. A version that fails any check is refused with a log line and a
// VersionStatus saying why, and the old one keeps serving; it is tried again only when its
// files change.
//
// Triggers: Rescan() (the server calls it on SIGHUP and every poll interval) serves the
// newest complete version if it is newer than the one serving; LoadAndServe / Rollback come
// from the model-control topic.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "adpro/serving/model_registry.h"
#include "adpro/serving/model_repository.h"
#include "adpro/status.h"

namespace adpro {

struct ModelManagerOptions {
  std::string repository;
  std::string name;
  double poll_interval_s = 0;  // > 0: Rescan this often
  int loader_nice = 10;        // the loader thread yields the CPU to serving threads
};

enum class VersionState { kAvailable, kLoading, kServing, kLoaded, kRefused };
const char* VersionStateName(VersionState state);

struct VersionStatus {
  std::uint64_t version = 0;
  VersionState state = VersionState::kAvailable;
  std::string message;  // why it was refused
  bool on_disk = false;
};

class ModelManager {
 public:
  ModelManager(ModelManagerOptions options, ModelRegistry* registry);
  ~ModelManager();
  ModelManager(const ModelManager&) = delete;
  ModelManager& operator=(const ModelManager&) = delete;

  // Loads, checks and serves `version` (0 = the newest complete one). Blocks until done.
  StatusOr<std::uint64_t> LoadAndServe(std::uint64_t version);
  // Serves the version served before the last swap, if it is still in memory (the
  // registry keeps the previous version loaded for this).
  StatusOr<std::uint64_t> Rollback();
  // Serves the newest complete version if it is newer than the serving one and was neither
  // refused (unchanged files) nor rolled back from; drops loaded versions whose folder is
  // gone. Blocks until done.
  void Rescan();
  // Rescan without waiting (for signal handlers' threads and the poller).
  void RescanAsync();

  std::vector<VersionStatus> List() const;
  std::uint64_t serving_version() const;
  std::uint64_t swaps() const;    // successful swaps since start
  std::uint64_t refusals() const;

 private:
  struct Refusal {
    std::string message;
    std::string signature;  // sizes and mtimes of the files when refused
  };
  using Task = std::function<void()>;

  void Submit(Task task);
  void LoaderLoop();
  void PollLoop();
  StatusOr<std::uint64_t> LoadAndServeOnLoader(std::uint64_t version);
  void RescanOnLoader();
  Status LoadVersion(const RepositoryVersion& v, bool serve);

  const ModelManagerOptions options_;
  ModelRegistry* registry_;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable cv_;
  std::deque<Task> tasks_;
  bool stop_ = false;
  std::map<std::uint64_t, Refusal> refused_;
  std::set<std::uint64_t> rolled_back_from_;  // polling does not swap these back in
  std::uint64_t loading_ = 0;
  std::uint64_t swaps_ = 0, refusals_ = 0;
  std::thread loader_, poller_;
};

}  // namespace adpro
