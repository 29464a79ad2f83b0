// Rotation representations used on the wire and by the policy.
//
//  * Unit quaternion in (x, y, z, w) order: the wire format (idl/adpro.idl).
//  * 3x3 rotation matrix: what the math uses.
//  * 6-D rotation of 3D Diffuser Actor (ALGORITHMS.md §3): the first two COLUMNS of R,
//    flattened as [R00, R10, R20, R01, R11, R21]. Decoding is Gram-Schmidt:
//      x = normalize(a1), z = normalize(x cross a2), y = z cross x, R = [x y z].
//    Any 6-D vector whose halves are non-zero and not parallel decodes to a proper rotation,
//    which is why the network predicts this form rather than a quaternion.
//
// Types are unaligned on purpose: these structs cross the boundary between libraries built
// for different SIMD widths (the predictor is built for the host's SIMD, PCL code is not),
// and Eigen's aligned types would change layout between them (FASTDDS.md, "Eigen, PCL and SIMD").
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "adpro/status.h"

namespace adpro {

using Quaternion = Eigen::Quaternion<double, Eigen::DontAlign>;
using Rotation6d = Eigen::Matrix<double, 6, 1, Eigen::DontAlign>;

// Largest accepted deviation of a wire quaternion's norm from 1 before normalization.
inline constexpr double kQuaternionNormTolerance = 1e-3;

// Builds a unit quaternion from wire order (x, y, z, w). Fails with kInvalidArgument when a
// component is not finite or the norm differs from 1 by more than `norm_tolerance`
// (the message names `field`). Within tolerance the result is normalized.
StatusOr<Quaternion> QuaternionFromXyzw(const std::array<double, 4>& xyzw,
                                        const char* field = "quaternion",
                                        double norm_tolerance = kQuaternionNormTolerance);

// Wire order (x, y, z, w), with w >= 0 (q and -q are the same rotation; this picks one).
std::array<double, 4> QuaternionToXyzw(const Quaternion& q);

Eigen::Matrix3d RotationFromQuaternion(const Quaternion& q);
Quaternion QuaternionFromRotation(const Eigen::Matrix3d& rotation);

Rotation6d Rotation6dFromRotation(const Eigen::Matrix3d& rotation);

// Gram-Schmidt decoding. Fails with kInvalidArgument when a half is (near) zero or the
// halves are (near) parallel, i.e. when no unique rotation is defined.
StatusOr<Eigen::Matrix3d> RotationFromRotation6d(const Rotation6d& rotation_6d);

// Geodesic distance on SO(3): the angle of a^T b, in radians, in [0, pi].
double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// True when R is orthonormal with det +1 within `tolerance` (max abs entry of R^T R - I).
bool IsRotationMatrix(const Eigen::Matrix3d& rotation, double tolerance = 1e-9);

}  // namespace adpro
