#include "cloud/nearest_cut.h"

#include <cstdint>
#include <cstring>

#include "simd_clones.h"

namespace adpro::internal {
namespace {

// A float's bits, read in place: non-negative floats order as their bit patterns.
typedef std::uint32_t __attribute__((may_alias)) FloatBits;

// The number of bits[i] <= x; only compares, so every clone counts alike (the file is
// built with -O3 so that the loop vectorizes).
ADPRO_EXACT_SCAN_CLONES
std::size_t CountAtMost(const FloatBits* __restrict bits, std::size_t n, std::uint32_t x) {
  std::uint32_t count = 0;
  for (std::size_t i = 0; i < n; ++i) count += bits[i] <= x ? 1u : 0u;
  return count;
}

}  // namespace

NearestCut FindNearestCut(const float* squared_distances, std::size_t n, std::size_t k) {
  const auto* bits = reinterpret_cast<const FloatBits*>(squared_distances);
  std::uint32_t lo = 0xFFFFFFFFu, hi = 0;
  for (std::size_t i = 0; i < n; ++i) {
    lo = bits[i] < lo ? bits[i] : lo;
    hi = bits[i] > hi ? bits[i] : hi;
  }
  // The least x with at least k entries <= x is the k-th smallest distance.
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (CountAtMost(bits, n, mid) >= k) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  NearestCut cut;
  std::memcpy(&cut.kth, &lo, sizeof lo);
  cut.ties = k - (lo == 0 ? 0 : CountAtMost(bits, n, lo - 1));
  return cut;
}

}  // namespace adpro::internal
