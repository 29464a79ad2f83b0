#include "adpro/cloud/voxel_grid.h"

#include <cmath>
#include <string>

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

namespace adpro {

StatusOr<PointCloud> VoxelDownsample(const PointCloud& cloud, double voxel_size_m) {
  if (!(voxel_size_m > 0.0) || !std::isfinite(voxel_size_m)) {
    return InvalidArgument("voxel_size_m must be > 0, got " + std::to_string(voxel_size_m));
  }
  if (cloud.empty()) return cloud;
  Eigen::Vector3f lo = cloud.points.front(), hi = lo;
  for (const auto& p : cloud.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // PCL silently skips filtering (with only a warning) when the grid overflows its
  // 32-bit voxel index: refuse instead.
  const Eigen::Array3d cells = ((hi - lo).cast<double>().array() / voxel_size_m).floor() + 1.0;
  if (cells.prod() > 2147483647.0) {
    return InvalidArgument("voxel_size_m " + std::to_string(voxel_size_m) +
                           " is too small for the cloud's extent (more than 2^31 voxels)");
  }
  auto input = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  input->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    (*input)[i] = pcl::PointXYZ(cloud.points[i].x(), cloud.points[i].y(), cloud.points[i].z());
  }
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(input);
  const float leaf = static_cast<float>(voxel_size_m);
  grid.setLeafSize(leaf, leaf, leaf);
  pcl::PointCloud<pcl::PointXYZ> filtered;
  grid.filter(filtered);
  PointCloud out;
  out.points.reserve(filtered.size());
  for (const auto& p : filtered) out.points.emplace_back(p.x, p.y, p.z);
  return out;
}

}  // namespace adpro
