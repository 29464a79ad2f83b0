// Seeded random subsampling (ADP's "4096 random points per cloud").
//
// Deterministic for a seed on every platform: it uses std::mt19937_64 (fully specified by
// the standard) and its own unbiased bounded draw instead of
// std::uniform_int_distribution, whose output is implementation-defined.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "adpro/cloud/point_cloud.h"

namespace adpro {

// `count` distinct indices from [0, n), in random order; all n (shuffled) when count >= n.
std::vector<std::size_t> RandomSubsampleIndices(std::size_t n, std::size_t count, std::uint64_t seed);

// At most `count` points of `cloud`, chosen uniformly without replacement.
PointCloud RandomSubsample(const PointCloud& cloud, std::size_t count, std::uint64_t seed);

}  // namespace adpro
