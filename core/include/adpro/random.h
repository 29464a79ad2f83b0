// Portable random draws. The standard's distributions (uniform_int_distribution,
// normal_distribution) are implementation-defined, so the same seed gives different
// numbers on different standard libraries; these are specified here and reproducible.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace adpro {

// Uniform integer in [0, bound), bound >= 1, without modulo bias (rejection sampling).
inline std::uint64_t UniformIndex(std::mt19937_64& rng, std::uint64_t bound) {
  const std::uint64_t limit = UINT64_MAX - UINT64_MAX % bound;
  std::uint64_t x;
  do {
    x = rng();
  } while (x >= limit);
  return x % bound;
}

// Draws what UniformIndex(rng, bound) draws, number for number, with the bound's divisions
// done once: the rejection limit up front, and x % bound as x - q bound with q from a
// multiply by floor((2^64 - 1) / bound), which is floor(x / bound) or one less (one
// correction). A hot loop of draws (the tuple test's three per trial) spent most of its time
// in the two 64-bit divisions per draw.
class UniformIndexSampler {
  // GCC and clang on 64-bit targets; __extension__ keeps -Wpedantic quiet about it.
  __extension__ typedef unsigned __int128 Uint128;

 public:
  explicit UniformIndexSampler(std::uint64_t bound)
      : bound_(bound), limit_(UINT64_MAX - UINT64_MAX % bound), inverse_(UINT64_MAX / bound) {}
  std::uint64_t operator()(std::mt19937_64& rng) const {
    std::uint64_t x;
    do {
      x = rng();
    } while (x >= limit_);
    const auto q = static_cast<std::uint64_t>((static_cast<Uint128>(x) * inverse_) >> 64);
    std::uint64_t r = x - q * bound_;
    if (r >= bound_) r -= bound_;
    return r;
  }

 private:
  std::uint64_t bound_, limit_, inverse_;
};

// Uniform double in [0, 1) with 53 random bits.
inline double UniformUnit(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

// Standard normal by Box-Muller (one draw per call; the partner value is discarded to keep
// the generator free of hidden state).
inline double StandardNormal(std::mt19937_64& rng) {
  double u1;
  do {
    u1 = UniformUnit(rng);
  } while (u1 <= 0.0);
  const double u2 = UniformUnit(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace adpro
