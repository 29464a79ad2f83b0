#include "adpro/cloud/subsample.h"

#include <numeric>
#include <random>
#include <utility>

#include "adpro/random.h"

namespace adpro {

std::vector<std::size_t> RandomSubsampleIndices(std::size_t n, std::size_t count, std::uint64_t seed) {
  std::vector<std::size_t> indices(n);
  std::iota(indices.begin(), indices.end(), std::size_t{0});
  if (count > n) count = n;
  std::mt19937_64 rng(seed);
  // Partial Fisher-Yates: the first `count` slots become a uniform sample.
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t j = i + static_cast<std::size_t>(UniformIndex(rng, n - i));
    std::swap(indices[i], indices[j]);
  }
  indices.resize(count);
  return indices;
}

PointCloud RandomSubsample(const PointCloud& cloud, std::size_t count, std::uint64_t seed) {
  if (count >= cloud.size()) return cloud;
  PointCloud out;
  out.points.reserve(count);
  for (std::size_t i : RandomSubsampleIndices(cloud.size(), count, seed)) {
    out.points.push_back(cloud.points[i]);
  }
  return out;
}

}  // namespace adpro
