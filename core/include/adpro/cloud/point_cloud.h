// The point cloud type every part of adpro shares: xyz points in meters, in the frame the
// producer names (the wire sends world frame). No PCL in this header: the predictor
// library is compiled for the host's SIMD and must not see PCL's headers (FASTDDS.md).
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace adpro {

struct PointCloud {
  // Eigen::Vector3f is 12 bytes and not alignment-sensitive, so std::vector is safe and the
  // layout is identical in every translation unit whatever its SIMD flags.
  std::vector<Eigen::Vector3f> points;

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
};

// Flat x y z triples (the wire format) -> cloud. The caller validates first
// (ValidateXyz); a trailing partial triple is ignored.
PointCloud CloudFromXyz(const std::vector<float>& xyz);
std::vector<float> XyzFromCloud(const PointCloud& cloud);

// Every point mapped by the rigid transform `t` (4 x 4, homogeneous).
PointCloud TransformedCloud(const PointCloud& cloud, const Eigen::Matrix4d& t);

// Axis-aligned bounding box diagonal, in the cloud's units; 0 for an empty cloud.
double BoundingBoxDiagonal(const PointCloud& cloud);
Eigen::Vector3d Centroid(const PointCloud& cloud);
// Eigenvalues of the points' covariance (m^2), ascending: how far the cloud spreads along
// its three principal axes. Zeros for an empty cloud.
Eigen::Vector3d PrincipalVariances(const PointCloud& cloud);

}  // namespace adpro
