// internal: the sums behind a point's local surface fits (features.cc): the offsets of its
// neighbours within a radius, their first and second moments (the PCA plane), and the
// normal equations of the quadric height field over that plane (the smoothing).
//
// Each sum runs in kSurfaceLanes interleaved partial sums (neighbour j in lane
// j % kSurfaceLanes, a vector lane per partial sum), and the lanes are added in lane order
// at the end. No operation fuses (the file is built without contraction), so the AVX2 and
// baseline clones and the scalar tail give the same bits.
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/kdtree.h"
#include "adpro/cloud/point_cloud.h"

namespace adpro::internal {

inline constexpr int kSurfaceLanes = 4;

// Offsets q_j - p_i (computed in float, as the points are, then widened) of the neighbours
// within sqrt(radius2), one array per coordinate.
// The arrays only grow (a thread keeps one between points); count is how many are set.
struct LocalOffsets {
  std::vector<double> x, y, z;
  int n = 0;
  int count() const { return n; }
};

void GatherLocalOffsets(const PointCloud& cloud, std::size_t i, const Neighbor* first, const Neighbor* last,
                        float radius2, LocalOffsets* out);

// Sum of the offsets and of their outer products.
struct OffsetMoments {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
};
OffsetMoments SumOffsetMoments(const LocalOffsets& offsets);

// The least-squares normal equations of x = c . (1, y, z, y^2, y z, z^2), where (x, y, z) are
// the offsets less `mean` in the frame whose columns are the normal and the two tangents
// (x: the height along the normal): normal_matrix = sum b b^T (full, symmetric) and
// moment = sum b x over the offsets, b = (1, y, z, y^2, y z, z^2).
struct QuadricNormalEquations {
  Eigen::Matrix<double, 6, 6> normal_matrix;
  Eigen::Matrix<double, 6, 1> moment;
};
QuadricNormalEquations SumQuadricNormalEquations(const LocalOffsets& offsets, const Eigen::Matrix3d& frame,
                                                 const Eigen::Vector3d& mean);

}  // namespace adpro::internal
