#include "adpro/geometry/rotation.h"

#include <cmath>
#include <string>

namespace adpro {
namespace {

// Below this a 6-D half (or the cross product of the halves) is treated as zero: the
// decoded frame would be dominated by rounding.
constexpr double kDegenerateNorm = 1e-9;

}  // namespace

StatusOr<Quaternion> QuaternionFromXyzw(const std::array<double, 4>& xyzw, const char* field,
                                        double norm_tolerance) {
  for (double v : xyzw) {
    if (!std::isfinite(v)) {
      return InvalidArgument(std::string(field) + ": component is not finite");
    }
  }
  const double norm =
      std::sqrt(xyzw[0] * xyzw[0] + xyzw[1] * xyzw[1] + xyzw[2] * xyzw[2] + xyzw[3] * xyzw[3]);
  if (std::abs(norm - 1.0) > norm_tolerance) {
    return InvalidArgument(std::string(field) + ": norm " + std::to_string(norm) +
                           " differs from 1 by more than " + std::to_string(norm_tolerance));
  }
  // Eigen's constructor takes (w, x, y, z).
  Quaternion q(xyzw[3] / norm, xyzw[0] / norm, xyzw[1] / norm, xyzw[2] / norm);
  return q;
}

std::array<double, 4> QuaternionToXyzw(const Quaternion& q) {
  const double sign = q.w() < 0.0 ? -1.0 : 1.0;
  return {sign * q.x(), sign * q.y(), sign * q.z(), sign * q.w()};
}

Eigen::Matrix3d RotationFromQuaternion(const Quaternion& q) { return q.normalized().toRotationMatrix(); }

Quaternion QuaternionFromRotation(const Eigen::Matrix3d& rotation) {
  Quaternion q(rotation);
  q.normalize();
  return q;
}

Rotation6d Rotation6dFromRotation(const Eigen::Matrix3d& rotation) {
  Rotation6d out;
  out << rotation(0, 0), rotation(1, 0), rotation(2, 0), rotation(0, 1), rotation(1, 1),
      rotation(2, 1);
  return out;
}

StatusOr<Eigen::Matrix3d> RotationFromRotation6d(const Rotation6d& rotation_6d) {
  if (!rotation_6d.allFinite()) {
    return InvalidArgument("rotation_6d: component is not finite");
  }
  const Eigen::Vector3d a1 = rotation_6d.head<3>();
  const Eigen::Vector3d a2 = rotation_6d.tail<3>();
  const double n1 = a1.norm();
  if (n1 < kDegenerateNorm) {
    return InvalidArgument("rotation_6d: first column has norm " + std::to_string(n1) +
                           " (< 1e-9); no rotation is defined");
  }
  const Eigen::Vector3d x = a1 / n1;
  const Eigen::Vector3d z_raw = x.cross(a2);
  const double nz = z_raw.norm();
  if (nz < kDegenerateNorm) {
    return InvalidArgument(
        "rotation_6d: columns are zero or parallel (|x cross a2| < 1e-9); no rotation is defined");
  }
  const Eigen::Vector3d z = z_raw / nz;
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d rotation;
  rotation.col(0) = x;
  rotation.col(1) = y;
  rotation.col(2) = z;
  return rotation;
}

double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  // atan2 of (sin, cos) stays accurate near 0 and pi, where acos of the trace does not.
  const Eigen::Matrix3d r = a.transpose() * b;
  const double cos_angle = 0.5 * (r.trace() - 1.0);
  const Eigen::Vector3d axis_sin(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  const double sin_angle = 0.5 * axis_sin.norm();
  return std::atan2(sin_angle, cos_angle);
}

bool IsRotationMatrix(const Eigen::Matrix3d& rotation, double tolerance) {
  if (!rotation.allFinite()) return false;
  const double orthogonality =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return orthogonality <= tolerance && std::abs(rotation.determinant() - 1.0) <= tolerance;
}

}  // namespace adpro
