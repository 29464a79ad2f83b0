// The model versions a server holds in memory, and which one serves each model name.
// Requests resolve (name, version) once, at admission, and keep the shared_ptr for their
// whole life: a swap changes what new requests get, never what a running request uses, and
// a version is freed when the registry and its last request have both let go of it.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "adpro/serving/served_model.h"
#include "adpro/status.h"

namespace adpro {

struct ModelRegistryOptions {
  std::string default_model;          // the name an empty request model_name means
  std::size_t max_loaded_versions = 4;  // per name; the serving and previous versions always stay
};

struct LoadedVersion {
  std::string name;
  std::uint64_t version = 0;
  bool serving = false;
};

class ModelRegistry {
 public:
  explicit ModelRegistry(ModelRegistryOptions options);

  // Adds a checked version and makes it the one serving its name; the version it replaces
  // becomes the rollback target.
  void Serve(std::shared_ptr<const ServedModel> model);
  // Adds a checked version without serving it (a request may pin it).
  void Add(std::shared_ptr<const ServedModel> model);
  // Serves the version that served before the last swap. kNotFound when there is none.
  Status Rollback(const std::string& name);
  // Forgets a loaded version that is not serving (its folder was removed); requests still
  // using it keep it alive until they end. kFailedPrecondition for the serving version.
  Status Remove(const std::string& name, std::uint64_t version);
  // Serves an already loaded version. kNotFound when it is not loaded.
  Status ServeLoaded(const std::string& name, std::uint64_t version);

  // Empty name: the default model; version 0: the serving version. kModelUnavailable, with
  // what is loaded, when nothing matches.
  StatusOr<std::shared_ptr<const ServedModel>> Resolve(const std::string& name, std::uint64_t version) const;

  std::shared_ptr<const ServedModel> Serving(const std::string& name) const;  // nullptr if none
  std::vector<LoadedVersion> Loaded() const;
  const std::string& default_model() const { return options_.default_model; }

 private:
  struct Entry {
    std::map<std::uint64_t, std::shared_ptr<const ServedModel>> versions;
    std::uint64_t serving = 0;
    std::vector<std::uint64_t> history;  // versions served before, oldest first
  };
  void AddLocked(std::shared_ptr<const ServedModel> model);
  void TrimLocked(Entry& entry);

  const ModelRegistryOptions options_;
  mutable std::mutex mutex_;  // guards models_
  std::map<std::string, Entry> models_;
};

}  // namespace adpro
