// internal: split [0, n) into blocks that threads take in turn. Used by the per-point
// passes of feature computation and refinement and by the encode's point MLP; each pass
// writes only its own items' slots, so no locks.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>

#include "adpro/usable_cpus.h"
#include "worker_pool.h"

namespace adpro::internal {

// requested, or for 0 the CPUs this process may run on.
inline int ResolveThreadCount(int requested) { return requested > 0 ? requested : UsableCpuCount(); }

// Calls body(begin, end) on blocks of `block` items (the last may be shorter) from up to
// `threads` threads: the calling thread and the process's kept helpers (worker_pool.h);
// each thread takes the next block as it finishes one. Blocks, not one contiguous chunk
// per thread, because the cost of a point varies within a cloud (an object's point has
// ~100 neighbours, a point of the sparse table a few) and a fixed half can hold more of
// the expensive ones. Which thread runs a block changes no result: every pass writes only
// its own items' slots. Per-point passes use blocks of 64; a few expensive items
// (refinements, hypotheses) 1-4. A helper busy elsewhere is not waited for: the caller
// then takes its blocks.
template <typename Body>
void ParallelFor(std::size_t n, int threads, const Body& body, std::size_t block = 64) {
  block = std::max<std::size_t>(1, block);
  const std::size_t blocks = (n + block - 1) / block;
  const std::size_t t = std::max<std::size_t>(1, std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), blocks));
  if (t == 1) {
    if (n > 0) body(std::size_t{0}, n);
    return;
  }
  struct Shared {
    const Body& body;
    std::size_t n, block, blocks;
    std::atomic<std::size_t> next{0};
  } shared{body, n, block, blocks};
  RunOnHelpers(t - 1, [](void* context) {
    Shared& s = *static_cast<Shared*>(context);
    for (std::size_t b = s.next.fetch_add(1, std::memory_order_relaxed); b < s.blocks;
         b = s.next.fetch_add(1, std::memory_order_relaxed)) {
      s.body(b * s.block, std::min(s.n, (b + 1) * s.block));
    }
  }, &shared);
}

// first() and second(), side by side when a kept helper is idle, else one after the other
// on this thread. Each must write only what the other does not read, and neither may throw
// (as ParallelFor's body: worker_pool.h).
template <typename First, typename Second>
void RunSideBySide(const First& first, const Second& second) {
  ParallelFor(2, 2, [&](std::size_t begin, std::size_t end) {
    for (std::size_t which = begin; which < end; ++which) {
      if (which == 0) first();
      else second();
    }
  }, /*block=*/1);
}

}  // namespace adpro::internal
