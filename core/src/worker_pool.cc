#include "worker_pool.h"

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "adpro/usable_cpus.h"

namespace adpro::internal {
namespace {

// One RunOnHelpers call. `started` is guarded by the pool's mutex; `finished` is written
// under it too, and read without it by the caller's spin.
struct Call {
  void (*run)(void*);
  void* context;
  std::size_t started = 0;
  std::atomic<std::size_t> finished{0};
};

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#else
  std::this_thread::yield();
#endif
}

// Polls until `done()` or `budget` has passed; returns done()'s last value.
template <typename Done>
bool SpinFor(std::chrono::nanoseconds budget, const Done& done) {
  if (budget.count() <= 0) return done();
  const auto until = std::chrono::steady_clock::now() + budget;
  for (;;) {
    for (int i = 0; i < 32; ++i) {
      if (done()) return true;
      CpuRelax();
    }
    if (std::chrono::steady_clock::now() >= until) return done();
  }
}

// How long a helper polls for the next pass, and a caller for its helpers, before sleeping.
// A request alone splits some 40 passes over the helpers, microseconds apart, and a futex
// wake-up per pass crosses CPUs (on a VM, through the hypervisor). Long enough to span the
// gaps inside a request, short enough that little is burnt after its last pass; under load
// a registration runs on one thread and calls no helper. The value was measured, not
// derived (docs/registration.md, "helpers that poll before they sleep").
constexpr std::chrono::microseconds kSpinBeforeSleep{200};

class WorkerPool {
 public:
  // On one CPU a poller would only keep the thread it waits for off that CPU: no polling.
  explicit WorkerPool(std::size_t threads, bool poll)
      : poll_(poll ? kSpinBeforeSleep : std::chrono::microseconds(0)) {
    workers_.reserve(threads);
    for (std::size_t i = 0; i < threads; ++i) workers_.emplace_back([this] { Loop(); });
  }
  // Never destroyed (see Shared): helpers may still be asleep at exit, and static
  // destruction order would otherwise race with a late ParallelFor.
  ~WorkerPool() = delete;

  std::size_t size() const { return workers_.size(); }

  void Run(std::size_t helpers, void (*run)(void*), void* context) {
    Call call{run, context};
    helpers = std::min(helpers, workers_.size());
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t i = 0; i < helpers; ++i) queue_.push_back(&call);
      queued_.store(queue_.size(), std::memory_order_relaxed);
    }
    if (helpers == 1) work_.notify_one();
    else work_.notify_all();
    run(context);
    std::size_t started = 0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // Copies not picked up yet are withdrawn; those that started are waited for. A helper
      // counts itself as started in the same critical section in which it takes the copy.
      queue_.erase(std::remove(queue_.begin(), queue_.end(), &call), queue_.end());
      queued_.store(queue_.size(), std::memory_order_relaxed);
      started = call.started;
    }
    const auto all_finished = [&] { return call.finished.load(std::memory_order_acquire) == started; };
    if (SpinFor(poll_, all_finished)) return;
    std::unique_lock<std::mutex> lock(mutex_);
    done_.wait(lock, all_finished);
  }

 private:
  void Loop() {
    pthread_setname_np(pthread_self(), "adpro-helper");  // for top -H and gdb
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      if (queue_.empty()) {
        lock.unlock();
        SpinFor(poll_, [&] { return queued_.load(std::memory_order_relaxed) != 0; });
        lock.lock();
        work_.wait(lock, [&] { return !queue_.empty(); });
      }
      Call* call = queue_.front();
      queue_.pop_front();
      queued_.store(queue_.size(), std::memory_order_relaxed);
      ++call->started;
      lock.unlock();
      call->run(call->context);
      lock.lock();
      call->finished.fetch_add(1, std::memory_order_release);
      done_.notify_all();
    }
  }

  const std::chrono::microseconds poll_;
  std::mutex mutex_;
  std::condition_variable work_, done_;
  std::deque<Call*> queue_;
  std::atomic<std::size_t> queued_{0};  // queue_.size(), for the spinning helpers
  std::vector<std::thread> workers_;
};

WorkerPool& Shared() {
  // Leaked on purpose (~WorkerPool is deleted): the helpers live as long as the process.
  static WorkerPool* const pool =
      new WorkerPool(static_cast<std::size_t>(std::max(1, UsableCpuCount() - 1)), UsableCpuCount() > 1);
  return *pool;
}

}  // namespace

void RunOnHelpers(std::size_t helpers, void (*run)(void*), void* context) {
  if (helpers == 0) {
    run(context);
    return;
  }
  Shared().Run(helpers, run, context);
}

std::size_t HelperThreadCount() { return Shared().size(); }

}  // namespace adpro::internal
