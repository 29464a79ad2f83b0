#include "adpro/registration/point_spacing.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "adpro/cloud/kdtree.h"
#include "adpro/cloud/subsample.h"
#include "second_nearest_grid.h"

namespace adpro {
namespace {

// The same distances from a kd-tree: for clouds the grid cannot hold.
std::vector<double> KdTreeDistances(const PointCloud& cloud, const std::vector<std::size_t>& sample) {
  const PointKdTree tree(cloud);
  std::vector<double> distances;
  std::vector<Neighbor> nn;
  for (std::size_t i : sample) {
    // k = 2: the first neighbour is the point itself.
    tree.Nearest(cloud.points[i], 2, &nn);
    if (nn.size() == 2) distances.push_back(std::sqrt(static_cast<double>(nn[1].squared_distance)));
  }
  return distances;
}

}  // namespace

CloudScale EstimateCloudScale(const PointCloud& cloud, std::size_t sample_size, std::uint64_t seed) {
  CloudScale scale;
  scale.diagonal_m = BoundingBoxDiagonal(cloud);
  if (cloud.size() < 2) return scale;
  // The median does not depend on the order of the sample: a cloud no larger than the
  // sample is read whole, unshuffled.
  std::vector<std::size_t> sample;
  if (cloud.size() <= sample_size) {
    sample.resize(cloud.size());
    std::iota(sample.begin(), sample.end(), std::size_t{0});
  } else {
    sample = RandomSubsampleIndices(cloud.size(), sample_size, seed);
  }
  std::vector<double> distances;
  const internal::SecondNearestGrid grid(cloud);
  if (grid.ok()) {
    distances.reserve(sample.size());
    for (std::size_t i : sample) distances.push_back(std::sqrt(static_cast<double>(grid.SecondNearest(cloud.points[i]))));
  } else {
    distances = KdTreeDistances(cloud, sample);
  }
  if (distances.empty()) return scale;
  auto mid = distances.begin() + static_cast<std::ptrdiff_t>(distances.size() / 2);
  std::nth_element(distances.begin(), mid, distances.end());
  scale.median_nn_distance_m = *mid;
  return scale;
}

}  // namespace adpro
