// Position normalization of the policy's action space (3D Diffuser Actor, ALGORITHMS.md §3):
//   p_norm = 2 (p - min) / (max - min) - 1    (per axis, into [-1, 1])
// The bounds are the model's workspace (its config.json); positions outside are clamped so
// that the diffusion, trained on [-1, 1], never sees them.
#pragma once

#include <array>

#include <Eigen/Core>

#include "adpro/geometry/pose.h"
#include "adpro/status.h"

namespace adpro {

struct WorkspaceBounds {
  Vector3 min_m = Vector3::Constant(-1.0);  // meters, world frame
  Vector3 max_m = Vector3::Constant(1.0);

  // kInvalidArgument unless every component is finite and max > min on every axis.
  Status Validate() const;
};

// p -> [-1, 1]^3, clamped. Bounds must be valid.
Eigen::Vector3d NormalizePosition(const WorkspaceBounds& bounds, const Eigen::Vector3d& position_m);
// [-1, 1]^3 -> p, with the input clamped to [-1, 1] first.
Eigen::Vector3d DenormalizePosition(const WorkspaceBounds& bounds, const Eigen::Vector3d& normalized);
// d p_norm / d p per axis: 2 / (max - min). Chains gradients through the normalization.
Eigen::Vector3d NormalizationScale(const WorkspaceBounds& bounds);

// The policy's 9-D action (3D Diffuser Actor): normalized position (3) followed by the 6-D
// rotation (6).
inline constexpr int kActionDim = 9;
std::array<float, kActionDim> ActionFromPose(const WorkspaceBounds& bounds, const Pose& pose);
// Fails (kInvalidArgument) when the 6-D part does not define a rotation.
StatusOr<Pose> PoseFromAction(const WorkspaceBounds& bounds, const float* action);

}  // namespace adpro
