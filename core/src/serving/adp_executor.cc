#include "adp_executor.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <map>
#include <string>
#include <utility>

#include <spdlog/spdlog.h>

#include "exception_text.h"
#include "parallel_for.h"

namespace adpro::internal {
namespace {

AdpItem& Adp(StepItem& item) { return static_cast<AdpItem&>(item); }  // only the engine creates items
const AdpItem& Adp(const StepItem& item) { return static_cast<const AdpItem&>(item); }

// Runs `first` and `second` side by side on a kept helper thread when one is idle
// (parallel_for.h), else one after the other here; an exception of either is rethrown here,
// after both ended, so that none leaves the helper.
void RunPair(const std::function<void()>& first, const std::function<void()>& second) {
  std::exception_ptr first_thrown, second_thrown;
  auto guard = [](const std::function<void()>& f, std::exception_ptr* thrown) {
    try {
      f();
    } catch (...) {
      *thrown = std::current_exception();
    }
  };
  internal::RunSideBySide([&] { guard(first, &first_thrown); }, [&] { guard(second, &second_thrown); });
  if (first_thrown) std::rethrow_exception(first_thrown);
  if (second_thrown) std::rethrow_exception(second_thrown);
}

}  // namespace

AdpExecutor::AdpExecutor(const EngineOptions& options, ModelRegistry* registry)
    : default_deadline_ms_(options.default_deadline_ms),
      max_deadline_ms_(options.max_deadline_ms),
      min_split_batch_(options.min_split_batch),
      threads_(std::max(1, options.threads)),
      split_steps_(options.step_threads > 1),
      registry_(registry) {}

AdpExecutor::~AdpExecutor() = default;

Status AdpExecutor::Admit(StepItem& item) {
  AdpItem& w = Adp(item);
  const ServeRequest& r = w.request;
  auto model = registry_->Resolve(r.model_name, r.model_version);
  if (!model.ok()) return model.status();
  w.model = *model;
  if (!(r.deadline_ms >= 0 && r.deadline_ms <= max_deadline_ms_)) {
    return InvalidArgument("deadline_ms: " + std::to_string(r.deadline_ms) + " is outside [0, " +
                           std::to_string(max_deadline_ms_) + "] (0 = the server's default)");
  }
  if (Status s = ValidatePolicyInput(r.input, r.options, w.model->predictor->config()); !s.ok()) return s;
  const double deadline_ms = r.deadline_ms > 0 ? r.deadline_ms : default_deadline_ms_;
  w.deadline = w.received + std::chrono::duration_cast<Clock::Duration>(
                                std::chrono::duration<double, std::milli>(deadline_ms));
  return Status::Ok();
}

Status AdpExecutor::Prepare(StepItem& item) {
  AdpItem& w = Adp(item);
  const ServedModel& model = *w.model;
  // The registrations in progress share the engine's cores: alone, one uses them all; as
  // many at once as there are cores, one each. The answer does not depend on the count.
  struct Registering {
    std::atomic<int>* count;
    int now;
    explicit Registering(std::atomic<int>* c) : count(c), now(c->fetch_add(1) + 1) {}
    ~Registering() { count->fetch_sub(1); }
  } registering(&registering_);
  PolicyOptions options = w.request.options;
  const int threads = std::max(1, threads_ / registering.now);
  options.registration.features.threads = threads;
  options.registration.fgr.threads = threads;
  // Admit validated the input already: no second scan of the clouds.
  // With the predictor, INC chooses between look-alike objects with a probe of the network
  // (options.twin_choice), which encodes the request here; Start reuses that encoding.
  auto prepared = PrepareValidatedRequest(w.request.input, options, model.predictor->config(), model.schedule,
                                          &feature_cache_, nullptr, model.predictor.get());
  if (!prepared.ok()) return prepared.status();
  w.prepared.emplace(std::move(*prepared));
  // The big inputs are not needed any more; the prepared request holds what the network sees.
  w.request.input = PolicyInput{};
  return Status::Ok();
}

void AdpExecutor::Start(const std::vector<StepItem*>& items, std::vector<Status>* statuses) {
  // One batched encode per model version among the newcomers. Every group is encoded before
  // any job is made, so that an exception here changes no item (StepExecutor's contract) and
  // the batcher can find the request that throws by starting each alone.
  // Requests that the twin choice's probe encoded already are not encoded again.
  std::map<const ServedModel*, std::vector<std::size_t>> by_model;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (!Adp(*items[i]).prepared->twin_choice.context.valid()) by_model[Adp(*items[i]).model.get()].push_back(i);
  }
  std::vector<std::pair<const std::vector<std::size_t>*, StatusOr<std::vector<EncodedObservation>>>> encoded;
  for (const auto& [model, indices] : by_model) {
    std::vector<Observation> observations;
    for (std::size_t i : indices) {
      const PreparedRequest& p = *Adp(*items[i]).prepared;
      observations.push_back({&p.scene_input, &p.gripper_input, &p.instruction, &p.world_T_gripper_current});
    }
    StatusOr<std::vector<EncodedObservation>> contexts = Internal("not encoded");
    if (split_steps_ && observations.size() >= 2) {
      // Encoding is per request (no shared matrix products to gain from), so two threads
      // each take half of the newcomers.
      const auto half = static_cast<std::ptrdiff_t>(observations.size() / 2);
      const std::vector<Observation> first(observations.begin(), observations.begin() + half);
      const std::vector<Observation> second(observations.begin() + half, observations.end());
      StatusOr<std::vector<EncodedObservation>> a = Internal("not encoded"), b = a;
      const NoisePredictor& predictor = *model->predictor;
      RunPair([&] { a = predictor.Encode(first); }, [&] { b = predictor.Encode(second); });
      if (!a.ok()) contexts = a.status();
      else if (!b.ok()) contexts = b.status();
      else {
        std::vector<EncodedObservation> all = std::move(*a);
        for (auto& c : *b) all.push_back(std::move(c));
        contexts = std::move(all);
      }
    } else {
      // One newcomer: its point MLP split over the kept helper threads (noise_predictor.h).
      contexts = model->predictor->Encode(observations, split_steps_ ? 2 : 1);
    }
    encoded.emplace_back(&indices, std::move(contexts));
  }
  const auto make_job = [&](std::size_t i, EncodedObservation context) {
    AdpItem& w = Adp(*items[i]);
    try {
      w.job.emplace(MakeJob(*w.prepared, w.model->schedule, std::move(context), w.request.options.seed));
    } catch (...) {
      w.job.reset();
      (*statuses)[i] = Internal("making the denoising job threw: " + ExceptionText(std::current_exception()));
    }
  };
  for (std::size_t i = 0; i < items.size(); ++i) {
    const EncodedObservation& probed = Adp(*items[i]).prepared->twin_choice.context;
    if (probed.valid()) make_job(i, probed);
  }
  for (auto& [indices, contexts] : encoded) {
    for (std::size_t k = 0; k < indices->size(); ++k) {
      const std::size_t i = (*indices)[k];
      if (!contexts.ok()) {
        (*statuses)[i] = contexts.status();
        continue;
      }
      make_job(i, std::move((*contexts)[k]));
    }
  }
}

void AdpExecutor::StepGroup(const NoisePredictor& predictor, AdpItem* const* items, std::size_t count, int batch,
                            Status* statuses) {
  std::vector<StepInput> inputs;
  std::vector<StepOutput> outputs;
  Status stepped;
  try {
    inputs.reserve(count);
    for (std::size_t i = 0; i < count; ++i) inputs.push_back(items[i]->job->Input());
    stepped = predictor.Step(inputs, &outputs);
  } catch (...) {
    if (count == 1) {
      statuses[0] = Internal("the predictor step threw: " + ExceptionText(std::current_exception()));
      return;
    }
    // No job has changed yet, and a request's step does not depend on its batch: step each
    // alone to find the one that throws.
    spdlog::warn("a predictor step of {} requests threw ({}); stepping them one at a time", count,
                 ExceptionText(std::current_exception()));
    for (std::size_t i = 0; i < count; ++i) StepGroup(predictor, items + i, 1, batch, statuses + i);
    return;
  }
  if (!stepped.ok()) spdlog::error("predictor step failed: {}", stepped.ToString());
  for (std::size_t i = 0; i < count; ++i) {
    AdpItem* w = items[i];
    w->max_batch = std::max(w->max_batch, batch);
    if (!stepped.ok()) {
      statuses[i] = Internal("the predictor step failed: " + stepped.message());
      continue;
    }
    try {
      w->job->Advance(outputs[i]);  // the sampler update and this request's guidance
    } catch (...) {
      statuses[i] = Internal("the sampler update or guidance threw: " + ExceptionText(std::current_exception()));
    }
  }
}

void AdpExecutor::Step(const std::vector<StepItem*>& items, std::vector<Status>* statuses) {
  // Requests of different model versions never share a predictor step.
  std::map<const NoisePredictor*, std::vector<std::size_t>> by_model;
  for (std::size_t i = 0; i < items.size(); ++i) by_model[Adp(*items[i]).model->predictor.get()].push_back(i);
  for (const auto& [predictor, indices] : by_model) {
    std::vector<AdpItem*> works;
    for (std::size_t i : indices) works.push_back(&Adp(*items[i]));
    std::vector<Status> group(works.size());
    const int batch = static_cast<int>(works.size());
    // The kernel gives every request the same numbers whatever its batch (dense.h), so
    // splitting the batch over two threads changes no answer. StepGroup catches everything,
    // so no exception reaches the helper thread. The helper is one of the process's kept
    // helpers, which the registrations' passes share: when it is busy there, both halves
    // run here (one thread budget for the engine).
    if (split_steps_ && works.size() >= min_split_batch_) {
      const std::size_t half = works.size() / 2;
      // Init-captures: a structured binding cannot be captured in C++17 (clang refuses it).
      internal::RunSideBySide(
          [&, predictor = predictor] { StepGroup(*predictor, works.data(), half, batch, group.data()); },
          [&, predictor = predictor] {
            StepGroup(*predictor, works.data() + half, works.size() - half, batch, group.data() + half);
          });
    } else {
      StepGroup(*predictor, works.data(), works.size(), batch, group.data());
    }
    for (std::size_t k = 0; k < indices.size(); ++k) (*statuses)[indices[k]] = std::move(group[k]);
  }
}

bool AdpExecutor::Done(const StepItem& item) const {
  const AdpItem& w = Adp(item);
  return w.job && w.job->done();
}

void AdpExecutor::Finish(StepItem& item, Status status) {
  AdpItem& w = Adp(item);
  ServeResult result;
  result.status = std::move(status);
  if (w.model) {
    result.model_name = w.model->name;
    result.model_version = w.model->version;
  }
  if (w.prepared) {
    result.registration_ran = w.prepared->registration_ran;
    result.registration = w.prepared->registration;
    result.inc_used = w.prepared->inc_used;
    result.inc_outcome = w.prepared->inc_outcome;
    result.twin_choice = w.prepared->twin_choice.outcome();
    result.inc_note = w.prepared->inc_note;
  }
  if (w.job) {
    result.steps_run = w.job->steps_run();
    if (result.status.ok()) {
      auto actions = FinishRequest(*w.job, w.model->predictor->config());
      if (actions.ok()) result.actions = std::move(*actions);
      else result.status = actions.status();
    }
  }
  result.timing.queue_ms = w.timing.queue_ms;
  result.timing.registration_ms = w.timing.prepare_ms;
  result.timing.encode_ms = w.timing.start_ms;
  result.timing.denoise_ms = w.timing.run_ms;
  result.timing.total_ms = w.timing.total_ms;
  result.batch_size = w.max_batch;
  w.result = std::move(result);
}

void AdpExecutor::Deliver(std::unique_ptr<StepItem> item) {
  std::unique_ptr<AdpItem> w(static_cast<AdpItem*>(item.release()));
  ServeResult result = std::move(w->result);
  ServeCallback done = std::move(w->done);
  w.reset();  // frees the request's clouds and context before the reply goes out
  if (done) done(std::move(result));
}

}  // namespace adpro::internal
