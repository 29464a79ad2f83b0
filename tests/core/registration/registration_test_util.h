// Shapes and transforms shared by the registration tests.
#pragma once

#include <cmath>
#include <random>
#include <string>

#include <Eigen/Geometry>

#include "adpro/cloud/pcd_io.h"
#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/rotation.h"
#include "adpro/random.h"

namespace adpro::test {

// An asymmetric shape: a bumpy sheet with a tilted box-like ridge and a spike, ~20 cm wide,
// sampled at n seeded random points. No rotation maps it onto itself.
inline PointCloud AsymmetricShape(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  PointCloud c;
  while (c.size() < n) {
    const double u = UniformUnit(rng) * 0.2 - 0.1;
    const double v = UniformUnit(rng) * 0.14 - 0.07;
    double z = 0.015 * std::sin(40.0 * u) * std::cos(25.0 * v) + 0.25 * u * u;
    if (u > 0.02 && u < 0.06 && v > -0.05 && v < 0.01) z += 0.03;  // ridge
    z += 0.04 * std::exp(-((u + 0.05) * (u + 0.05) + (v - 0.04) * (v - 0.04)) / 2e-4);  // spike
    c.points.emplace_back(static_cast<float>(u), static_cast<float>(v), static_cast<float>(z));
  }
  return c;
}

inline Eigen::Matrix4d MakeTransform(double angle_rad, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  m.topRightCorner<3, 1>() = t;
  return m;
}

inline PointCloud Transformed(const PointCloud& c, const Eigen::Matrix4d& m) {
  PointCloud out;
  for (const auto& p : c.points) {
    out.points.push_back((m.topLeftCorner<3, 3>() * p.cast<double>() + m.topRightCorner<3, 1>()).cast<float>());
  }
  return out;
}

inline PointCloud WithNoise(const PointCloud& c, double sigma, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  PointCloud out = c;
  for (auto& p : out.points) {
    p += (sigma * Eigen::Vector3d(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng))).cast<float>();
  }
  return out;
}

inline double RotationErrorDeg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return RotationAngleBetween(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()) * 180.0 / M_PI;
}

inline double TranslationError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
}

inline PointCloud LoadTestCloud(const std::string& name) {
  auto r = ReadPcd(std::string(ADPRO_TEST_DATA_DIR) + "/" + name);
  return r.ok() ? r->cloud : PointCloud{};
}

}  // namespace adpro::test
