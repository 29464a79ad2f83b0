// The batching policy alone, with a fake executor and a fake clock: deadlines, the queue
// bound, fairness, the batching delay, cancellation, the drain, exceptions, and exactly-once
// completion. No sleeps and no wall-clock thresholds: the test synchronises with the
// batcher through the executor's hooks (a Prepare that blocks until released, Steps that
// run only when permitted) and the clock's (AwaitWaiter: "the batcher now waits until t").
#include "adpro/serving/step_batcher.h"

#include <algorithm>
#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace adpro {
namespace {

using std::chrono::milliseconds;

Clock::Duration Ms(double ms) {
  return std::chrono::duration_cast<Clock::Duration>(std::chrono::duration<double, std::milli>(ms));
}

struct FakeItem final : StepItem {
  int id = 0;
  int steps_total = 1;
  double deadline_ms = 0;       // from `received`; 0: none
  bool block_prepare = false;   // Prepare waits for FakeExecutor::ReleasePrepare(id)
  bool throw_in_admit = false;
  bool throw_in_prepare = false;
  bool throw_in_start = false;
  bool throw_in_finish = false;  // the first Finish throws
  int throw_at_step = 0;         // the Step call of this (1-based) step throws, before changing anything
  int fail_at_step = 0;          // this step reports a failure for this item alone
  Status prepare_status;
  // What the executor did to it:
  bool started = false;
  int steps_done = 0;
  int finish_calls = 0;
  Status outcome;
};

struct Outcome {
  Status status;
  int steps_run = 0;   // the batcher's count
  int steps_done = 0;  // the executor's count (no step ran twice)
  int finish_calls = 0;
  StepTiming timing;
};

FakeItem& Fake(StepItem& item) { return static_cast<FakeItem&>(item); }
const FakeItem& Fake(const StepItem& item) { return static_cast<const FakeItem&>(item); }

std::vector<int> Ids(const std::vector<StepItem*>& items) {
  std::vector<int> ids;
  for (const StepItem* item : items) ids.push_back(Fake(*item).id);
  return ids;
}

class FakeExecutor final : public StepExecutor {
 public:
  explicit FakeExecutor(Clock* clock) : clock_(clock) {}

  Status Admit(StepItem& item) override {
    FakeItem& f = Fake(item);
    if (f.throw_in_admit) throw std::runtime_error("admit boom");
    if (f.deadline_ms > 0) f.deadline = f.received + Ms(f.deadline_ms);
    return Status::Ok();
  }

  Status Prepare(StepItem& item) override {
    FakeItem& f = Fake(item);
    {
      std::unique_lock<std::mutex> lock(mutex_);
      prepare_entered_.insert(f.id);
      cv_.notify_all();
      if (f.block_prepare) cv_.wait(lock, [&] { return released_.count(f.id) > 0; });
    }
    if (f.throw_in_prepare) throw std::runtime_error("prepare boom");
    return f.prepare_status;
  }

  void Start(const std::vector<StepItem*>& items, std::vector<Status>* /*statuses*/) override {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      start_calls_.push_back({Ids(items), clock_->Now()});
    }
    for (StepItem* item : items) {
      if (Fake(*item).throw_in_start) throw std::runtime_error("start boom");
    }
    for (StepItem* item : items) Fake(*item).started = true;
  }

  void Step(const std::vector<StepItem*>& items, std::vector<Status>* statuses) override {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      step_calls_.push_back(Ids(items));
      cv_.notify_all();
      cv_.wait(lock, [&] { return !gated_ || permits_ > 0; });
      if (gated_) --permits_;
    }
    for (StepItem* item : items) {
      const FakeItem& f = Fake(*item);
      if (f.throw_at_step == f.steps_done + 1) throw std::runtime_error("step boom");
    }
    for (std::size_t i = 0; i < items.size(); ++i) {
      FakeItem& f = Fake(*items[i]);
      EXPECT_TRUE(f.started) << "item " << f.id << " stepped before it started";
      EXPECT_FALSE(f.steps_done >= f.steps_total) << "item " << f.id << " stepped after it was done";
      if (f.fail_at_step == f.steps_done + 1) {
        (*statuses)[i] = Internal("fake step failure");
        continue;
      }
      ++f.steps_done;
    }
  }

  bool Done(const StepItem& item) const override { return Fake(item).steps_done >= Fake(item).steps_total; }

  void Finish(StepItem& item, Status status) override {
    FakeItem& f = Fake(item);
    ++f.finish_calls;
    if (f.throw_in_finish && f.finish_calls == 1) throw std::runtime_error("finish boom");
    f.outcome = std::move(status);
  }

  void Deliver(std::unique_ptr<StepItem> item) override {
    const FakeItem& f = Fake(*item);
    std::lock_guard<std::mutex> lock(mutex_);
    if (outcomes_.count(f.id) > 0) ADD_FAILURE() << "item " << f.id << " delivered twice";
    outcomes_[f.id] = {f.outcome, f.steps_run, f.steps_done, f.finish_calls, f.timing};
    delivery_order_.push_back(f.id);
    cv_.notify_all();
  }

  // --- the test's side ---
  void Submitted(int id) {
    std::lock_guard<std::mutex> lock(mutex_);
    submitted_.insert(id);
  }
  Outcome Await(int id) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return outcomes_.count(id) > 0; });
    return outcomes_.at(id);
  }
  // Waits in real time (the fake clock does not move): false when it was not delivered.
  bool DeliveredWithin(int id, std::chrono::milliseconds real_time) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, real_time, [&] { return outcomes_.count(id) > 0; });
  }
  bool Delivered(int id) {
    std::lock_guard<std::mutex> lock(mutex_);
    return outcomes_.count(id) > 0;
  }
  void AwaitPrepareEntered(int id) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return prepare_entered_.count(id) > 0; });
  }
  void ReleasePrepare(int id) {
    std::lock_guard<std::mutex> lock(mutex_);
    released_.insert(id);
    cv_.notify_all();
  }
  // Steps run only when permitted, from now on.
  void Gate() {
    std::lock_guard<std::mutex> lock(mutex_);
    gated_ = true;
  }
  void AllowSteps(int n) {
    std::lock_guard<std::mutex> lock(mutex_);
    permits_ += n;
    cv_.notify_all();
  }
  void Ungate() {
    std::lock_guard<std::mutex> lock(mutex_);
    gated_ = false;
    cv_.notify_all();
  }
  // Blocks until the n-th Step call has begun (with the gate closed, it waits in there).
  void AwaitStepCalls(std::size_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return step_calls_.size() >= n; });
  }
  std::vector<std::vector<int>> step_calls() {
    std::lock_guard<std::mutex> lock(mutex_);
    return step_calls_;
  }
  std::vector<std::pair<std::vector<int>, Clock::TimePoint>> start_calls() {
    std::lock_guard<std::mutex> lock(mutex_);
    return start_calls_;
  }
  std::vector<int> delivery_order() {
    std::lock_guard<std::mutex> lock(mutex_);
    return delivery_order_;
  }
  // Every submitted item was delivered exactly once (twice is caught in Deliver).
  void ExpectEachDeliveredOnce() {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int id : submitted_) EXPECT_EQ(outcomes_.count(id), 1u) << "item " << id << " never delivered";
    EXPECT_EQ(outcomes_.size(), submitted_.size());
  }

 private:
  Clock* clock_;
  std::mutex mutex_;  // guards everything below
  std::condition_variable cv_;
  std::set<int> submitted_, prepare_entered_, released_;
  bool gated_ = false;
  int permits_ = 0;
  std::vector<std::vector<int>> step_calls_;
  std::vector<std::pair<std::vector<int>, Clock::TimePoint>> start_calls_;
  std::map<int, Outcome> outcomes_;
  std::vector<int> delivery_order_;
};

class StepBatcherTest : public ::testing::Test {
 protected:
  void StartBatcher(StepBatcherOptions options) {
    options.clock = clock_;
    auto batcher = StepBatcher::Create(options, &executor_);
    ASSERT_TRUE(batcher.ok()) << batcher.status().ToString();
    batcher_ = std::move(*batcher);
  }
  // The batcher with a 1000-ms delay and two workers; `blocked` enters Prepare and stays there
  // until released, and then a second item is submitted, prepared and left waiting for it
  // (the fake clock never reaches the delay's end). Returns {blocked's id, the waiting one's}.
  std::pair<int, int> OneReadyWaitingForOneInPrepare(std::unique_ptr<FakeItem> blocked) {
    StepBatcherOptions options;
    options.max_queue_delay_ms = 1000;
    options.prepare_workers = 2;
    StartBatcher(options);
    blocked->block_prepare = true;
    const int b = Submit(std::move(blocked));
    executor_.AwaitPrepareEntered(b);
    const int a = Submit(2);
    clock_->AwaitWaiter(t0_ + Ms(1000));
    return {b, a};
  }

  static StepBatcherOptions NoDelay() {
    StepBatcherOptions options;
    options.max_queue_delay_ms = 0;
    return options;
  }

  std::unique_ptr<FakeItem> Item(int steps = 1, std::string client = "c") {
    auto item = std::make_unique<FakeItem>();
    item->id = next_id_++;
    item->steps_total = steps;
    item->client_key = std::move(client);
    return item;
  }
  int Submit(std::unique_ptr<FakeItem> item) {
    const int id = item->id;
    executor_.Submitted(id);
    batcher_->Submit(std::move(item));
    return id;
  }
  int Submit(int steps = 1, std::string client = "c") { return Submit(Item(steps, std::move(client))); }
  // Submits a marker that blocks in Prepare, and waits until it is there: with one worker,
  // every item submitted before it is then prepared and in the ready queue.
  int SubmitMarker(std::string client = "c") {
    auto marker = Item(1, std::move(client));
    marker->block_prepare = true;
    const int id = Submit(std::move(marker));
    executor_.AwaitPrepareEntered(id);
    return id;
  }

  void TearDown() override {
    executor_.Ungate();
    batcher_.reset();
    executor_.ExpectEachDeliveredOnce();
  }

  std::shared_ptr<FakeClock> clock_ = std::make_shared<FakeClock>();
  const Clock::TimePoint t0_ = clock_->Now();
  FakeExecutor executor_{clock_.get()};  // outlives the batcher
  std::unique_ptr<StepBatcher> batcher_;
  int next_id_ = 1;
};

TEST_F(StepBatcherTest, RefusesInvalidOptions) {
  StepBatcherOptions options;
  options.max_batch_size = 0;
  EXPECT_EQ(StepBatcher::Create(options, &executor_).status().code(), StatusCode::kInvalidArgument);
  options = {};
  options.max_queue_delay_ms = -1;
  EXPECT_EQ(StepBatcher::Create(options, &executor_).status().code(), StatusCode::kInvalidArgument);
  options = {};
  options.prepare_workers = 0;
  EXPECT_EQ(StepBatcher::Create(options, &executor_).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(StepBatcher::Create({}, nullptr).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(StepBatcherTest, RunsEveryItemToItsOwnEndExactlyOnce) {
  StartBatcher(NoDelay());
  std::vector<int> ids;
  for (int steps : {1, 5, 3, 8, 2}) ids.push_back(Submit(steps));
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const Outcome o = executor_.Await(ids[i]);
    EXPECT_TRUE(o.status.ok()) << o.status.ToString();
    EXPECT_EQ(o.steps_run, o.steps_done);
    EXPECT_EQ(o.finish_calls, 1);
  }
  EXPECT_EQ(executor_.Await(ids[3]).steps_done, 8);
  const StepBatcherLoad load = batcher_->Load();
  EXPECT_EQ(load.in_flight, 0u);
  EXPECT_EQ(load.queue_depth, 0u);
}

TEST_F(StepBatcherTest, AnIdleBatcherWaitsTheQueueDelayOnTheClock) {
  StepBatcherOptions options;
  options.max_queue_delay_ms = 5;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  StartBatcher(options);
  const int a = Submit(1);
  clock_->AwaitWaiter(t0_ + Ms(5));  // prepared at t0: waits for others until t0 + 5 ms
  clock_->Advance(Ms(4));
  EXPECT_TRUE(executor_.start_calls().empty());
  clock_->Advance(Ms(1));
  const Outcome o = executor_.Await(a);
  EXPECT_TRUE(o.status.ok());
  ASSERT_EQ(executor_.start_calls().size(), 1u);
  EXPECT_EQ(executor_.start_calls()[0].second, t0_ + Ms(5));
  EXPECT_DOUBLE_EQ(o.timing.queue_ms, 5.0);
  EXPECT_DOUBLE_EQ(o.timing.total_ms, 5.0);
}

// By default the delay waits only for items already submitted: a request alone in the
// batcher starts at once (the fake clock never moves), whatever the delay.
TEST_F(StepBatcherTest, ARequestAloneStartsWithoutTheDelay) {
  StepBatcherOptions options;
  options.max_queue_delay_ms = 1000;
  StartBatcher(options);
  const int a = Submit(2);
  const Outcome o = executor_.Await(a);
  EXPECT_TRUE(o.status.ok()) << o.status.ToString();
  ASSERT_EQ(executor_.start_calls().size(), 1u);
  EXPECT_EQ(executor_.start_calls()[0].second, t0_);
  EXPECT_DOUBLE_EQ(o.timing.queue_ms, 0.0);
}

// ... while another submitted item is still in Prepare, a ready one waits for it (up to the
// delay), and the two start as one batch once it is ready.
TEST_F(StepBatcherTest, AReadyItemWaitsForOneStillInPrepare) {
  const auto [b, a] = OneReadyWaitingForOneInPrepare(Item(2));
  EXPECT_TRUE(executor_.start_calls().empty());
  executor_.ReleasePrepare(b);
  for (int id : {a, b}) EXPECT_TRUE(executor_.Await(id).status.ok());
  const auto starts = executor_.start_calls();
  ASSERT_EQ(starts.size(), 1u) << "the two did not start as one batch";
  EXPECT_EQ(starts[0].second, t0_);  // at once when b was ready, not at the delay's end
  for (const auto& step : executor_.step_calls()) EXPECT_EQ(step.size(), 2u);
}

TEST_F(StepBatcherTest, AReadyItemStopsWaitingWhenTheOneInPrepareFails) {
  auto failing = Item(2);
  failing->prepare_status = InvalidArgument("gripper: too few points");
  const auto [b, a] = OneReadyWaitingForOneInPrepare(std::move(failing));
  executor_.ReleasePrepare(b);
  EXPECT_EQ(executor_.Await(b).status.code(), StatusCode::kInvalidArgument);
  // The fake clock never reaches the delay's end: only a re-plan when b ended starts a.
  ASSERT_TRUE(executor_.DeliveredWithin(a, std::chrono::seconds(10))) << "a waited for the failed b";
  EXPECT_TRUE(executor_.Await(a).status.ok());
  const auto starts = executor_.start_calls();
  ASSERT_EQ(starts.size(), 1u);
  EXPECT_EQ(starts[0].first, (std::vector<int>{a}));
  EXPECT_EQ(starts[0].second, t0_);
}

TEST_F(StepBatcherTest, AFullBatchStartsWithoutWaitingForTheDelay) {
  StepBatcherOptions options;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  options.max_batch_size = 3;
  StartBatcher(options);
  const int a = Submit(2), b = Submit(2), c = Submit(2);
  for (int id : {a, b, c}) EXPECT_TRUE(executor_.Await(id).status.ok());
  const auto starts = executor_.start_calls();
  ASSERT_EQ(starts.size(), 1u) << "the burst did not start as one batch";
  EXPECT_EQ(starts[0].first, (std::vector<int>{a, b, c}));
  EXPECT_EQ(starts[0].second, t0_);  // the clock never moved
  for (const auto& step : executor_.step_calls()) EXPECT_EQ(step.size(), 3u);
}

TEST_F(StepBatcherTest, ShutdownEndsTheBatchingDelay) {
  StepBatcherOptions options;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  StartBatcher(options);
  const int a = Submit(3);
  clock_->AwaitWaiter(t0_ + Ms(1000));
  batcher_->Shutdown(std::chrono::hours(1));  // the fake clock never gets there: drains
  const Outcome o = executor_.Await(a);
  EXPECT_TRUE(o.status.ok()) << o.status.ToString();
  EXPECT_EQ(executor_.start_calls().at(0).second, t0_);
}

TEST_F(StepBatcherTest, AQueuedItemExpiresAtItsDeadlineWhileTheWorkerIsBusy) {
  StartBatcher(NoDelay());
  auto slow = Item(1);
  slow->block_prepare = true;
  const int a = Submit(std::move(slow));
  executor_.AwaitPrepareEntered(a);  // the only worker is busy
  auto queued = Item(1);
  queued->deadline_ms = 10;
  const int b = Submit(std::move(queued));
  clock_->AwaitWaiter(t0_ + Ms(10));  // the idle batcher watches b's deadline
  clock_->Advance(Ms(10));
  const Outcome o = executor_.Await(b);  // at once, not when the worker frees
  EXPECT_EQ(o.status.code(), StatusCode::kDeadlineExceeded) << o.status.ToString();
  EXPECT_NE(o.status.message().find("queued"), std::string::npos) << o.status.message();
  EXPECT_FALSE(executor_.Delivered(a));
  executor_.ReleasePrepare(a);
  EXPECT_TRUE(executor_.Await(a).status.ok());
}

TEST_F(StepBatcherTest, ADeadlinePassingInPrepareEndsTheItemWhenPrepareReturns) {
  StartBatcher(NoDelay());
  auto item = Item(1);
  item->block_prepare = true;
  item->deadline_ms = 10;
  const int a = Submit(std::move(item));
  executor_.AwaitPrepareEntered(a);
  clock_->Advance(Ms(10));
  executor_.ReleasePrepare(a);
  const Outcome o = executor_.Await(a);
  EXPECT_EQ(o.status.code(), StatusCode::kDeadlineExceeded) << o.status.ToString();
  EXPECT_TRUE(executor_.start_calls().empty());
}

TEST_F(StepBatcherTest, ARunningItemExpiresAfterTheStepItsDeadlinePassedIn) {
  StepBatcherOptions options;
  options.max_batch_size = 2;
  options.max_queue_delay_ms = 1000;  // both start together
  options.wait_for_arrivals = true;  // hold for the burst's later items
  StartBatcher(options);
  executor_.Gate();
  auto expiring = Item(100);
  expiring->deadline_ms = 10;
  const int a = Submit(std::move(expiring));
  const int b = Submit(3);
  executor_.AwaitStepCalls(1);
  clock_->Advance(Ms(10));
  executor_.Ungate();
  const Outcome oa = executor_.Await(a);
  EXPECT_EQ(oa.status.code(), StatusCode::kDeadlineExceeded) << oa.status.ToString();
  EXPECT_EQ(oa.steps_run, 1);
  const Outcome ob = executor_.Await(b);  // its batch-mate goes on
  EXPECT_TRUE(ob.status.ok()) << ob.status.ToString();
  EXPECT_EQ(ob.steps_done, 3);
}

TEST_F(StepBatcherTest, AnItemWaitingForABatchSlotExpires) {
  StepBatcherOptions options = NoDelay();
  options.max_batch_size = 1;
  StartBatcher(options);
  executor_.Gate();
  const int a = Submit(5);
  executor_.AwaitStepCalls(1);
  auto waiting = Item(1);
  waiting->deadline_ms = 10;
  const int b = Submit(std::move(waiting));
  const int marker = SubmitMarker();  // b is in the ready queue now
  clock_->Advance(Ms(10));
  executor_.AllowSteps(1);
  const Outcome ob = executor_.Await(b);
  EXPECT_EQ(ob.status.code(), StatusCode::kDeadlineExceeded);
  EXPECT_NE(ob.status.message().find("batch slot"), std::string::npos) << ob.status.message();
  executor_.Ungate();
  executor_.ReleasePrepare(marker);
  EXPECT_TRUE(executor_.Await(a).status.ok());
  EXPECT_TRUE(executor_.Await(marker).status.ok());
}

TEST_F(StepBatcherTest, AFullQueueAnswersOverloadedInline) {
  StepBatcherOptions options = NoDelay();
  options.max_queue_size = 2;
  StartBatcher(options);
  auto busy = Item(1);
  busy->block_prepare = true;
  const int a = Submit(std::move(busy));
  executor_.AwaitPrepareEntered(a);  // in the worker: no longer queued
  const int b = Submit(1), c = Submit(1);
  EXPECT_EQ(batcher_->Load().queue_depth, 2u);
  EXPECT_EQ(batcher_->Load().in_flight, 3u);
  const int d = Submit(1);
  ASSERT_TRUE(executor_.Delivered(d)) << "a refusal is answered inline";
  const Outcome od = executor_.Await(d);
  EXPECT_EQ(od.status.code(), StatusCode::kOverloaded);
  EXPECT_NE(od.status.message().find("queue full"), std::string::npos) << od.status.message();
  executor_.ReleasePrepare(a);
  for (int id : {a, b, c}) EXPECT_TRUE(executor_.Await(id).status.ok());
}

TEST_F(StepBatcherTest, ALongItemNeverKeepsNewcomersFromJoiningAtTheNextStep) {
  StepBatcherOptions options = NoDelay();
  options.max_batch_size = 4;
  StartBatcher(options);
  executor_.Gate();
  const int long_item = Submit(50);
  executor_.AwaitStepCalls(1);  // the long item is in its first step
  const int s1 = Submit(2), s2 = Submit(2);
  const int marker = SubmitMarker();
  executor_.AllowSteps(1);
  executor_.AwaitStepCalls(2);
  EXPECT_EQ(executor_.step_calls()[1], (std::vector<int>{long_item, s1, s2}));
  executor_.Ungate();
  EXPECT_TRUE(executor_.Await(s1).status.ok());
  EXPECT_TRUE(executor_.Await(s2).status.ok());
  executor_.ReleasePrepare(marker);
  EXPECT_TRUE(executor_.Await(long_item).status.ok());
  EXPECT_TRUE(executor_.Await(marker).status.ok());
  const std::vector<int> order = executor_.delivery_order();
  ASSERT_GE(order.size(), 2u);
  EXPECT_EQ(std::vector<int>(order.begin(), order.begin() + 2), (std::vector<int>{s1, s2}))
      << "the short items finish first, after their own 2 steps";
  const auto starts = executor_.start_calls();
  ASSERT_GE(starts.size(), 2u);
  EXPECT_EQ(starts[0].first, std::vector<int>{long_item});
  EXPECT_EQ(starts[1].first, (std::vector<int>{s1, s2}));
}

TEST_F(StepBatcherTest, ItemsJoinInArrivalOrder) {
  StepBatcherOptions options = NoDelay();
  options.max_batch_size = 1;
  StartBatcher(options);
  executor_.Gate();
  const int a = Submit(3);
  executor_.AwaitStepCalls(1);
  const int b = Submit(1), c = Submit(2), d = Submit(1);
  const int marker = SubmitMarker();
  executor_.ReleasePrepare(marker);
  executor_.Ungate();
  for (int id : {a, b, c, d, marker}) EXPECT_TRUE(executor_.Await(id).status.ok());
  std::vector<int> started;
  for (const auto& call : executor_.start_calls()) {
    ASSERT_EQ(call.first.size(), 1u);
    started.push_back(call.first[0]);
  }
  EXPECT_EQ(started, (std::vector<int>{a, b, c, d, marker}));
}

TEST_F(StepBatcherTest, CancelClientEndsQueuedWorkAtOnceAndRunningWorkAtTheNextStep) {
  StartBatcher(NoDelay());
  executor_.Gate();
  const int running = Submit(10, "gone");
  executor_.AwaitStepCalls(1);
  const int queued = Submit(1, "gone");
  const int marker = SubmitMarker("stays");
  batcher_->CancelClient("gone");
  const Outcome oq = executor_.Await(queued);
  EXPECT_EQ(oq.status.code(), StatusCode::kCancelled);
  EXPECT_EQ(executor_.step_calls().size(), 1u);
  executor_.AllowSteps(1);
  const Outcome orun = executor_.Await(running);
  EXPECT_EQ(orun.status.code(), StatusCode::kCancelled);
  EXPECT_EQ(orun.steps_run, 1);
  executor_.Ungate();
  executor_.ReleasePrepare(marker);
  EXPECT_TRUE(executor_.Await(marker).status.ok());
  // A later item of the cancelled client is dropped too, when a worker takes it...
  const int late = Submit(1, "gone");
  EXPECT_EQ(executor_.Await(late).status.code(), StatusCode::kCancelled);
  // ...until the cancellation is older than cancel_memory.
  clock_->Advance(batcher_->options().cancel_memory + Ms(1));
  EXPECT_TRUE(executor_.Await(Submit(1, "gone")).status.ok());
}

TEST_F(StepBatcherTest, ShutdownDrainsAdmittedWorkThenRefuses) {
  StartBatcher(NoDelay());
  executor_.Gate();
  const int a = Submit(3), b = Submit(3);
  executor_.AwaitStepCalls(1);
  std::thread shutdown([&] { batcher_->Shutdown(milliseconds(10)); });
  clock_->AwaitWaiter(t0_ + Ms(10));  // draining, for up to 10 ms on the clock
  const int refused = Submit(1);
  const Outcome orefused = executor_.Await(refused);
  EXPECT_EQ(orefused.status.code(), StatusCode::kOverloaded);
  EXPECT_NE(orefused.status.message().find("shutting down"), std::string::npos);
  executor_.Ungate();
  shutdown.join();
  EXPECT_TRUE(executor_.Await(a).status.ok());
  EXPECT_TRUE(executor_.Await(b).status.ok());
  EXPECT_EQ(executor_.Await(Submit(1)).status.code(), StatusCode::kOverloaded);
  batcher_->Shutdown(milliseconds(0));  // idempotent
}

TEST_F(StepBatcherTest, ShutdownPastTheDrainBoundEndsEverythingWithInternal) {
  StartBatcher(NoDelay());
  executor_.Gate();
  const int running = Submit(10);
  executor_.AwaitStepCalls(1);
  const int ready = Submit(1);
  const int preparing = SubmitMarker();
  const int pending = Submit(1);
  std::thread shutdown([&] { batcher_->Shutdown(milliseconds(10)); });
  clock_->AwaitWaiter(t0_ + Ms(10));
  clock_->Advance(Ms(10));
  clock_->AwaitNoWaiter(t0_ + Ms(10));  // the drain bound ran out: the batcher aborts
  executor_.Ungate();
  executor_.ReleasePrepare(preparing);
  shutdown.join();
  for (int id : {running, ready, preparing, pending}) {
    const Outcome o = executor_.Await(id);
    EXPECT_EQ(o.status.code(), StatusCode::kInternal) << id << ": " << o.status.ToString();
    EXPECT_NE(o.status.message().find("shut down"), std::string::npos) << o.status.message();
  }
  EXPECT_EQ(executor_.Await(running).steps_run, 1);
  EXPECT_EQ(batcher_->Load().in_flight, 0u);
}

TEST_F(StepBatcherTest, TheDestructorEndsWhatIsLeft) {
  StepBatcherOptions options;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  options.max_batch_size = 8;
  StartBatcher(options);
  const int a = Submit(1);
  clock_->AwaitWaiter(t0_ + Ms(1000));
  batcher_.reset();
  EXPECT_EQ(executor_.Await(a).status.code(), StatusCode::kInternal);
}

TEST_F(StepBatcherTest, AnExceptionInAdmitOrPrepareFailsOnlyThatItem) {
  StartBatcher(NoDelay());
  auto admit = Item(1);
  admit->throw_in_admit = true;
  const int bad_admit = Submit(std::move(admit));
  const Outcome oa = executor_.Await(bad_admit);
  EXPECT_EQ(oa.status.code(), StatusCode::kInternal);
  EXPECT_NE(oa.status.message().find("admit boom"), std::string::npos) << oa.status.message();

  const int before = Submit(2);
  auto prepare = Item(2);
  prepare->throw_in_prepare = true;
  const int bad_prepare = Submit(std::move(prepare));
  auto refused = Item(2);
  refused->prepare_status = InvalidArgument("gripper: too few points");
  const int bad_input = Submit(std::move(refused));
  const int after = Submit(2);
  const Outcome op = executor_.Await(bad_prepare);
  EXPECT_EQ(op.status.code(), StatusCode::kInternal);
  EXPECT_NE(op.status.message().find("prepare boom"), std::string::npos) << op.status.message();
  EXPECT_EQ(executor_.Await(bad_input).status.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(executor_.Await(before).status.ok());
  EXPECT_TRUE(executor_.Await(after).status.ok());
}

TEST_F(StepBatcherTest, AnExceptionInABatchedStepFailsOnlyTheItemThatThrew) {
  StepBatcherOptions options;
  options.max_batch_size = 3;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  StartBatcher(options);
  const int a = Submit(3);
  auto thrower = Item(3);
  thrower->throw_at_step = 2;
  const int b = Submit(std::move(thrower));
  const int c = Submit(3);
  const Outcome ob = executor_.Await(b);
  EXPECT_EQ(ob.status.code(), StatusCode::kInternal);
  EXPECT_NE(ob.status.message().find("step boom"), std::string::npos) << ob.status.message();
  EXPECT_EQ(ob.steps_done, 1);
  for (int id : {a, c}) {
    const Outcome o = executor_.Await(id);
    EXPECT_TRUE(o.status.ok()) << o.status.ToString();
    EXPECT_EQ(o.steps_done, 3) << "a batch-mate stepped twice or skipped a step";
    EXPECT_EQ(o.steps_run, 3);
  }
  // Step 1 together, step 2 thrown and then run one item at a time, step 3 without b.
  EXPECT_EQ(executor_.step_calls(),
            (std::vector<std::vector<int>>{{a, b, c}, {a, b, c}, {a}, {b}, {c}, {a, c}}));
  // The batcher goes on serving (a full batch of three starts at once).
  const int d = Submit(2), e = Submit(2), f = Submit(2);
  for (int id : {d, e, f}) EXPECT_TRUE(executor_.Await(id).status.ok());
}

TEST_F(StepBatcherTest, AnExceptionInABatchedStartFailsOnlyTheItemThatThrew) {
  StepBatcherOptions options;
  options.max_batch_size = 3;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  StartBatcher(options);
  const int a = Submit(2);
  auto thrower = Item(2);
  thrower->throw_in_start = true;
  const int b = Submit(std::move(thrower));
  const int c = Submit(2);
  const Outcome ob = executor_.Await(b);
  EXPECT_EQ(ob.status.code(), StatusCode::kInternal);
  EXPECT_NE(ob.status.message().find("start boom"), std::string::npos) << ob.status.message();
  EXPECT_DOUBLE_EQ(ob.timing.run_ms, 0.0);
  for (int id : {a, c}) EXPECT_TRUE(executor_.Await(id).status.ok());
  EXPECT_EQ(executor_.step_calls(), (std::vector<std::vector<int>>{{a, c}, {a, c}}));
}

TEST_F(StepBatcherTest, AStepFailureReportedForOneItemEndsOnlyThatItem) {
  StepBatcherOptions options;
  options.max_batch_size = 2;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  StartBatcher(options);
  auto failing = Item(4);
  failing->fail_at_step = 2;
  const int a = Submit(std::move(failing));
  const int b = Submit(4);
  const Outcome oa = executor_.Await(a);
  EXPECT_EQ(oa.status.code(), StatusCode::kInternal);
  EXPECT_EQ(oa.status.message(), "fake step failure");
  EXPECT_EQ(oa.steps_run, 1);
  const Outcome ob = executor_.Await(b);
  EXPECT_TRUE(ob.status.ok());
  EXPECT_EQ(ob.steps_done, 4);
}

TEST_F(StepBatcherTest, AnExceptionInFinishStillDeliversOnceWithInternal) {
  StartBatcher(NoDelay());
  auto thrower = Item(2);
  thrower->throw_in_finish = true;
  const int a = Submit(std::move(thrower));
  const int b = Submit(2);
  const Outcome oa = executor_.Await(a);
  EXPECT_EQ(oa.status.code(), StatusCode::kInternal);
  EXPECT_NE(oa.status.message().find("finish boom"), std::string::npos) << oa.status.message();
  EXPECT_EQ(oa.finish_calls, 2);
  EXPECT_TRUE(executor_.Await(b).status.ok());
}

TEST_F(StepBatcherTest, TimingsAreMeasuredOnTheInjectedClock) {
  StepBatcherOptions options = NoDelay();
  StartBatcher(options);
  executor_.Gate();
  auto item = Item(2);
  item->block_prepare = true;
  const int a = Submit(std::move(item));
  executor_.AwaitPrepareEntered(a);
  clock_->Advance(Ms(3));  // 3 ms in Prepare
  executor_.ReleasePrepare(a);
  executor_.AwaitStepCalls(1);
  clock_->Advance(Ms(7));  // 7 ms in the first step
  executor_.Ungate();
  const Outcome o = executor_.Await(a);
  ASSERT_TRUE(o.status.ok());
  EXPECT_DOUBLE_EQ(o.timing.queue_ms, 0.0);
  EXPECT_DOUBLE_EQ(o.timing.prepare_ms, 3.0);
  EXPECT_DOUBLE_EQ(o.timing.start_ms, 0.0);
  EXPECT_DOUBLE_EQ(o.timing.run_ms, 7.0);
  EXPECT_DOUBLE_EQ(o.timing.total_ms, 10.0);
}

// The heartbeat's count, for a test to wait on (it runs on the batcher thread).
class Beats {
 public:
  void Beat() {
    std::lock_guard<std::mutex> lock(mutex_);
    ++count_;
    cv_.notify_all();
  }
  void AwaitAtLeast(int n) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return count_ >= n; });
  }
  int count() {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  int count_ = 0;
};

TEST_F(StepBatcherTest, AnIdleBatcherBeatsOncePerHeartbeatPeriodOnTheClock) {
  Beats beats;
  StepBatcherOptions options = NoDelay();
  options.heartbeat = [&] { beats.Beat(); };
  options.heartbeat_period = Ms(100);
  StartBatcher(options);
  beats.AwaitAtLeast(1);             // at once
  clock_->AwaitWaiter(t0_ + Ms(100));  // idle, but it wakes for the next beat
  EXPECT_EQ(beats.count(), 1);
  clock_->Advance(Ms(100));
  beats.AwaitAtLeast(2);
  clock_->AwaitWaiter(t0_ + Ms(200));
  EXPECT_EQ(beats.count(), 2);
}

TEST_F(StepBatcherTest, AHangingStepStopsTheHeartbeatUntilItReturns) {
  Beats beats;
  StepBatcherOptions options = NoDelay();
  options.heartbeat = [&] { beats.Beat(); };
  options.heartbeat_period = Ms(100);
  StartBatcher(options);
  beats.AwaitAtLeast(1);
  executor_.Gate();
  const int a = Submit(1);
  executor_.AwaitStepCalls(1);  // the batcher thread is inside Step now, held by the gate
  const int before = beats.count();
  clock_->Advance(Ms(1000));    // ten periods pass while the step hangs: no beat
  EXPECT_EQ(beats.count(), before);
  executor_.AllowSteps(1);
  EXPECT_TRUE(executor_.Await(a).status.ok());
  beats.AwaitAtLeast(before + 1);  // the loop turns again: it beats at once
}

TEST_F(StepBatcherTest, APrepareRunningPastItsLimitStopsTheHeartbeatUntilItReturns) {
  Beats beats;
  StepBatcherOptions options = NoDelay();
  options.heartbeat = [&] { beats.Beat(); };
  options.heartbeat_period = Ms(100);
  options.heartbeat_prepare_limit = Ms(500);
  StartBatcher(options);
  beats.AwaitAtLeast(1);
  // The first beat has returned and the next is planned from t0: advancing the clock before
  // that would plan it from the advanced time, and no beat would come at t0 + 400 ms.
  clock_->AwaitWaiter(t0_ + Ms(100));
  auto item = Item(1);
  item->block_prepare = true;  // a registration that hangs
  const int a = Submit(std::move(item));
  executor_.AwaitPrepareEntered(a);
  clock_->Advance(Ms(400));  // within the limit: the idle batcher still beats
  beats.AwaitAtLeast(2);
  clock_->AwaitWaiter(t0_ + Ms(500));
  const int before = beats.count();
  clock_->Advance(Ms(200));  // 600 ms in Prepare: past the limit
  clock_->AwaitWaiter(t0_ + Ms(700));  // the batcher looked, and waits for the next check
  EXPECT_EQ(beats.count(), before);
  executor_.ReleasePrepare(a);
  EXPECT_TRUE(executor_.Await(a).status.ok());
  clock_->Advance(Ms(200));
  beats.AwaitAtLeast(before + 1);  // healthy again
}

TEST_F(StepBatcherTest, TheStepObserverSeesEveryStepsBatchSize) {
  std::mutex mutex;
  std::vector<std::size_t> observed;
  StepBatcherOptions options;
  options.max_queue_delay_ms = 1000;
  options.wait_for_arrivals = true;  // hold for the burst's later items
  options.max_batch_size = 2;
  options.on_step = [&](std::size_t n) {
    std::lock_guard<std::mutex> lock(mutex);
    observed.push_back(n);
  };
  StartBatcher(options);
  const int a = Submit(3), b = Submit(1);
  for (int id : {a, b}) EXPECT_TRUE(executor_.Await(id).status.ok());
  std::vector<std::size_t> stepped;
  for (const auto& step : executor_.step_calls()) stepped.push_back(step.size());
  std::lock_guard<std::mutex> lock(mutex);
  EXPECT_EQ(observed, stepped);
  EXPECT_EQ(observed, (std::vector<std::size_t>{2, 1, 1}));
}

}  // namespace
}  // namespace adpro
