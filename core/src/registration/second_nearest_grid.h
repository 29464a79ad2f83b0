// internal: each query's second-smallest squared distance to a cloud's points, the query
// itself included when it is one of them: a cloud point's nearest other point (0 for a
// duplicate), what a kd-tree's two nearest give, for the cloud's scale (point_spacing.h).
// On a uniform grid of cubic cells: the 27 cells around a query first, further shells only
// while a nearer point could lie there. Squared distances are summed as nanoflann sums them
// (((dx dx + dy dy) + dz dz), one rounding each), so they are the kd-tree's bits.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"

namespace adpro::internal {

class SecondNearestGrid {
 public:
  // ok() is false when the grid cannot hold `cloud` (fewer than two points, a non-finite
  // point, or all points coinciding); the caller then asks a kd-tree.
  explicit SecondNearestGrid(const PointCloud& cloud);

  bool ok() const { return ok_; }
  float SecondNearest(const Eigen::Vector3f& query) const;

 private:
  int CellOf(float offset) const;

  bool ok_ = false;
  float cell_ = 0.f;
  float inverse_cell_ = 0.f;
  Eigen::Vector3f low_ = Eigen::Vector3f::Zero();
  Eigen::Vector3f high_ = Eigen::Vector3f::Zero();
  std::array<int, 3> cells_{};
  std::vector<std::uint32_t> start_;  // cell (x, y, z) at (x * cells_y + y) * cells_z + z
  std::vector<float> xs_, ys_, zs_;   // the points in cell order
};

}  // namespace adpro::internal
