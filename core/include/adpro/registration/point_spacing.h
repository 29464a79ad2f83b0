// Scale of a cloud, from which every registration radius is derived by default, so that a
// 15 cm object and a 3 m room both register without flags.
#pragma once

#include <cstdint>

#include "adpro/cloud/point_cloud.h"

namespace adpro {

struct CloudScale {
  double median_nn_distance_m = 0.0;  // median distance from a point to its nearest neighbour
  double diagonal_m = 0.0;            // bounding-box diagonal
  // The "voxel size" the FGR troubleshooting guide reasons in (voxel : normal radius :
  // FPFH radius = 1 : 2 : 5). For uniformly random points on a surface the expected
  // nearest-neighbour distance is half the grid spacing of the same density, hence 2x.
  double voxel_equivalent_m() const { return 2.0 * median_nn_distance_m; }
};

// Median nearest-neighbour distance over up to `sample_size` seeded random points (all
// points when the cloud is smaller). Needs >= 2 points; returns zeros otherwise.
CloudScale EstimateCloudScale(const PointCloud& cloud, std::size_t sample_size = 1024,
                              std::uint64_t seed = 1);

}  // namespace adpro
