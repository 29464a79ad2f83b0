// internal: one persistent thread that runs a task while the caller runs another, so the
// batcher can split a predictor step over two cores without creating a thread per step.
#pragma once
#include <pthread.h>

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

namespace adpro::internal {

class HelperThread {
 public:
  HelperThread() : thread_([this] { Loop(); }) {}
  ~HelperThread() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  HelperThread(const HelperThread&) = delete;
  HelperThread& operator=(const HelperThread&) = delete;

  // Runs `helper` on the helper thread and `mine` on the caller's, returns when both ended.
  void RunBoth(const std::function<void()>& mine, const std::function<void()>& helper) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      task_ = &helper;
    }
    cv_.notify_all();
    mine();
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return task_ == nullptr; });
  }

 private:
  void Loop() {
    pthread_setname_np(pthread_self(), "adpro-step2");
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      cv_.wait(lock, [&] { return stop_ || task_ != nullptr; });
      if (stop_) return;
      const std::function<void()>* task = task_;
      lock.unlock();
      (*task)();
      lock.lock();
      task_ = nullptr;
      cv_.notify_all();
    }
  }

  std::mutex mutex_;
  std::condition_variable cv_;
  const std::function<void()>* task_ = nullptr;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace adpro::internal
