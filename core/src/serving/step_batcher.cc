#include "adpro/serving/step_batcher.h"

#include <algorithm>
#include <exception>
#include <utility>

#include <pthread.h>

#include <spdlog/spdlog.h>

#include "exception_text.h"

namespace adpro {
namespace {

double Ms(Clock::Duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

Status Thrown(const char* phase, const std::exception_ptr& thrown) {
  return Internal(std::string(phase) + " threw: " + internal::ExceptionText(thrown));
}

template <typename F>
Status Guarded(const char* phase, F&& f) {
  try {
    return f();
  } catch (...) {
    return Thrown(phase, std::current_exception());
  }
}

Status Cancelled() { return Status(StatusCode::kCancelled, "the client went away"); }
Status ShutDownBeforeItRan() { return Internal("the server shut down before this request ran"); }

}  // namespace

Status StepBatcherOptions::Validate() const {
  if (max_batch_size < 1 || max_batch_size > 1024) return InvalidArgument("max_batch_size must be in [1, 1024]");
  if (!(max_queue_delay_ms >= 0 && max_queue_delay_ms <= 1000)) {
    return InvalidArgument("max_queue_delay_ms must be in [0, 1000]");
  }
  if (max_queue_size < 1) return InvalidArgument("max_queue_size must be >= 1");
  if (prepare_workers < 1 || prepare_workers > 64) return InvalidArgument("prepare_workers must be in [1, 64]");
  if (cancel_memory.count() < 0) return InvalidArgument("cancel_memory must be >= 0");
  if (heartbeat && heartbeat_period <= Clock::Duration::zero()) return InvalidArgument("heartbeat_period must be > 0");
  if (heartbeat_prepare_limit < Clock::Duration::zero()) return InvalidArgument("heartbeat_prepare_limit must be >= 0");
  return Status::Ok();
}

StatusOr<std::unique_ptr<StepBatcher>> StepBatcher::Create(const StepBatcherOptions& options,
                                                           StepExecutor* executor) {
  if (Status s = options.Validate(); !s.ok()) return s;
  if (executor == nullptr) return InvalidArgument("executor: null");
  return std::unique_ptr<StepBatcher>(new StepBatcher(options, executor));
}

StepBatcher::StepBatcher(const StepBatcherOptions& options, StepExecutor* executor)
    : options_(options), executor_(executor), clock_(options.clock ? options.clock : DefaultClock()) {
  // A fake clock's jump must wake the timed waits (the batching delay, a queued deadline,
  // the drain bound); notifying under mutex_ is what makes the jump impossible to miss.
  clock_listener_ = clock_->AddWakeListener([this] {
    std::lock_guard<std::mutex> lock(mutex_);
    batcher_cv_.notify_all();
    drained_cv_.notify_all();
  });
  for (int i = 0; i < options_.prepare_workers; ++i) {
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

StepBatcher::~StepBatcher() {
  Shutdown(Clock::Duration::zero());
  clock_->RemoveWakeListener(clock_listener_);
}

void StepBatcher::Submit(std::unique_ptr<StepItem> item) {
  if (item->received == Clock::TimePoint{}) item->received = clock_->Now();
  if (Status s = Guarded("admission", [&] { return executor_->Admit(*item); }); !s.ok()) {
    return End(std::move(item), std::move(s));
  }
  std::unique_lock<std::mutex> lock(mutex_);
  if (!admitting_) {
    lock.unlock();
    return End(std::move(item), Status(StatusCode::kOverloaded, "the server is shutting down"));
  }
  const std::size_t depth = pending_.size() + ready_.size();
  if (depth >= options_.max_queue_size) {
    lock.unlock();
    return End(std::move(item), Status(StatusCode::kOverloaded, "queue full (" + std::to_string(depth) + " of " +
                                                                    std::to_string(options_.max_queue_size) +
                                                                    " waiting): retry later"));
  }
  ++in_flight_;
  item->admitted_ = true;
  pending_.push_back(std::move(item));
  ++queue_generation_;
  lock.unlock();
  // Outside the lock, so that the woken threads do not block on it at once. The batcher
  // re-plans too: the newcomer's deadline may be the earliest it has to watch.
  worker_cv_.notify_one();
  batcher_cv_.notify_one();
}

void StepBatcher::CancelClient(const std::string& client_key) {
  if (client_key.empty()) return;  // an empty key is nobody's
  std::vector<Ending> ending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto now = clock_->Now();
    for (auto it = cancelled_clients_.begin(); it != cancelled_clients_.end();) {
      it = now - it->second > options_.cancel_memory ? cancelled_clients_.erase(it) : std::next(it);
    }
    cancelled_clients_[client_key] = now;
    for (auto* queue : {&pending_, &ready_}) {
      for (auto it = queue->begin(); it != queue->end();) {
        if ((*it)->client_key == client_key) {
          ending.push_back({std::move(*it), Cancelled()});
          it = queue->erase(it);
        } else {
          ++it;
        }
      }
    }
  }
  EndAll(ending);
}

bool StepBatcher::CancelledLocked(const StepItem& item, Clock::TimePoint now) const {
  if (item.client_key.empty()) return false;
  const auto it = cancelled_clients_.find(item.client_key);
  return it != cancelled_clients_.end() && now - it->second <= options_.cancel_memory;
}

StepBatcherLoad StepBatcher::Load() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return {pending_.size() + ready_.size(), in_flight_, running_};
}

void StepBatcher::End(std::unique_ptr<StepItem> item, Status status) {
  const auto now = clock_->Now();
  if (item->started_) item->timing.run_ms = Ms(now - item->started_at_);
  item->timing.total_ms = Ms(now - item->received);
  try {
    executor_->Finish(*item, std::move(status));
  } catch (...) {
    Status thrown = Thrown("finishing the request", std::current_exception());
    spdlog::error("{}", thrown.message());
    try {
      executor_->Finish(*item, std::move(thrown));
    } catch (...) {
      spdlog::error("finishing the request threw again: {}", internal::ExceptionText(std::current_exception()));
    }
  }
  if (item->admitted_) {
    // Before Deliver, so that whoever Deliver wakes sees the item gone from Load(); Shutdown
    // still waits for Deliver, since it joins the thread running it.
    std::lock_guard<std::mutex> lock(mutex_);
    --in_flight_;
    drained_cv_.notify_all();
    // An idle batcher holding ready items may be waiting for this one (it was still queued
    // or in Prepare): it re-plans now instead of at the batching delay's end.
    if (!ready_.empty()) {
      ++queue_generation_;
      batcher_cv_.notify_one();
    }
  }
  try {
    executor_->Deliver(std::move(item));
  } catch (...) {
    spdlog::error("delivering a result threw: {}", internal::ExceptionText(std::current_exception()));
  }
}

void StepBatcher::EndAll(std::vector<Ending>& ending) {
  for (auto& e : ending) End(std::move(e.item), std::move(e.status));
  ending.clear();
}

void StepBatcher::WorkerLoop() {
  for (;;) {
    std::unique_ptr<StepItem> item;
    Clock::TimePoint prepare_start;
    Status early;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      worker_cv_.wait(lock, [&] { return !pending_.empty() || stopped_; });
      if (pending_.empty()) return;
      item = std::move(pending_.front());
      pending_.pop_front();
      prepare_start = clock_->Now();
      if (aborting_) early = ShutDownBeforeItRan();
      else if (CancelledLocked(*item, prepare_start)) early = Cancelled();
      else if (prepare_start >= item->deadline) early = Status(StatusCode::kDeadlineExceeded, "deadline passed while queued");
      if (early.ok()) preparing_.insert(prepare_start);
    }
    item->timing.queue_ms = Ms(prepare_start - item->received);
    if (!early.ok()) {
      End(std::move(item), std::move(early));
      continue;
    }
    Status prepared = Guarded("preparing the request", [&] { return executor_->Prepare(*item); });
    {
      std::lock_guard<std::mutex> lock(mutex_);
      preparing_.erase(preparing_.find(prepare_start));
    }
    const auto now = clock_->Now();
    item->prepared_at_ = now;
    item->timing.prepare_ms = Ms(now - prepare_start);
    if (prepared.ok() && now >= item->deadline) {
      prepared = Status(StatusCode::kDeadlineExceeded, "deadline passed while the request was prepared");
    }
    if (!prepared.ok()) {
      End(std::move(item), std::move(prepared));
      continue;
    }
    std::unique_lock<std::mutex> lock(mutex_);
    if (aborting_ || CancelledLocked(*item, now)) {  // after aborting_, the batcher may be gone already
      Status status = aborting_ ? ShutDownBeforeItRan() : Cancelled();
      lock.unlock();
      End(std::move(item), std::move(status));
      continue;
    }
    ready_.push_back(std::move(item));
    ++queue_generation_;
    lock.unlock();
    batcher_cv_.notify_one();
  }
}

void StepBatcher::CollectExpiredQueuedLocked(Clock::TimePoint now, std::vector<Ending>* ending) {
  for (auto* queue : {&pending_, &ready_}) {
    for (auto it = queue->begin(); it != queue->end();) {
      Status status;
      if (aborting_) status = ShutDownBeforeItRan();
      else if (now >= (*it)->deadline) {
        status = Status(StatusCode::kDeadlineExceeded, queue == &pending_ ? "deadline passed while queued"
                                                                          : "deadline passed while waiting for a batch slot");
      }
      if (status.ok()) {
        ++it;
        continue;
      }
      ending->push_back({std::move(*it), std::move(status)});
      it = queue->erase(it);
    }
  }
}

Clock::TimePoint StepBatcher::EarliestQueuedDeadlineLocked() const {
  Clock::TimePoint earliest = Clock::TimePoint::max();
  for (const auto* queue : {&pending_, &ready_}) {
    for (const auto& item : *queue) earliest = std::min(earliest, item->deadline);
  }
  return earliest;
}

void StepBatcher::RunIsolated(bool start, const std::vector<StepItem*>& items, std::vector<Status>* statuses) {
  const char* phase = start ? "starting the request" : "stepping the request";
  auto call = [&](const std::vector<StepItem*>& batch, std::vector<Status>* out) {
    out->assign(batch.size(), Status::Ok());
    if (start) executor_->Start(batch, out);
    else executor_->Step(batch, out);
    if (out->size() != batch.size()) {
      out->assign(batch.size(), Internal(std::string(phase) + ": the executor returned a status per item of a "
                                                              "different batch"));
    }
  };
  try {
    call(items, statuses);
    return;
  } catch (...) {
    const Status thrown = Thrown(phase, std::current_exception());
    if (items.size() == 1) {
      statuses->assign(1, thrown);
      return;
    }
    // The executor threw before changing any item (its contract), so each can run alone and
    // the one that throws is found; the others' results do not depend on their batch.
    spdlog::warn("{} in a batch of {}: {}; running the batch's items one at a time", phase, items.size(),
                 thrown.message());
  }
  statuses->assign(items.size(), Status::Ok());
  for (std::size_t i = 0; i < items.size(); ++i) {
    std::vector<Status> one;
    try {
      call({items[i]}, &one);
      (*statuses)[i] = std::move(one[0]);
    } catch (...) {
      (*statuses)[i] = Thrown(phase, std::current_exception());
    }
  }
}

void StepBatcher::StartJoining(std::vector<std::unique_ptr<StepItem>>& joining,
                               std::vector<std::unique_ptr<StepItem>>& active) {
  const auto now = clock_->Now();
  std::vector<Ending> ending;
  std::vector<std::unique_ptr<StepItem>> starting;
  for (auto& item : joining) {
    item->timing.queue_ms += Ms(now - item->prepared_at_);
    if (now >= item->deadline) {
      ending.push_back({std::move(item), Status(StatusCode::kDeadlineExceeded,
                                                "deadline passed while waiting for a batch slot")});
    } else {
      starting.push_back(std::move(item));
    }
  }
  joining.clear();
  if (!starting.empty()) {
    std::vector<StepItem*> items;
    for (auto& item : starting) items.push_back(item.get());
    std::vector<Status> statuses;
    const auto start = clock_->Now();
    RunIsolated(/*start=*/true, items, &statuses);
    const auto end = clock_->Now();
    for (std::size_t i = 0; i < starting.size(); ++i) {
      auto& item = starting[i];
      item->timing.start_ms = Ms(end - start);
      if (!statuses[i].ok()) {
        ending.push_back({std::move(item), std::move(statuses[i])});
        continue;
      }
      item->started_ = true;
      item->started_at_ = end;
      bool done = false;
      if (Status s = Guarded("checking the request", [&] {
            done = executor_->Done(*item);
            return Status::Ok();
          });
          !s.ok()) {
        ending.push_back({std::move(item), std::move(s)});
      } else if (done) {
        ending.push_back({std::move(item), Status::Ok()});
      } else {
        active.push_back(std::move(item));
      }
    }
  }
  EndAll(ending);
}

void StepBatcher::StepActive(std::vector<std::unique_ptr<StepItem>>& active) {
  std::vector<StepItem*> items;
  items.reserve(active.size());
  for (auto& item : active) items.push_back(item.get());
  std::vector<Status> statuses;
  RunIsolated(/*start=*/false, items, &statuses);
  if (options_.on_step) {
    const Status s = Guarded("the step observer", [&] {
      options_.on_step(items.size());
      return Status::Ok();
    });
    if (!s.ok()) spdlog::warn("batcher: {}", s.message());
  }
  // Whether each item is done, outside the lock (it is the executor's code).
  std::vector<int> done(active.size(), 0);
  for (std::size_t i = 0; i < active.size(); ++i) {
    if (!statuses[i].ok()) continue;
    ++active[i]->steps_run;
    statuses[i] = Guarded("checking the request", [&] {
      done[i] = executor_->Done(*active[i]) ? 1 : 0;
      return Status::Ok();
    });
  }
  const auto now = clock_->Now();
  std::vector<Ending> ending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t i = 0; i < active.size(); ++i) {
      Status status;
      if (!statuses[i].ok()) status = std::move(statuses[i]);
      else if (done[i]) status = Status::Ok();
      else if (aborting_) status = Internal("the server shut down before this request finished");
      else if (now >= active[i]->deadline) status = Status(StatusCode::kDeadlineExceeded, "deadline passed while running");
      else if (CancelledLocked(*active[i], now)) status = Cancelled();
      else continue;
      ending.push_back({std::move(active[i]), std::move(status)});
    }
    active.erase(std::remove(active.begin(), active.end(), nullptr), active.end());
    running_ = active.size();
  }
  EndAll(ending);
}

Clock::TimePoint StepBatcher::Beat() {
  if (!options_.heartbeat) return Clock::TimePoint::max();
  const auto now = clock_->Now();
  if (now < next_beat_) return next_beat_;
  bool healthy = true;
  if (options_.heartbeat_prepare_limit > Clock::Duration::zero()) {
    std::lock_guard<std::mutex> lock(mutex_);
    healthy = preparing_.empty() || now - *preparing_.begin() <= options_.heartbeat_prepare_limit;
  }
  if (healthy) {
    const Status s = Guarded("the heartbeat", [&] {
      options_.heartbeat();
      return Status::Ok();
    });
    if (!s.ok()) spdlog::warn("batcher: {}", s.message());
  } else {
    spdlog::error("batcher: a request has been in registration for more than {} ms: no heartbeat",
                  std::chrono::duration_cast<std::chrono::milliseconds>(options_.heartbeat_prepare_limit).count());
  }
  // From after the callback: a slow one never makes the next beat due at once.
  next_beat_ = clock_->Now() + options_.heartbeat_period;
  return next_beat_;
}

void StepBatcher::BatcherLoop() {
  std::vector<std::unique_ptr<StepItem>> active;
  const auto queue_delay = std::chrono::duration_cast<Clock::Duration>(
      std::chrono::duration<double, std::milli>(options_.max_queue_delay_ms));
  for (;;) {
    // An idle batcher wakes for its next heartbeat too.
    const Clock::TimePoint next_beat = Beat();
    std::vector<Ending> ending;
    std::vector<std::unique_ptr<StepItem>> joining;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      const auto now = clock_->Now();
      CollectExpiredQueuedLocked(now, &ending);
      if (active.empty() && ending.empty()) {
        // Idle: wait (on the clock) for work, for the next queued deadline, or for the
        // batching delay; any change to the queues re-plans.
        const std::uint64_t seen = queue_generation_;
        if (ready_.empty()) {
          if (stopped_) return;  // stopped_ implies aborting_: pending_ was emptied above
          clock_->WaitUntil(lock, batcher_cv_, std::min(EarliestQueuedDeadlineLocked(), next_beat),
                            [&] { return queue_generation_ != seen || stopped_; });
          continue;
        }
        const auto start_at = ready_.front()->prepared_at_ + queue_delay;
        // in_flight_ counts every admitted item not yet ended; none runs (the batcher is idle),
        // so those not in ready_ are queued for or in Prepare.
        const bool more_coming = options_.wait_for_arrivals || in_flight_ > ready_.size();
        if (ready_.size() < options_.max_batch_size && !draining_ && now < start_at && more_coming) {
          clock_->WaitUntil(lock, batcher_cv_, std::min({start_at, EarliestQueuedDeadlineLocked(), next_beat}),
                            [&] { return queue_generation_ != seen || draining_; });
          continue;
        }
      }
      if (active.empty() && !ending.empty()) {
        // Expired items end first; then the plan is made again, the batching delay included.
        lock.unlock();
        EndAll(ending);
        continue;
      }
      while (!ready_.empty() && active.size() + joining.size() < options_.max_batch_size) {
        joining.push_back(std::move(ready_.front()));
        ready_.pop_front();
      }
      running_ = active.size() + joining.size();
    }
    EndAll(ending);
    if (!joining.empty()) StartJoining(joining, active);
    if (!active.empty()) StepActive(active);
    else {
      std::lock_guard<std::mutex> lock(mutex_);
      running_ = 0;
    }
  }
}

void StepBatcher::Shutdown(Clock::Duration drain) {
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (draining_) return;
    draining_ = true;
    admitting_ = false;
    batcher_cv_.notify_all();  // an idle batcher stops waiting for the batching delay
    const auto now = clock_->Now();
    const auto until = drain >= Clock::TimePoint::max() - now ? Clock::TimePoint::max() : now + drain;
    if (!clock_->WaitUntil(lock, drained_cv_, until, [&] { return in_flight_ == 0; })) {
      spdlog::warn("shutdown: {} requests still in flight after the {} ms drain bound; ending them", in_flight_,
                   std::chrono::duration_cast<std::chrono::milliseconds>(drain).count());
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
