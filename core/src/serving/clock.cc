#include "adpro/serving/clock.h"

#include <algorithm>

namespace adpro {

bool SteadyClock::WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, TimePoint until,
                            const std::function<bool()>& ready) {
  // wait_until with TimePoint::max() would overflow inside the library's conversion.
  if (until == TimePoint::max()) {
    cv.wait(lock, ready);
    return true;
  }
  return cv.wait_until(lock, until, ready);
}

std::shared_ptr<Clock> DefaultClock() {
  static const std::shared_ptr<Clock> clock = std::make_shared<SteadyClock>();
  return clock;
}

FakeClock::FakeClock(TimePoint start) : now_(start) {}

Clock::TimePoint FakeClock::Now() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return now_;
}

bool FakeClock::WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv, TimePoint until,
                          const std::function<bool()>& ready) {
  bool registered = false;
  bool result = false;
  for (;;) {
    if (ready()) {
      result = true;
      break;
    }
    {
      std::lock_guard<std::mutex> state(mutex_);
      if (now_ >= until) break;
      if (!registered) {
        waits_.insert(until);
        registered = true;
        waits_changed_.notify_all();
      }
    }
    // Advance moves the time and then calls the listener, which locks `lock`'s mutex before
    // notifying `cv`: the time check above and this wait cannot miss a move in between.
    cv.wait(lock);
  }
  if (registered) {
    std::lock_guard<std::mutex> state(mutex_);
    waits_.erase(waits_.find(until));
    waits_changed_.notify_all();
  }
  return result;
}

std::uint64_t FakeClock::AddWakeListener(std::function<void()> wake) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);
  const std::uint64_t handle = next_listener_++;
  listeners_.emplace(handle, std::move(wake));
  return handle;
}

void FakeClock::RemoveWakeListener(std::uint64_t handle) {
  std::lock_guard<std::mutex> lock(listeners_mutex_);  // waits for a running Advance's calls
  listeners_.erase(handle);
}

void FakeClock::Advance(Duration by) { AdvanceTo(Now() + by); }

void FakeClock::AdvanceTo(TimePoint to) {
  std::lock_guard<std::mutex> listeners(listeners_mutex_);
  {
    std::lock_guard<std::mutex> state(mutex_);
    now_ = std::max(now_, to);
  }
  for (const auto& listener : listeners_) listener.second();
}

void FakeClock::AwaitWaiter(TimePoint until) const {
  std::unique_lock<std::mutex> lock(mutex_);
  waits_changed_.wait(lock, [&] { return waits_.count(until) > 0; });
}

void FakeClock::AwaitNoWaiter(TimePoint until) const {
  std::unique_lock<std::mutex> lock(mutex_);
  waits_changed_.wait(lock, [&] { return waits_.count(until) == 0; });
}

std::size_t FakeClock::waiters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return waits_.size();
}

}  // namespace adpro
