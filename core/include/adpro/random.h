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
