#include "adpro/serving/inference_engine.h"

#include <algorithm>
#include <utility>

#include "adp_executor.h"
#include "adpro/serving/step_batcher.h"
#include "adpro/usable_cpus.h"

namespace adpro {

Status EngineOptions::Validate() const {
  if (max_batch_size < 1 || max_batch_size > 1024) return InvalidArgument("max_batch_size must be in [1, 1024]");
  if (!(max_queue_delay_ms >= 0 && max_queue_delay_ms <= 1000)) {
    return InvalidArgument("max_queue_delay_ms must be in [0, 1000]");
  }
  if (max_queue_size < 1) return InvalidArgument("max_queue_size must be >= 1");
  if (threads < 0 || threads > 256) return InvalidArgument("threads must be in [0, 256] (0 = the usable CPUs)");
  if (registration_workers < 0 || registration_workers > 64) {
    return InvalidArgument("registration_workers must be in [0, 64] (0 = threads)");
  }
  if (step_threads < 0 || step_threads > 2) return InvalidArgument("step_threads must be 0, 1 or 2 (0 = from threads)");
  if (!(max_deadline_ms > 0)) return InvalidArgument("max_deadline_ms must be > 0");
  if (!(default_deadline_ms > 0 && default_deadline_ms <= max_deadline_ms)) {
    return InvalidArgument("default_deadline_ms must be in (0, max_deadline_ms]");
  }
  return Status::Ok();
}

EngineOptions EngineOptions::Resolved() const {
  EngineOptions r = *this;
  if (r.threads == 0) r.threads = UsableCpuCount();
  if (r.registration_workers == 0) r.registration_workers = std::min(r.threads, 64);
  if (r.step_threads == 0) r.step_threads = r.threads >= 2 ? 2 : 1;
  return r;
}

StatusOr<std::unique_ptr<InferenceEngine>> InferenceEngine::Create(const EngineOptions& requested,
                                                                   ModelRegistry* registry) {
  if (Status s = requested.Validate(); !s.ok()) return s;
  const EngineOptions options = requested.Resolved();
  if (registry == nullptr) return InvalidArgument("registry: null");
  std::unique_ptr<InferenceEngine> engine(
      new InferenceEngine(options, std::make_unique<internal::AdpExecutor>(options, registry)));
  StepBatcherOptions batching;
  batching.max_batch_size = options.max_batch_size;
  batching.max_queue_delay_ms = options.max_queue_delay_ms;
  batching.wait_for_arrivals = options.wait_for_arrivals;
  batching.max_queue_size = options.max_queue_size;
  batching.prepare_workers = options.registration_workers;
  batching.clock = options.clock;
  batching.on_step = options.on_step;
  batching.heartbeat = options.heartbeat;
  batching.heartbeat_period = options.heartbeat_period;
  batching.heartbeat_prepare_limit = options.heartbeat_prepare_limit;
  auto batcher = StepBatcher::Create(batching, engine->executor_.get());
  if (!batcher.ok()) return batcher.status();
  engine->batcher_ = std::move(*batcher);
  return engine;
}

InferenceEngine::InferenceEngine(const EngineOptions& options, std::unique_ptr<internal::AdpExecutor> executor)
    : options_(options), executor_(std::move(executor)) {}

InferenceEngine::~InferenceEngine() { Shutdown(std::chrono::milliseconds(0)); }

void InferenceEngine::Submit(ServeRequest request, ServeCallback done) {
  auto item = std::make_unique<internal::AdpItem>();
  item->client_key = request.client_key;
  item->received = request.received;  // the default: Submit's time, on the batcher's clock
  item->request = std::move(request);
  item->done = std::move(done);
  batcher_->Submit(std::move(item));
}

void InferenceEngine::CancelClient(const std::string& client_key) { batcher_->CancelClient(client_key); }

EngineLoad InferenceEngine::Load() const {
  const StepBatcherLoad load = batcher_->Load();
  return {load.queue_depth, load.in_flight, load.running};
}

FeatureCacheStats InferenceEngine::feature_cache_stats() const { return executor_->feature_cache_stats(); }

void InferenceEngine::Shutdown(std::chrono::milliseconds drain) {
  // The batcher counts in the clock's nanoseconds: a "forever" bound must not overflow there.
  const auto longest = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::Duration::max() / 2);
  if (batcher_) batcher_->Shutdown(std::min(drain, longest));
}

}  // namespace adpro
