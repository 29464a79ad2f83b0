#include "adpro/cloud/point_cloud.h"

#include <Eigen/Eigenvalues>

namespace adpro {

PointCloud CloudFromXyz(const std::vector<float>& xyz) {
  PointCloud cloud;
  const std::size_t n = xyz.size() / 3;
  cloud.points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    cloud.points.emplace_back(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  }
  return cloud;
}

std::vector<float> XyzFromCloud(const PointCloud& cloud) {
  std::vector<float> xyz;
  xyz.reserve(3 * cloud.size());
  for (const auto& p : cloud.points) {
    xyz.push_back(p.x());
    xyz.push_back(p.y());
    xyz.push_back(p.z());
  }
  return xyz;
}

PointCloud TransformedCloud(const PointCloud& cloud, const Eigen::Matrix4d& t) {
  const Eigen::Matrix4f tf = t.cast<float>();
  PointCloud out;
  out.points.reserve(cloud.size());
  for (const auto& p : cloud.points) out.points.push_back((tf * p.homogeneous()).head<3>());
  return out;
}

double BoundingBoxDiagonal(const PointCloud& cloud) {
  if (cloud.empty()) return 0.0;
  Eigen::Vector3f lo = cloud.points.front();
  Eigen::Vector3f hi = lo;
  for (const auto& p : cloud.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return static_cast<double>((hi - lo).norm());
}

Eigen::Vector3d Centroid(const PointCloud& cloud) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& p : cloud.points) sum += p.cast<double>();
  return cloud.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(cloud.size()));
}

Eigen::Vector3d PrincipalVariances(const PointCloud& cloud) {
  if (cloud.empty()) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d mean = Centroid(cloud);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : cloud.points) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov.noalias() += d * d.transpose();
  }
  cov /= static_cast<double>(cloud.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov, Eigen::EigenvaluesOnly);
  return eig.eigenvalues().cwiseMax(0.0);
}

}  // namespace adpro
