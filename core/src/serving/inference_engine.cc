#include "adpro/serving/inference_engine.h"

#include <algorithm>
#include <optional>

#include <pthread.h>

#include <spdlog/spdlog.h>

#include "helper_thread.h"

namespace adpro {

struct InferenceEngine::Work {
  ServeRequest request;
  ServeCallback done;
  std::shared_ptr<const ServedModel> model;
  Clock::time_point submitted, deadline, prepare_start, prepared_at, denoise_start;
  double queue_ms = 0, registration_ms = 0, encode_ms = 0;
  std::optional<PreparedRequest> prepared;
  std::optional<DenoiseJob> job;
  int max_batch = 0;
  bool admitted = false;  // counted in in_flight_
};

namespace {

double Ms(std::chrono::steady_clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// Cancelled client keys are remembered this long so that work already past the queues (in a
// worker, in the batch) of a vanished client is dropped too.
constexpr auto kCancelMemory = std::chrono::minutes(5);

}  // namespace

Status EngineOptions::Validate() const {
  if (max_batch_size < 1 || max_batch_size > 1024) return InvalidArgument("max_batch_size must be in [1, 1024]");
  if (!(max_queue_delay_ms >= 0 && max_queue_delay_ms <= 1000)) {
    return InvalidArgument("max_queue_delay_ms must be in [0, 1000]");
  }
  if (max_queue_size < 1) return InvalidArgument("max_queue_size must be >= 1");
  if (registration_workers < 1 || registration_workers > 64) {
    return InvalidArgument("registration_workers must be in [1, 64]");
  }
  if (step_threads < 1 || step_threads > 2) return InvalidArgument("step_threads must be 1 or 2");
  if (!(max_deadline_ms > 0)) return InvalidArgument("max_deadline_ms must be > 0");
  if (!(default_deadline_ms > 0 && default_deadline_ms <= max_deadline_ms)) {
    return InvalidArgument("default_deadline_ms must be in (0, max_deadline_ms]");
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<InferenceEngine>> InferenceEngine::Create(const EngineOptions& options,
                                                                   ModelRegistry* registry) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (registry == nullptr) return InvalidArgument("registry: null");
  return std::unique_ptr<InferenceEngine>(new InferenceEngine(options, registry));
}

InferenceEngine::InferenceEngine(const EngineOptions& options, ModelRegistry* registry)
    : options_(options), registry_(registry) {
  if (options_.step_threads > 1) step_helper_ = std::make_unique<internal::HelperThread>();
  for (int i = 0; i < options_.registration_workers; ++i) {
    workers_.emplace_back([this] {
      pthread_setname_np(pthread_self(), "adpro-worker");  // names show in top -H and gdb
      WorkerLoop();
    });
  }
  batcher_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "adpro-batcher");
    BatcherLoop();
  });
}

InferenceEngine::~InferenceEngine() { Shutdown(std::chrono::milliseconds(0)); }

void InferenceEngine::Submit(ServeRequest request, ServeCallback done) {
  auto work = std::make_unique<Work>();
  work->submitted = request.received != Clock::time_point{} ? request.received : Clock::now();
  work->request = std::move(request);
  work->done = std::move(done);
  const ServeRequest& r = work->request;

  auto model = registry_->Resolve(r.model_name, r.model_version);
  if (!model.ok()) return Complete(std::move(work), model.status());
  work->model = *model;
  if (!(r.deadline_ms >= 0 && r.deadline_ms <= options_.max_deadline_ms)) {
    return Complete(std::move(work), InvalidArgument("deadline_ms: " + std::to_string(r.deadline_ms) +
                                                     " is outside [0, " + std::to_string(options_.max_deadline_ms) +
                                                     "] (0 = the server's default)"));
  }
  if (Status s = ValidatePolicyInput(r.input, r.options, work->model->predictor->config()); !s.ok()) {
    return Complete(std::move(work), s);
  }
  const double deadline_ms = r.deadline_ms > 0 ? r.deadline_ms : options_.default_deadline_ms;
  work->deadline = work->submitted + std::chrono::duration_cast<Clock::duration>(
                                         std::chrono::duration<double, std::milli>(deadline_ms));

  std::unique_lock<std::mutex> lock(mutex_);
  if (!admitting_) {
    lock.unlock();
    return Complete(std::move(work), Status(StatusCode::kOverloaded, "the server is shutting down"));
  }
  if (pending_.size() + ready_.size() >= options_.max_queue_size) {
    const std::size_t depth = pending_.size() + ready_.size();
    lock.unlock();
    return Complete(std::move(work), Status(StatusCode::kOverloaded, "queue full (" + std::to_string(depth) + " of " +
                                                                         std::to_string(options_.max_queue_size) +
                                                                         " waiting): retry later"));
  }
  ++in_flight_;
  work->admitted = true;
  pending_.push_back(std::move(work));
  worker_cv_.notify_one();
}

void InferenceEngine::CancelClient(const std::string& client_key) {
  std::vector<std::unique_ptr<Work>> dropped;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = Clock::now();
    for (auto it = cancelled_clients_.begin(); it != cancelled_clients_.end();) {
      it = now - it->second > kCancelMemory ? cancelled_clients_.erase(it) : std::next(it);
    }
    cancelled_clients_[client_key] = now;
    for (auto* queue : {&pending_, &ready_}) {
      for (auto it = queue->begin(); it != queue->end();) {
        if ((*it)->request.client_key == client_key) {
          dropped.push_back(std::move(*it));
          it = queue->erase(it);
        } else {
          ++it;
        }
      }
    }
  }
  for (auto& work : dropped) Complete(std::move(work), Status(StatusCode::kCancelled, "the client went away"));
}

bool InferenceEngine::CancelledLocked(const std::string& client_key) const {
  return !client_key.empty() && cancelled_clients_.count(client_key) > 0;
}

EngineLoad InferenceEngine::Load() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {pending_.size() + ready_.size(), in_flight_, running_};
}

void InferenceEngine::Complete(std::unique_ptr<Work> work, Status status) {
  ServeResult result;
  result.status = std::move(status);
  if (work->model) {
    result.model_name = work->model->name;
    result.model_version = work->model->version;
  }
  if (work->prepared) {
    result.registration_ran = work->prepared->registration_ran;
    result.registration = work->prepared->registration;
    result.inc_used = work->prepared->inc_used;
    result.inc_note = work->prepared->inc_note;
  }
  if (work->job) {
    result.steps_run = work->job->steps_run();
    if (result.status.ok()) {
      auto actions = FinishRequest(*work->job, work->model->predictor->config());
      if (actions.ok()) result.actions = std::move(*actions);
      else result.status = actions.status();
    }
  }
  const auto now = Clock::now();
  result.timing.queue_ms = work->queue_ms;
  result.timing.registration_ms = work->registration_ms;
  result.timing.encode_ms = work->encode_ms;
  result.timing.denoise_ms = work->job ? Ms(now - work->denoise_start) : 0.0;
  result.timing.total_ms = Ms(now - work->submitted);
  result.batch_size = work->max_batch;
  const bool admitted = work->admitted;
  ServeCallback done = std::move(work->done);
  work.reset();  // frees the request's clouds and context before the reply goes out
  if (admitted) {
    // Before the callback, so that whoever the callback wakes sees the request finished;
    // Shutdown still waits for this callback, since it joins the thread running it.
    std::lock_guard<std::mutex> lock(mutex_);
    --in_flight_;
    drained_cv_.notify_all();
  }
  if (done) done(std::move(result));
}

void InferenceEngine::WorkerLoop() {
  for (;;) {
    std::unique_ptr<Work> work;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      worker_cv_.wait(lock, [&] { return !pending_.empty() || stopped_; });
      if (pending_.empty()) return;
      work = std::move(pending_.front());
      pending_.pop_front();
      if (aborting_) {
        lock.unlock();
        Complete(std::move(work), Internal("the server shut down before this request ran"));
        continue;
      }
      if (CancelledLocked(work->request.client_key)) {
        lock.unlock();
        Complete(std::move(work), Status(StatusCode::kCancelled, "the client went away"));
        continue;
      }
    }
    work->prepare_start = Clock::now();
    work->queue_ms = Ms(work->prepare_start - work->submitted);
    if (work->prepare_start >= work->deadline) {
      Complete(std::move(work), Status(StatusCode::kDeadlineExceeded, "deadline passed while queued"));
      continue;
    }
    const ServedModel& model = *work->model;
    // Submit validated the input already: no second scan of the clouds.
    auto prepared = PrepareValidatedRequest(work->request.input, work->request.options, model.predictor->config(),
                                            model.schedule, &feature_cache_);
    work->prepared_at = Clock::now();
    work->registration_ms = Ms(work->prepared_at - work->prepare_start);
    if (!prepared.ok()) {
      Complete(std::move(work), prepared.status());
      continue;
    }
    work->prepared.emplace(std::move(*prepared));
    // The big inputs are not needed any more; the prepared request holds what the network sees.
    work->request.input = PolicyInput{};
    if (work->prepared_at >= work->deadline) {
      Complete(std::move(work), Status(StatusCode::kDeadlineExceeded, "deadline passed during registration"));
      continue;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    if (aborting_) {  // the batcher may be gone already
      lock.unlock();
      Complete(std::move(work), Internal("the server shut down before this request ran"));
      continue;
    }
    ready_.push_back(std::move(work));
    batcher_cv_.notify_one();
  }
}

void InferenceEngine::AdmitJoining(std::vector<std::unique_ptr<Work>>& joining,
                                   std::vector<std::unique_ptr<Work>>& active) {
  const auto now = Clock::now();
  // One batched encode per model version among the newcomers.
  std::map<const ServedModel*, std::vector<std::unique_ptr<Work>>> by_model;
  for (auto& work : joining) {
    work->queue_ms += Ms(now - work->prepared_at);
    if (now >= work->deadline) {
      Complete(std::move(work), Status(StatusCode::kDeadlineExceeded, "deadline passed while waiting for a batch slot"));
      continue;
    }
    by_model[work->model.get()].push_back(std::move(work));
  }
  for (auto& [model, works] : by_model) {
    std::vector<Observation> observations;
    for (const auto& w : works) {
      observations.push_back({&w->prepared->scene_input, &w->prepared->gripper_input, &w->prepared->instruction});
    }
    const auto start = Clock::now();
    StatusOr<std::vector<EncodedObservation>> contexts = Status(StatusCode::kInternal, "not encoded");
    if (step_helper_ && observations.size() >= 2) {
      // Encoding is per request (no shared matrix products to gain from), so two threads
      // each take half of the newcomers.
      const std::size_t half = observations.size() / 2;
      const std::vector<Observation> first(observations.begin(), observations.begin() + static_cast<std::ptrdiff_t>(half));
      const std::vector<Observation> second(observations.begin() + static_cast<std::ptrdiff_t>(half), observations.end());
      StatusOr<std::vector<EncodedObservation>> a = Status(StatusCode::kInternal, "not encoded"), b = a;
      step_helper_->RunBoth([&] { a = model->predictor->Encode(first); }, [&] { b = model->predictor->Encode(second); });
      if (!a.ok()) contexts = a.status();
      else if (!b.ok()) contexts = b.status();
      else {
        std::vector<EncodedObservation> all = std::move(*a);
        for (auto& c : *b) all.push_back(std::move(c));
        contexts = std::move(all);
      }
    } else {
      contexts = model->predictor->Encode(observations);
    }
    const auto end = Clock::now();
    for (std::size_t i = 0; i < works.size(); ++i) {
      auto& w = works[i];
      w->encode_ms = Ms(end - start);
      if (!contexts.ok()) {
        Complete(std::move(w), contexts.status());
        continue;
      }
      w->job.emplace(MakeJob(*w->prepared, model->schedule, (*contexts)[i], w->request.options.seed));
      w->denoise_start = end;
      active.push_back(std::move(w));
    }
  }
}

void InferenceEngine::StepGroup(const NoisePredictor& predictor, Work* const* works, std::size_t count, int batch) {
  std::vector<StepInput> inputs;
  inputs.reserve(count);
  for (std::size_t i = 0; i < count; ++i) inputs.push_back(works[i]->job->Input());
  std::vector<StepOutput> outputs;
  const Status s = predictor.Step(inputs, &outputs);
  if (!s.ok()) spdlog::error("predictor step failed: {}", s.ToString());
  for (std::size_t i = 0; i < count; ++i) {
    Work* w = works[i];
    w->max_batch = std::max(w->max_batch, batch);
    if (!s.ok()) {
      w->job.reset();
      continue;
    }
    w->job->Advance(outputs[i]);  // the sampler update and this request's guidance
  }
}

void InferenceEngine::StepActive(std::vector<std::unique_ptr<Work>>& active) {
  std::map<const NoisePredictor*, std::vector<Work*>> by_model;
  for (auto& w : active) by_model[w->model->predictor.get()].push_back(w.get());
  for (auto& [predictor, works] : by_model) {
    const int batch = static_cast<int>(works.size());
    // The kernel gives every request the same numbers whatever its batch (dense.h), so
    // splitting the batch over two threads changes no answer.
    if (step_helper_ && works.size() >= options_.min_split_batch) {
      const std::size_t half = works.size() / 2;
      step_helper_->RunBoth([&] { StepGroup(*predictor, works.data(), half, batch); },
                            [&] { StepGroup(*predictor, works.data() + half, works.size() - half, batch); });
    } else {
      StepGroup(*predictor, works.data(), works.size(), batch);
    }
  }
}

void InferenceEngine::RetireActive(std::vector<std::unique_ptr<Work>>& active) {
  const auto now = Clock::now();
  std::vector<std::pair<std::unique_ptr<Work>, Status>> finished;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto& w : active) {
      if (!w->job) finished.emplace_back(std::move(w), Internal("the predictor step failed"));
      else if (w->job->done()) finished.emplace_back(std::move(w), Status::Ok());
      else if (aborting_) finished.emplace_back(std::move(w), Internal("the server shut down before this request finished"));
      else if (now >= w->deadline) {
        finished.emplace_back(std::move(w), Status(StatusCode::kDeadlineExceeded, "deadline passed while denoising"));
      } else if (CancelledLocked(w->request.client_key)) {
        finished.emplace_back(std::move(w), Status(StatusCode::kCancelled, "the client went away"));
      }
    }
    active.erase(std::remove(active.begin(), active.end(), nullptr), active.end());
    running_ = active.size();
  }
  for (auto& [work, status] : finished) Complete(std::move(work), std::move(status));
}

void InferenceEngine::BatcherLoop() {
  std::vector<std::unique_ptr<Work>> active;
  const auto queue_delay = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double, std::milli>(options_.max_queue_delay_ms));
  for (;;) {
    std::vector<std::unique_ptr<Work>> joining;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      if (active.empty()) {
        batcher_cv_.wait(lock, [&] { return !ready_.empty() || stopped_; });
        if (ready_.empty()) return;  // stopped, nothing left
        const auto until = ready_.front()->prepared_at + queue_delay;
        batcher_cv_.wait_until(lock, until, [&] { return ready_.size() >= options_.max_batch_size || stopped_; });
      }
      while (!ready_.empty() && active.size() + joining.size() < options_.max_batch_size) {
        joining.push_back(std::move(ready_.front()));
        ready_.pop_front();
      }
      if (aborting_) {
        lock.unlock();
        for (auto& w : joining) Complete(std::move(w), Internal("the server shut down before this request ran"));
        joining.clear();
      }
      running_ = active.size() + joining.size();
    }
    if (!joining.empty()) AdmitJoining(joining, active);
    if (!active.empty()) StepActive(active);
    RetireActive(active);
  }
}

void InferenceEngine::Shutdown(std::chrono::milliseconds drain) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (stopped_) return;
    admitting_ = false;
    if (!drained_cv_.wait_for(lock, drain, [&] { return in_flight_ == 0; })) {
      spdlog::warn("shutdown: {} requests still in flight after the {} ms drain bound; ending them", in_flight_,
                   drain.count());
    }
    aborting_ = true;
    stopped_ = true;
  }
  worker_cv_.notify_all();
  batcher_cv_.notify_all();
  for (auto& t : workers_) t.join();
  batcher_.join();
  workers_.clear();
}

}  // namespace adpro
