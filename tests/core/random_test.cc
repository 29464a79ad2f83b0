#include "adpro/random.h"

#include <cstdint>

#include <gtest/gtest.h>

namespace adpro {
namespace {

// The sampler replaces UniformIndex in hot loops: it must draw the same numbers from the
// same engine state, for every kind of bound (1, powers of two, odd, 32-bit edges, above
// 2^63 where most draws are rejected).
TEST(RandomTest, UniformIndexSamplerDrawsWhatUniformIndexDraws) {
  const std::uint64_t bounds[] = {1u, 2u, 3u, 7u, 1024u, 1156u, 4095u, 65536u, 0xFFFFFFFFull, 0x100000005ull,
                                  (1ull << 63) + 1, 0xFFFFFFFFFFFFFFC5ull, UINT64_MAX};
  for (std::uint64_t bound : bounds) {
    std::mt19937_64 a(bound), b(bound);
    const UniformIndexSampler sampler(bound);
    for (int i = 0; i < 20000; ++i) {
      const std::uint64_t expected = UniformIndex(a, bound);
      ASSERT_EQ(sampler(b), expected) << "bound " << bound << ", draw " << i;
    }
  }
}

}  // namespace
}  // namespace adpro
