#include "helper_pool.h"

#include <pthread.h>

#include <algorithm>
#include <thread>

#include "adpro/usable_cpus.h"

namespace adpro::internal {

bool HelperJob::Join() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return false;
  ++inside_;
  return true;
}

void HelperJob::Leave() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (--inside_ == 0) left_.notify_all();
}

void HelperJob::CloseAndWait() {
  std::unique_lock<std::mutex> lock(mutex_);
  closed_ = true;
  left_.wait(lock, [this] { return inside_ == 0; });
}

HelperPool& HelperPool::Instance() {
  // Never destroyed: helpers may still wait on it while the process exits.
  static HelperPool* pool = new HelperPool(static_cast<std::size_t>(std::max(UsableCpuCount() - 1, 0)));
  return *pool;
}

HelperPool::HelperPool(std::size_t helpers) : size_(helpers) {
  for (std::size_t k = 0; k < helpers; ++k) std::thread([this] { Serve(); }).detach();
}

void HelperPool::Offer(const std::shared_ptr<HelperJob>& job, std::size_t helpers) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (std::size_t k = 0; k < helpers; ++k) queue_.push_back(job);
  }
  if (helpers == 1) {
    offered_.notify_one();
  } else {
    offered_.notify_all();
  }
}

void HelperPool::Serve() {
  pthread_setname_np(pthread_self(), "adpro-helper");  // names show in top -H and gdb
  for (;;) {
    std::shared_ptr<HelperJob> job;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      offered_.wait(lock, [this] { return !queue_.empty(); });
      job = std::move(queue_.front());
      queue_.pop_front();
    }
    if (!job->Join()) continue;  // its caller finished it alone
    job->Run();
    job->Leave();
  }
}

}  // namespace adpro::internal
