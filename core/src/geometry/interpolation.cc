#include "adpro/geometry/interpolation.h"

#include <algorithm>

namespace adpro {

Pose InterpolatePose(const Pose& from, const Pose& to, double s) {
  s = std::clamp(s, 0.0, 1.0);
  Pose out;
  // Eigen's slerp takes the shorter arc (it flips the sign of `to` when the dot is < 0).
  out.orientation = from.orientation.slerp(s, to.orientation).normalized();
  out.position = (1.0 - s) * Eigen::Vector3d(from.position) + s * Eigen::Vector3d(to.position);
  return out;
}

}  // namespace adpro
