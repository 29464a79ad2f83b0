// The time source of the serving engine's scheduling: deadlines, the batching delay, the
// shutdown drain bound, the cancelled-client memory and the reported timings. It is
// injected (StepBatcherOptions::clock, EngineOptions::clock) so that the scheduling policy
// is testable without the wall clock: SteadyClock in production, FakeClock in tests, whose
// time moves only when the test says so.
//
// Time points are std::chrono::steady_clock's, whichever clock produces them, so that a
// time stamped outside the engine (ServeRequest::received) and one stamped inside compare.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>

namespace adpro {

// Thread-safe: every method may be called from any thread.
class Clock {
 public:
  using TimePoint = std::chrono::steady_clock::time_point;
  using Duration = std::chrono::steady_clock::duration;

  virtual ~Clock() = default;

  virtual TimePoint Now() const = 0;

  // Blocks on `cv`, whose mutex `lock` holds, until `ready()` is true or Now() >= `until`;
  // returns ready(). `ready` is evaluated with the lock held; whoever makes it true notifies
  // `cv`, as with any condition variable. `until` = TimePoint::max(): no time limit.
  virtual bool WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, TimePoint until,
                         const std::function<bool()>& ready) = 0;

  // An object that waits on this clock registers `wake`, which notifies its condition
  // variables (locking the waiter's mutex, and nothing else); the clock calls it whenever its
  // time jumps (FakeClock::Advance), so that waits with a time limit re-check. A steady clock
  // never calls it. RemoveWakeListener returns once no call of that `wake` is running, so the
  // waiter may be destroyed after it. Neither may be called with the waiter's mutex held.
  virtual std::uint64_t AddWakeListener(std::function<void()> wake) = 0;
  virtual void RemoveWakeListener(std::uint64_t handle) = 0;
};

// std::chrono::steady_clock; waits are condition-variable waits with a timeout.
class SteadyClock final : public Clock {
 public:
  TimePoint Now() const override { return std::chrono::steady_clock::now(); }
  bool WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, TimePoint until,
                 const std::function<bool()>& ready) override;
  std::uint64_t AddWakeListener(std::function<void()> /*wake*/) override { return 0; }
  void RemoveWakeListener(std::uint64_t /*handle*/) override {}
};

// The process-wide SteadyClock (what a null clock option means).
std::shared_ptr<Clock> DefaultClock();

// A clock for tests: Now() stays where it is until Advance/AdvanceTo move it, and a wait
// with a time limit ends only when the clock is moved past that limit (or when its
// condition comes true). Tests synchronise with the code under test through AwaitWaiter
// ("the batcher now waits for time to pass, until t") instead of sleeping.
class FakeClock final : public Clock {
 public:
  // The default start is an arbitrary point an hour after steady_clock's epoch, so that
  // "start - 10 minutes" is still a valid time point.
  explicit FakeClock(TimePoint start = TimePoint(std::chrono::hours(1)));

  TimePoint Now() const override;
  bool WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, TimePoint until,
                 const std::function<bool()>& ready) override;
  std::uint64_t AddWakeListener(std::function<void()> wake) override;
  void RemoveWakeListener(std::uint64_t handle) override;

  // Moves time forward (never back) and wakes every listener, before returning.
  void Advance(Duration by);
  void AdvanceTo(TimePoint to);

  // Blocks until some thread is blocked in WaitUntil with exactly this time limit.
  void AwaitWaiter(TimePoint until) const;
  // Blocks until no thread is blocked in WaitUntil with this time limit. A wait ends, and is
  // no longer counted, with its waiter's mutex held: whatever that thread does next under
  // the mutex happens before any critical section of that mutex the caller begins afterwards.
  void AwaitNoWaiter(TimePoint until) const;
  // How many threads are blocked in WaitUntil now (with or without a time limit).
  std::size_t waiters() const;

 private:
  // Lock order: listeners_mutex_ -> (a waiter's mutex) -> mutex_. Advance calls the
  // listeners with listeners_mutex_ held, and they lock their waiter's mutex; WaitUntil
  // takes mutex_ with its waiter's mutex held. mutex_ is a leaf: nothing is locked under it.
  mutable std::mutex mutex_;  // guards now_ and waits_
  mutable std::condition_variable waits_changed_;
  TimePoint now_;
  std::multiset<TimePoint> waits_;  // the limits of the threads blocked in WaitUntil

  std::mutex listeners_mutex_;  // guards listeners_ and next_listener_
  std::map<std::uint64_t, std::function<void()>> listeners_;
  std::uint64_t next_listener_ = 1;
};

}  // namespace adpro
