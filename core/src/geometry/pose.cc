#include "adpro/geometry/pose.h"

#include <cmath>
#include <string>

namespace adpro {

Pose Pose::FromMatrix(const Eigen::Matrix4d& matrix) {
  return FromRotationTranslation(matrix.topLeftCorner<3, 3>(), matrix.topRightCorner<3, 1>());
}

Pose Pose::FromRotationTranslation(const Eigen::Matrix3d& rotation,
                                   const Eigen::Vector3d& translation) {
  Pose pose;
  pose.position = translation;
  pose.orientation = QuaternionFromRotation(rotation);
  return pose;
}

Eigen::Matrix3d Pose::Rotation() const { return RotationFromQuaternion(orientation); }

Eigen::Matrix4d Pose::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Rotation();
  m.topRightCorner<3, 1>() = position;
  return m;
}

Pose Pose::Inverse() const {
  Pose inv;
  inv.orientation = orientation.conjugate();
  inv.position = -(inv.orientation * Eigen::Vector3d(position));
  return inv;
}

Eigen::Vector3d Pose::Apply(const Eigen::Vector3d& point) const {
  return orientation * point + Eigen::Vector3d(position);
}

Pose Pose::operator*(const Pose& other) const {
  Pose out;
  out.orientation = (orientation * other.orientation).normalized();
  out.position = orientation * Eigen::Vector3d(other.position) + Eigen::Vector3d(position);
  return out;
}

StatusOr<Pose> PoseFromWire(const std::array<double, 3>& position,
                            const std::array<double, 4>& orientation_xyzw, const char* field) {
  for (double v : position) {
    if (!std::isfinite(v)) {
      return InvalidArgument(std::string(field) + ".position: component is not finite");
    }
  }
  const std::string quaternion_field = std::string(field) + ".orientation_xyzw";
  auto q = QuaternionFromXyzw(orientation_xyzw, quaternion_field.c_str());
  if (!q.ok()) return q.status();
  Pose pose;
  pose.position = Vector3(position[0], position[1], position[2]);
  pose.orientation = *q;
  return pose;
}

PoseError PoseDistance(const Pose& a, const Pose& b) {
  PoseError e;
  e.translation_m = (Eigen::Vector3d(a.position) - Eigen::Vector3d(b.position)).norm();
  e.rotation_rad = RotationAngleBetween(a.Rotation(), b.Rotation());
  return e;
}

}  // namespace adpro
