// internal: split [0, n) into contiguous chunks, one per thread. Used by the per-point
// passes of feature computation; each pass writes only its own points' slots, so no locks.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

#include "adpro/usable_cpus.h"

namespace adpro::internal {

// requested, or for 0 the CPUs this process may run on.
inline int ResolveThreadCount(int requested) { return requested > 0 ? requested : UsableCpuCount(); }

// Calls body(begin, end) on `threads` threads (the calling thread takes the first chunk),
// each given at least min_per_thread items (per-point passes: 64; a few expensive items,
// such as refinements: 1).
template <typename Body>
void ParallelFor(std::size_t n, int threads, const Body& body, std::size_t min_per_thread = 64) {
  const std::size_t t = std::max<std::size_t>(
      1, std::min<std::size_t>(static_cast<std::size_t>(threads), (n + min_per_thread - 1) / std::max<std::size_t>(1, min_per_thread)));
  if (t == 1) {
    body(std::size_t{0}, n);
    return;
  }
  const std::size_t chunk = (n + t - 1) / t;
  std::vector<std::thread> workers;
  workers.reserve(t - 1);
  for (std::size_t k = 1; k < t; ++k) {
    const std::size_t begin = std::min(n, k * chunk);
    const std::size_t end = std::min(n, begin + chunk);
    workers.emplace_back([&body, begin, end] { body(begin, end); });
  }
  body(std::size_t{0}, std::min(n, chunk));
  for (auto& w : workers) w.join();
}

}  // namespace adpro::internal
