// internal: the helper threads that ParallelFor borrows. On this kind of VM starting and
// joining a thread costs ~35 us, and a registration of two 512-point crops makes a dozen
// parallel passes of well under a millisecond each, so threads spawned per pass cost what
// the second core saved. The helpers are started once (as many as the process may use
// cores, less the caller's), wait on a condition variable, and take any job offered.
// A job never depends on a helper taking it: its caller runs every block no helper claimed,
// then waits only for the helpers already inside it. So a job makes progress with no
// helper free (all busy with other jobs, or none at all in a forked child), and jobs
// offered from inside a job cannot deadlock.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>

namespace adpro::internal {

// What a helper runs: Join() returns false once the job is closed (its caller finished and
// is waiting), else the helper may Run() and must Leave() after.
class HelperJob {
 public:
  virtual ~HelperJob() = default;
  bool Join();
  void Leave();
  virtual void Run() = 0;

 protected:
  // The caller, after running blocks itself: no helper may join from here on, and it
  // returns once every helper inside has left.
  void CloseAndWait();

 private:
  std::mutex mutex_;
  std::condition_variable left_;
  int inside_ = 0;
  bool closed_ = false;
};

class HelperPool {
 public:
  // The process's pool: UsableCpuCount() - 1 helpers, started on first use.
  static HelperPool& Instance();

  std::size_t size() const { return size_; }
  // Offers `job` to up to `helpers` helpers; returns at once.
  void Offer(const std::shared_ptr<HelperJob>& job, std::size_t helpers);

 private:
  explicit HelperPool(std::size_t helpers);
  void Serve();

  std::mutex mutex_;
  std::condition_variable offered_;
  std::deque<std::shared_ptr<HelperJob>> queue_;
  std::size_t size_ = 0;
};

}  // namespace adpro::internal
