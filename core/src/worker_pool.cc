#include "worker_pool.h"

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <vector>

#include "adpro/usable_cpus.h"

namespace adpro::internal {
namespace {

// One RunOnHelpers call. Every field is guarded by the pool's mutex.
struct Call {
  void (*run)(void*);
  void* context;
  std::size_t started = 0;
  std::size_t finished = 0;
};

class WorkerPool {
 public:
  explicit WorkerPool(std::size_t threads) {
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
    }
    if (helpers == 1) work_.notify_one();
    else work_.notify_all();
    run(context);
    std::unique_lock<std::mutex> lock(mutex_);
    // Copies not picked up yet are withdrawn; those that started are waited for. A helper
    // counts itself as started in the same critical section in which it takes the copy.
    queue_.erase(std::remove(queue_.begin(), queue_.end(), &call), queue_.end());
    done_.wait(lock, [&] { return call.finished == call.started; });
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      work_.wait(lock, [&] { return !queue_.empty(); });
      Call* call = queue_.front();
      queue_.pop_front();
      ++call->started;
      lock.unlock();
      call->run(call->context);
      lock.lock();
      ++call->finished;
      done_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable work_, done_;
  std::deque<Call*> queue_;
  std::vector<std::thread> workers_;
};

WorkerPool& Shared() {
  // Leaked on purpose (~WorkerPool is deleted): the helpers live as long as the process.
  static WorkerPool* const pool =
      new WorkerPool(static_cast<std::size_t>(std::max(1, UsableCpuCount() - 1)));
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
