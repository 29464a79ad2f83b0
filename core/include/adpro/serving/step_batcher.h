// Continuous batching at step granularity, model-agnostic (DESIGN.md §4, batching), as
// Triton separates its scheduler from its backends: the StepBatcher owns admission, the
// queues, deadlines, cancellation, the drain at shutdown, the batching delay and
// exactly-once completion; a StepExecutor does the work and knows nothing of queues.
//
// An item's life: Submit -> Admit (the caller's thread) -> queue -> Prepare (a worker) ->
// ready queue -> Start at a step boundary, with the other newcomers -> Step, with every
// running item, until Done -> Finish -> Deliver. Items join the running batch at step
// boundaries, oldest ready first (FIFO), while fewer than max_batch_size run; each leaves
// when its own work is done, so a long item never holds a short one back and never keeps a
// newcomer from joining at the next step.
//
// Every submitted item ends exactly once (Finish, then Deliver), with:
//   what Admit returned     when it refuses (inline, on the caller's thread);
//   kOverloaded             when max_queue_size items already wait, or after Shutdown began;
//   kDeadlineExceeded       when its deadline passes: queued (ended at the next step boundary,
//                           or at once by an idle batcher), being prepared (when Prepare
//                           returns), waiting for a slot, or running (after the step);
//   kCancelled              after CancelClient(its client_key): at once when queued, else at
//                           the next boundary;
//   kInternal               when Shutdown's drain bound ran out, or when the executor threw
//                           for it (the message names the phase and what was thrown);
//   what the executor said  when Prepare, Start or Step reported a failure for it;
//   kOk                     when Done.
// A failure or an exception of one item never ends its batch-mates, and no exception leaves
// the batcher's threads.
//
// Time (deadlines, the batching delay, the drain bound, timings) is the injected Clock's.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "adpro/serving/clock.h"
#include "adpro/status.h"

namespace adpro {

// Where an item's time went, in milliseconds on the batcher's clock; filled by the batcher
// before StepExecutor::Finish.
struct StepTiming {
  double queue_ms = 0;    // waiting for a worker, then for a batch slot
  double prepare_ms = 0;  // in Prepare
  double start_ms = 0;    // the Start call this item joined the batch with
  double run_ms = 0;      // from the end of Start to the end (0 if it never started)
  double total_ms = 0;    // from `received` to the end
};

// The batcher's view of one unit of work. An executor derives its per-item state from it
// and submits instances of its own type; the executor's methods may static_cast the items
// they are given back to that type, since only it creates them.
class StepItem {
 public:
  StepItem() = default;
  virtual ~StepItem() = default;
  StepItem(const StepItem&) = delete;
  StepItem& operator=(const StepItem&) = delete;

  // Set by the submitter, or by StepExecutor::Admit:
  std::string client_key;  // CancelClient(client_key) ends this item; empty: never cancelled
  Clock::TimePoint received{};  // when it arrived; the default means Submit's time
  Clock::TimePoint deadline = Clock::TimePoint::max();  // max: none

  // Filled by the batcher, for StepExecutor::Finish:
  StepTiming timing;
  int steps_run = 0;  // Step calls that succeeded for this item

 private:
  friend class StepBatcher;
  bool admitted_ = false;  // counted in in_flight
  bool started_ = false;   // Start succeeded
  Clock::TimePoint prepared_at_{}, started_at_{};
};

// The work, model-specific. The batcher calls Admit on submitting threads, Prepare on its
// workers (several items at once when there are several workers), everything else on its
// batcher thread, except Finish and Deliver, which run wherever the item ends.
//
// Exceptions: one that leaves Admit, Prepare or Done ends that item with kInternal. Start
// and Step must be all-or-nothing when they throw (throw before changing any item, or catch
// per item and report it in `statuses`): the batcher then calls them again for each item
// alone, and an item whose call throws alone ends with kInternal, while its batch-mates go
// on from exactly where they were. If Finish throws, it is called once more with kInternal
// naming the exception. What Deliver throws is logged.
class StepExecutor {
 public:
  virtual ~StepExecutor() = default;

  // Cheap checks at admission, before the queue bound (no I/O, no heavy work); may set
  // item.deadline. Non-OK refuses the item with that status.
  virtual Status Admit(StepItem& item) = 0;
  // The per-item work that needs no batch. Non-OK ends the item with that status.
  virtual Status Prepare(StepItem& item) = 0;
  // Makes the items joining the batch at this step boundary steppable. (*statuses)[i] is
  // items[i]'s, OK on entry; a non-OK one ends that item.
  virtual void Start(const std::vector<StepItem*>& items, std::vector<Status>* statuses) = 0;
  // One step of every running item; statuses as for Start.
  virtual void Step(const std::vector<StepItem*>& items, std::vector<Status>* statuses) = 0;
  // Whether the item's work is complete (asked after Start and after every Step).
  virtual bool Done(const StepItem& item) const = 0;
  // Builds the item's outcome for `status` (for OK: from its completed work, which may still
  // fail), not yet handed over. Called exactly once per item, apart from the retry above.
  virtual void Finish(StepItem& item, Status status) = 0;
  // Hands the outcome over (a callback, a promise) and lets the item go. Called exactly once
  // per item, after Finish, once the item no longer counts in Load().
  virtual void Deliver(std::unique_ptr<StepItem> item) = 0;
};

struct StepBatcherOptions {
  std::size_t max_batch_size = 32;  // items in one Step call, in [1, 1024]
  // An idle batcher (nothing running) waits this long after the first item became ready for
  // others to join, so that a burst starts as one batch; it starts at once when
  // max_batch_size items are ready or when Shutdown has begun. A running batch never waits:
  // newcomers join at the next step. In [0, 1000].
  double max_queue_delay_ms = 1.0;
  // false: the delay waits only while other submitted items are not ready yet (queued for
  // or in Prepare); once every submitted item is ready, they start, since what has not
  // arrived joins at a step boundary anyway. A request alone starts at once (a controller
  // at one call in flight gains the whole delay). true: it waits for arrivals too.
  bool wait_for_arrivals = false;
  std::size_t max_queue_size = 64;  // items waiting for a worker or a batch slot; beyond: kOverloaded
  int prepare_workers = 1;          // threads that run Prepare, in [1, 64]
  // CancelClient's key is remembered this long, on the batcher's clock, so that items of a
  // vanished client past the queues (in Prepare, in the batch) are ended too.
  std::chrono::milliseconds cancel_memory{std::chrono::minutes(5)};
  std::shared_ptr<Clock> clock;  // null: DefaultClock()
  // Observers, called on the batcher thread; they must be cheap and never block.
  // `on_step`: after every Step call, with the number of items it stepped (a batch-size
  // histogram). `heartbeat`: about once per `heartbeat_period` of the clock while the engine
  // is healthy: the batcher's loop turns (idle or busy), and no Prepare has been running for
  // longer than `heartbeat_prepare_limit` (zero: not checked). A Start or Step that hangs,
  // or a worker stuck in Prepare, stops the beats: the liveness a watchdog wants.
  std::function<void(std::size_t batch_size)> on_step;
  std::function<void()> heartbeat;
  Clock::Duration heartbeat_period = std::chrono::seconds(1);
  Clock::Duration heartbeat_prepare_limit = Clock::Duration::zero();
  Status Validate() const;
};

struct StepBatcherLoad {
  std::size_t queue_depth = 0;  // admitted, waiting for a worker or a batch slot
  std::size_t in_flight = 0;    // admitted, not yet ended (queued ones included)
  std::size_t running = 0;      // in the batch now
};

// Thread-safe: Submit, CancelClient, Load and Shutdown may be called from any thread,
// including from Deliver (except Shutdown, which joins the thread Deliver may run on).
class StepBatcher {
 public:
  // Starts the workers and the batcher thread. `executor` must outlive the batcher.
  static StatusOr<std::unique_ptr<StepBatcher>> Create(const StepBatcherOptions& options, StepExecutor* executor);
  ~StepBatcher();  // Shutdown(0)
  StepBatcher(const StepBatcher&) = delete;
  StepBatcher& operator=(const StepBatcher&) = delete;

  // Takes the item; it ends exactly once (inline when refused).
  void Submit(std::unique_ptr<StepItem> item);

  // Ends the queued items of `client_key` now (kCancelled) and the rest of its items at the
  // next step boundary or when their Prepare returns; items submitted with that key later
  // (within cancel_memory) too, when they leave Prepare.
  void CancelClient(const std::string& client_key);

  StepBatcherLoad Load() const;
  const StepBatcherOptions& options() const { return options_; }
  Clock& clock() const { return *clock_; }

  // Stops admitting (kOverloaded), lets admitted items end for up to `drain` on the clock,
  // then ends what is left with kInternal and joins the threads. Idempotent; a second call
  // while the first drains returns at once.
  void Shutdown(Clock::Duration drain);

 private:
  struct Ending {
    std::unique_ptr<StepItem> item;
    Status status;
  };

  StepBatcher(const StepBatcherOptions& options, StepExecutor* executor);
  void WorkerLoop();
  void BatcherLoop();
  // Finish + Deliver, with the exception handling above; never with mutex_ held.
  void End(std::unique_ptr<StepItem> item, Status status);
  void EndAll(std::vector<Ending>& ending);
  bool CancelledLocked(const StepItem& item, Clock::TimePoint now) const;
  void CollectExpiredQueuedLocked(Clock::TimePoint now, std::vector<Ending>* ending);
  Clock::TimePoint EarliestQueuedDeadlineLocked() const;
  void StartJoining(std::vector<std::unique_ptr<StepItem>>& joining, std::vector<std::unique_ptr<StepItem>>& active);
  void StepActive(std::vector<std::unique_ptr<StepItem>>& active);
  void RetireActive(std::vector<std::unique_ptr<StepItem>>& active);
  // Runs Start or Step on `items`; when the batched call throws, once per item alone.
  void RunIsolated(bool start, const std::vector<StepItem*>& items, std::vector<Status>* statuses);
  // Calls the heartbeat when its period has passed and the engine is healthy; returns when
  // the next one is due.
  Clock::TimePoint Beat();

  const StepBatcherOptions options_;
  StepExecutor* const executor_;
  const std::shared_ptr<Clock> clock_;
  std::uint64_t clock_listener_ = 0;
  Clock::TimePoint next_beat_{};  // the batcher thread's own

  mutable std::mutex mutex_;  // guards everything below
  // Workers wait on worker_cv_; the batcher thread on batcher_cv_; Shutdown on drained_cv_.
  std::condition_variable worker_cv_, batcher_cv_, drained_cv_;
  std::deque<std::unique_ptr<StepItem>> pending_;  // admitted, waiting for a worker
  std::deque<std::unique_ptr<StepItem>> ready_;    // prepared, waiting for a batch slot
  std::size_t in_flight_ = 0;
  std::size_t running_ = 0;
  // Bumped when what an idle batcher plans on changes (a queue gains an item, or an admitted
  // item ends while others are ready): it re-plans.
  std::uint64_t queue_generation_ = 0;
  bool admitting_ = true;
  bool draining_ = false;  // Shutdown has begun
  bool aborting_ = false;  // the drain bound ran out: end everything now
  bool stopped_ = false;   // threads exit once their queues are empty
  std::map<std::string, Clock::TimePoint> cancelled_clients_;  // key -> when cancelled
  std::multiset<Clock::TimePoint> preparing_;  // when each Prepare running now began
  std::vector<std::thread> workers_;
  std::thread batcher_;
};

}  // namespace adpro
