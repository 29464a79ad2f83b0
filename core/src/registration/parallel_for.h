// internal: split [0, n) into blocks that threads take in turn. Used by the per-point
// passes of feature computation; each pass writes only its own points' slots, so no locks.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <memory>
#include <mutex>

#include "adpro/usable_cpus.h"
#include "helper_pool.h"

namespace adpro::internal {

// requested, or for 0 the CPUs this process may run on.
inline int ResolveThreadCount(int requested) { return requested > 0 ? requested : UsableCpuCount(); }

// Calls body(begin, end) on blocks of `block` items (the last may be shorter) from up to
// `threads` threads: the calling thread and up to threads - 1 helpers of the process's
// HelperPool that are free to join; each takes the next block as it finishes one. Blocks,
// not one contiguous chunk per thread, because the cost of a point varies within a cloud
// (an object's point has ~100 neighbours, a point of the sparse table a few) and a fixed
// half can hold more of the expensive ones. Which thread
// runs a block changes no result: every pass writes only its own items' slots. Per-point
// passes use blocks of 64; a few expensive items (refinements, hypotheses) 1-4.
template <typename Body>
void ParallelFor(std::size_t n, int threads, const Body& body, std::size_t block = 64) {
  block = std::max<std::size_t>(1, block);
  const std::size_t blocks = (n + block - 1) / block;
  const std::size_t t = std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), blocks));
  if (t == 1) {
    if (n > 0) body(std::size_t{0}, n);
    return;
  }
  // The blocks, taken in turn by the caller and the helpers that join (helper_pool.h). A
  // block that throws stops the others from starting, and the caller rethrows it.
  class Job final : public HelperJob {
   public:
    Job(std::size_t n, std::size_t block, std::size_t blocks, const Body& body)
        : n_(n), block_(block), blocks_(blocks), body_(body) {}
    void Run() override {
      try {
        for (std::size_t b = next_.fetch_add(1, std::memory_order_relaxed); b < blocks_;
             b = next_.fetch_add(1, std::memory_order_relaxed)) {
          body_(b * block_, std::min(n_, (b + 1) * block_));
        }
      } catch (...) {
        next_.store(blocks_, std::memory_order_relaxed);
        std::lock_guard<std::mutex> lock(error_mutex_);
        if (!error_) error_ = std::current_exception();
      }
    }
    // The caller's end: once every helper inside has left, the first exception, if any.
    void Finish() {
      CloseAndWait();
      if (error_) std::rethrow_exception(error_);
    }

   private:
    const std::size_t n_, block_, blocks_;
    const Body& body_;  // the caller's: helpers touch it only between Join and Leave
    std::atomic<std::size_t> next_{0};
    std::mutex error_mutex_;
    std::exception_ptr error_;
  };
  const auto job = std::make_shared<Job>(n, block, blocks, body);
  HelperPool::Instance().Offer(job, t - 1);
  job->Run();
  job->Finish();
}

}  // namespace adpro::internal
