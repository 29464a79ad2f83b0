#include "adpro/registration/point_spacing.h"

#include <algorithm>
#include <vector>

#include "adpro/cloud/subsample.h"
#include "adpro/cloud/kdtree.h"

namespace adpro {

CloudScale EstimateCloudScale(const PointCloud& cloud, std::size_t sample_size, std::uint64_t seed) {
  CloudScale scale;
  scale.diagonal_m = BoundingBoxDiagonal(cloud);
  if (cloud.size() < 2) return scale;
  const PointKdTree tree(cloud);
  std::vector<double> distances;
  std::vector<Neighbor> nn;
  for (std::size_t i : RandomSubsampleIndices(cloud.size(), sample_size, seed)) {
    // k = 2: the first neighbour is the point itself.
    tree.Nearest(cloud.points[i], 2, &nn);
    if (nn.size() == 2) distances.push_back(std::sqrt(static_cast<double>(nn[1].squared_distance)));
  }
  if (distances.empty()) return scale;
  auto mid = distances.begin() + static_cast<std::ptrdiff_t>(distances.size() / 2);
  std::nth_element(distances.begin(), mid, distances.end());
  scale.median_nn_distance_m = *mid;
  return scale;
}

}  // namespace adpro
