// internal: split [0, n) into blocks that threads take in turn. Used by the per-point
// passes of feature computation; each pass writes only its own points' slots, so no locks.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <thread>
#include <vector>

#include "adpro/usable_cpus.h"

namespace adpro::internal {

// requested, or for 0 the CPUs this process may run on.
inline int ResolveThreadCount(int requested) { return requested > 0 ? requested : UsableCpuCount(); }

// Calls body(begin, end) on blocks of `block` items (the last may be shorter) from
// `threads` threads (the calling thread is one of them); each thread takes the next block
// as it finishes one. Blocks, not one contiguous chunk per thread, because the cost of a
// point varies within a cloud (an object's point has ~100 neighbours, a point of the
// sparse table a few) and a fixed half can hold more of the expensive ones. Which thread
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
  std::atomic<std::size_t> next{0};
  const auto run = [&] {
    for (std::size_t b = next.fetch_add(1, std::memory_order_relaxed); b < blocks;
         b = next.fetch_add(1, std::memory_order_relaxed)) {
      body(b * block, std::min(n, (b + 1) * block));
    }
  };
  std::vector<std::thread> workers;
  workers.reserve(t - 1);
  for (std::size_t k = 1; k < t; ++k) workers.emplace_back(run);
  run();
  for (auto& w : workers) w.join();
}

}  // namespace adpro::internal
