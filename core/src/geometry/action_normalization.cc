#include "adpro/geometry/action_normalization.h"

#include <string>

namespace adpro {

Status WorkspaceBounds::Validate() const {
  if (!min_m.allFinite() || !max_m.allFinite()) {
    return InvalidArgument("workspace bounds: component is not finite");
  }
  static const char* const kAxis[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    if (!(max_m[i] > min_m[i])) {
      return InvalidArgument(std::string("workspace bounds: max_m.") + kAxis[i] + " (" +
                             std::to_string(max_m[i]) + ") must be greater than min_m." +
                             kAxis[i] + " (" + std::to_string(min_m[i]) + ")");
    }
  }
  return Status::Ok();
}

Eigen::Vector3d NormalizePosition(const WorkspaceBounds& bounds, const Eigen::Vector3d& position_m) {
  const Eigen::Vector3d lo = bounds.min_m;
  const Eigen::Vector3d hi = bounds.max_m;
  const Eigen::Vector3d n = 2.0 * (position_m - lo).cwiseQuotient(hi - lo) - Eigen::Vector3d::Ones();
  return n.cwiseMax(-1.0).cwiseMin(1.0);
}

Eigen::Vector3d DenormalizePosition(const WorkspaceBounds& bounds, const Eigen::Vector3d& normalized) {
  const Eigen::Vector3d lo = bounds.min_m;
  const Eigen::Vector3d hi = bounds.max_m;
  const Eigen::Vector3d n = normalized.cwiseMax(-1.0).cwiseMin(1.0);
  return lo + 0.5 * (n + Eigen::Vector3d::Ones()).cwiseProduct(hi - lo);
}

Eigen::Vector3d NormalizationScale(const WorkspaceBounds& bounds) {
  return (2.0 * Eigen::Vector3d::Ones()).cwiseQuotient(Eigen::Vector3d(bounds.max_m) -
                                                       Eigen::Vector3d(bounds.min_m));
}

std::array<float, kActionDim> ActionFromPose(const WorkspaceBounds& bounds, const Pose& pose) {
  std::array<float, kActionDim> action{};
  const Eigen::Vector3d p = NormalizePosition(bounds, pose.position);
  const Rotation6d r = Rotation6dFromRotation(pose.Rotation());
  for (int k = 0; k < 3; ++k) action[static_cast<std::size_t>(k)] = static_cast<float>(p[k]);
  for (int k = 0; k < 6; ++k) action[static_cast<std::size_t>(3 + k)] = static_cast<float>(r[k]);
  return action;
}

StatusOr<Pose> PoseFromAction(const WorkspaceBounds& bounds, const float* action) {
  Rotation6d r6;
  for (int k = 0; k < 6; ++k) r6[k] = action[3 + k];
  auto rotation = RotationFromRotation6d(r6);
  if (!rotation.ok()) return rotation.status();
  const Eigen::Vector3d p(action[0], action[1], action[2]);
  return Pose::FromRotationTranslation(*rotation, DenormalizePosition(bounds, p));
}

}  // namespace adpro
