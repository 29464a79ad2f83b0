// Voxel-grid downsampling (PCL's VoxelGrid): one point per occupied voxel, at the centroid
// of the points inside it.
#pragma once

#include "adpro/cloud/point_cloud.h"
#include "adpro/status.h"

namespace adpro {

// kInvalidArgument unless voxel_size_m > 0 and the grid stays within PCL's index range
// (about 2^31 voxels over the bounding box).
StatusOr<PointCloud> VoxelDownsample(const PointCloud& cloud, double voxel_size_m);

}  // namespace adpro
