// internal: the ADP side of the serving engine, the StepExecutor that the StepBatcher drives
// (DESIGN.md §4). Admit resolves the model and validates the request; Prepare subsamples,
// registers (INC, with the shared FeatureCache) and builds the guidance tree; Start encodes
// the newcomers' observations (per model version; in halves side by side); Step runs one
// batched predictor step per model version (the batch split in halves side by side from
// min_split_batch) and each request's sampler update and guidance; Finish decodes the
// actions into a ServeResult, and Deliver hands it to the request's callback.
//
// Batching never changes an answer: the predictor kernel gives every request the same
// numbers whatever its batch (dense.h), and each job's noise is its own (denoise_job.h). The
// same property lets Start and Step isolate an exception: a group whose batched encode or
// step throws is run again one request at a time, and only the request that throws alone
// ends (kInternal); an exception in one request's sampler update or guidance ends that one.
#pragma once
#include <atomic>
#include <memory>
#include <optional>
#include <vector>

#include "adpro/pipeline/policy.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/serving/inference_engine.h"
#include "adpro/serving/model_registry.h"
#include "adpro/serving/step_batcher.h"

namespace adpro::internal {

// One ServeRequest on its way through the batcher.
struct AdpItem final : StepItem {
  ServeRequest request;
  ServeCallback done;
  std::shared_ptr<const ServedModel> model;  // resolved at admission, kept to the end
  std::optional<PreparedRequest> prepared;
  std::optional<DenoiseJob> job;
  int max_batch = 0;  // the largest predictor step (requests of one model) it was part of
  ServeResult result;  // built by Finish, handed over by Deliver
};

// Thread-safe as StepExecutor requires: Admit and Prepare may run on several threads at
// once (the registry and the feature cache are thread-safe); the rest runs on the batcher
// thread, or where an item ends.
class AdpExecutor final : public StepExecutor {
 public:
  // Uses options' deadlines, step_threads and min_split_batch. `registry` must outlive it.
  AdpExecutor(const EngineOptions& options, ModelRegistry* registry);
  ~AdpExecutor() override;
  AdpExecutor(const AdpExecutor&) = delete;
  AdpExecutor& operator=(const AdpExecutor&) = delete;

  Status Admit(StepItem& item) override;
  Status Prepare(StepItem& item) override;
  void Start(const std::vector<StepItem*>& items, std::vector<Status>* statuses) override;
  void Step(const std::vector<StepItem*>& items, std::vector<Status>* statuses) override;
  bool Done(const StepItem& item) const override;
  void Finish(StepItem& item, Status status) override;
  void Deliver(std::unique_ptr<StepItem> item) override;

  FeatureCacheStats feature_cache_stats() const { return feature_cache_.Stats(); }

 private:
  // One batched step of items[0, count) (all on `predictor`), the sampler update and guidance
  // of each; statuses[i] for items[i]. `batch` is the size of the whole model group.
  void StepGroup(const NoisePredictor& predictor, AdpItem* const* items, std::size_t count, int batch,
                 Status* statuses);

  const double default_deadline_ms_;
  const double max_deadline_ms_;
  const std::size_t min_split_batch_;
  const int threads_;                 // EngineOptions::threads, resolved
  const bool split_steps_;  // step_threads == 2: a batch's step and the newcomers' encode in halves
  std::atomic<int> registering_{0};   // Prepare calls in progress
  ModelRegistry* const registry_;
  FeatureCache feature_cache_;  // the gripper cloud repeats in every request of a robot
};

}  // namespace adpro::internal
