// The serving engine (DESIGN.md §4, batching): admission, a pool of registration workers,
// and one batcher thread that encodes and denoises every running request together, one
// predictor step at a time. Requests join the running batch at step boundaries and leave
// it when their own schedule ends (continuous batching), so a 10-step request never waits
// for a 100-step one. No DDS in here: the server turns wire messages into ServeRequests and
// ServeResults into replies; tests drive the engine in-process.
//
// The engine is a composition: a model-agnostic StepBatcher (step_batcher.h: admission,
// queues, deadlines, cancellation, drain, the batching delay, exactly-once completion, on
// an injected Clock) driving the ADP executor (core/src/serving/adp_executor.h: validation,
// registration, encode, step, decode).
//
// Every submitted request completes exactly once, through its callback:
//   kInvalidArgument / kModelUnavailable  at admission (inline, on the caller's thread);
//   kOverloaded                           when the queue is full (inline);
//   kDeadlineExceeded                     when its deadline passes, queued or running;
//   kCancelled                            when CancelClient dropped it (nobody to answer);
//   kInternal                             when shutdown's drain bound ran out, or a failure
//                                         (an exception in its own work included: its
//                                         batch-mates and the engine go on);
//   kOk                                   with the actions.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "adpro/pipeline/policy.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/serving/clock.h"
#include "adpro/serving/model_registry.h"
#include "adpro/status.h"

namespace adpro {

class StepBatcher;
namespace internal {
class AdpExecutor;
}  // namespace internal

struct EngineOptions {
  std::size_t max_batch_size = 32;  // requests in one predictor step
  // An idle batcher waits this long after the first ready request for others to join, so a
  // burst starts as one batch. A running batch never waits: newcomers join at the next step.
  double max_queue_delay_ms = 1.0;
  // As StepBatcherOptions: false waits only for requests already registering or queued.
  bool wait_for_arrivals = false;
  std::size_t max_queue_size = 64;  // admitted, not yet running; beyond: kOverloaded
  // Cores the engine spends: 0 = the CPUs this process may run on (UsableCpuCount: taskset
  // and cpusets count). Requests register on up to `threads` workers at once, and the
  // registrations in progress share the cores: one registering alone uses all of them
  // (latency), `threads` registering at once one each (throughput). No answer depends on it.
  int threads = 0;
  int registration_workers = 0;     // threads that validate, subsample and register; 0 = `threads`
  // Threads that share one predictor step (1 or 2): the batch is split in halves, each
  // stepped and guided on its own core. A request's answer never depends on this.
  // 0 = 2 when `threads` >= 2, else 1.
  int step_threads = 0;
  std::size_t min_split_batch = 4;  // smaller batches run on one thread
  double default_deadline_ms = 10'000;
  double max_deadline_ms = 120'000;
  // The time of deadlines, the batching delay, the drain bound and the timings; null: the
  // steady clock. Tests inject a FakeClock (clock.h). With another clock than the steady
  // one, leave ServeRequest::received at its default.
  std::shared_ptr<Clock> clock;
  // The batcher's observers (step_batcher.h): the batch size of every predictor step, and a
  // heartbeat about once per heartbeat_period while the batcher's loop turns and no
  // registration has run for longer than heartbeat_prepare_limit (zero: not checked).
  std::function<void(std::size_t batch_size)> on_step;
  std::function<void()> heartbeat;
  std::chrono::steady_clock::duration heartbeat_period = std::chrono::seconds(1);
  std::chrono::steady_clock::duration heartbeat_prepare_limit = std::chrono::steady_clock::duration::zero();
  Status Validate() const;
  // The same with threads, registration_workers and step_threads resolved (none is 0).
  EngineOptions Resolved() const;
};

struct ServeRequest {
  std::string client_key;      // who asked: CancelClient(client_key) drops its work
  PolicyInput input;
  PolicyOptions options;       // options.seed must be set (the server draws one for seed 0)
  double deadline_ms = 0;      // from admission; 0 = EngineOptions::default_deadline_ms
  std::string model_name;      // empty = the registry's default model
  std::uint64_t model_version = 0;  // 0 = the serving version
  // When the request arrived (the server's clock starts at the wire, before conversion);
  // default: Submit's time. Deadlines and total_ms count from here.
  std::chrono::steady_clock::time_point received{};
};

struct ServeTiming {
  double queue_ms = 0;         // waiting for a worker, then for a batch slot
  double registration_ms = 0;  // the worker's part: subsampling, registration, guidance tree
  double encode_ms = 0;        // the batched encode this request was part of
  double denoise_ms = 0;       // first step to last
  double total_ms = 0;         // admission to completion
};

struct ServeResult {
  Status status;
  std::vector<PolicyAction> actions;
  bool registration_ran = false;
  RegistrationResult registration;
  bool inc_used = false;
  IncOutcome inc_outcome = IncOutcome::kNotRequested;
  TwinChoiceOutcome twin_choice = TwinChoiceOutcome::kNotProbed;
  std::string inc_note;
  std::string model_name;
  std::uint64_t model_version = 0;
  ServeTiming timing;
  int steps_run = 0;
  int batch_size = 0;          // the largest batch this request stepped in
};

using ServeCallback = std::function<void(ServeResult)>;

struct EngineLoad {
  std::size_t queue_depth = 0;  // admitted, waiting for a worker or a batch slot
  std::size_t in_flight = 0;    // admitted, not completed (queued ones included)
  std::size_t running = 0;      // in the batch now
};

class InferenceEngine {
 public:
  // `registry` must outlive the engine.
  static StatusOr<std::unique_ptr<InferenceEngine>> Create(const EngineOptions& options, ModelRegistry* registry);
  ~InferenceEngine();  // Shutdown(0)
  InferenceEngine(const InferenceEngine&) = delete;
  InferenceEngine& operator=(const InferenceEngine&) = delete;

  // `done` runs exactly once, inline for refusals, else on an engine thread; it must not
  // block for long (the batcher thread runs it between steps).
  void Submit(ServeRequest request, ServeCallback done);

  // Drops queued and running work of `client_key` (its reply reader has gone away).
  void CancelClient(const std::string& client_key);

  EngineLoad Load() const;
  const EngineOptions& options() const { return options_; }
  FeatureCacheStats feature_cache_stats() const;

  // Stops admitting (kOverloaded "shutting down"), lets admitted work finish for up to
  // `drain`, then ends what is left with kInternal and joins the threads. Idempotent.
  void Shutdown(std::chrono::milliseconds drain);

 private:
  InferenceEngine(const EngineOptions& options, std::unique_ptr<internal::AdpExecutor> executor);

  const EngineOptions options_;
  // Members are destroyed last to first: the batcher, whose threads call the executor, first.
  std::unique_ptr<internal::AdpExecutor> executor_;
  std::unique_ptr<StepBatcher> batcher_;
};

}  // namespace adpro
