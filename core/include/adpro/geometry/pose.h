// A rigid transform in SE(3). Name poses after the frames they map between:
// `scene_T_gripper` maps points in gripper coordinates into scene coordinates, so
// scene_T_gripper * gripper_T_object = scene_T_object.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "adpro/geometry/rotation.h"
#include "adpro/status.h"

namespace adpro {

using Vector3 = Eigen::Matrix<double, 3, 1, Eigen::DontAlign>;

struct Pose {
  Vector3 position = Vector3::Zero();          // meters
  Quaternion orientation = Quaternion::Identity();  // unit quaternion

  static Pose Identity() { return Pose{}; }
  // From a homogeneous 4x4 matrix whose top-left block is a rotation (re-orthonormalized).
  static Pose FromMatrix(const Eigen::Matrix4d& matrix);
  static Pose FromRotationTranslation(const Eigen::Matrix3d& rotation,
                                      const Eigen::Vector3d& translation);

  Eigen::Matrix3d Rotation() const;
  Eigen::Matrix4d Matrix() const;
  Pose Inverse() const;
  Eigen::Vector3d Apply(const Eigen::Vector3d& point) const;

  // Composition: (a * b).Apply(p) == a.Apply(b.Apply(p)).
  Pose operator*(const Pose& other) const;
};

// From the wire's position (x, y, z) and quaternion (x, y, z, w); validates both
// (finite, quaternion norm within kQuaternionNormTolerance of 1). `field` names the
// pose in error messages.
StatusOr<Pose> PoseFromWire(const std::array<double, 3>& position,
                            const std::array<double, 4>& orientation_xyzw, const char* field);

// Translation distance in meters and rotation angle in radians between two poses.
struct PoseError {
  double translation_m = 0.0;
  double rotation_rad = 0.0;
};
PoseError PoseDistance(const Pose& a, const Pose& b);

}  // namespace adpro
