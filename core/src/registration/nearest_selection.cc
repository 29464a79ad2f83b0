#include "nearest_selection.h"

#include <cstdint>
#include <cstring>

#include "simd_clones.h"

namespace adpro::internal {
namespace {

// The number of bits[i] <= x; only compares, so every clone counts alike.
ADPRO_EXACT_SCAN_CLONES __attribute__((optimize("O3")))
std::size_t CountAtMost(const std::uint32_t* __restrict bits, std::size_t n, std::uint32_t x) {
  std::uint32_t count = 0;
  for (std::size_t i = 0; i < n; ++i) count += bits[i] <= x ? 1u : 0u;
  return count;
}

}  // namespace

void KeepNearest(std::vector<Neighbor>* list, std::size_t k) {
  const std::size_t n = list->size();
  if (n <= k) return;
  if (k == 0) {
    list->clear();
    return;
  }
  thread_local std::vector<std::uint32_t> bits;
  if (bits.size() < n) bits.resize(n);
  std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::memcpy(&bits[i], &(*list)[i].squared_distance, sizeof(std::uint32_t));
    lo = bits[i] < lo ? bits[i] : lo;
    hi = bits[i] > hi ? bits[i] : hi;
  }
  // The least x with at least k entries <= x is the k-th smallest distance.
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (CountAtMost(bits.data(), n, mid) >= k) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  const std::uint32_t kth = lo;
  const std::size_t below = kth == 0 ? 0 : CountAtMost(bits.data(), n, kth - 1);
  std::size_t ties = k - below;
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const bool keep = bits[i] < kth || (bits[i] == kth && ties > 0);
    if (bits[i] == kth && keep) --ties;
    (*list)[kept] = (*list)[i];
    kept += keep ? 1 : 0;
  }
  list->resize(k);
}

}  // namespace adpro::internal
