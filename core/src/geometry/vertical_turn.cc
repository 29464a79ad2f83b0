#include "adpro/geometry/vertical_turn.h"

#include <Eigen/Geometry>

namespace adpro {

Eigen::Matrix4d TurnAboutVertical(const Eigen::Vector3d& through, double angle_rad) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
  turn.topLeftCorner<3, 3>() = r;
  turn.topRightCorner<3, 1>() = through - r * through;
  return turn;
}

}  // namespace adpro
