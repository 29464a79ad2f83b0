#include "adpro/geometry/vertical_turn.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace adpro {
namespace {

TEST(VerticalTurnTest, TurnsAboutTheVerticalThroughThePointAndKeepsIt) {
  const Eigen::Vector3d through(0.5, -0.1, 0.3);
  const Eigen::Matrix4d quarter = TurnAboutVertical(through, M_PI / 2);
  // The point itself stays, any point on its vertical too.
  EXPECT_TRUE((quarter * through.homogeneous()).head<3>().isApprox(through, 1e-12));
  const Eigen::Vector3d above(0.5, -0.1, 0.9);
  EXPECT_TRUE((quarter * above.homogeneous()).head<3>().isApprox(above, 1e-12));
  // A point 1 m along +x of it goes 1 m along +y (counter-clockwise seen from above), height kept.
  const Eigen::Vector3d east = through + Eigen::Vector3d(1.0, 0.0, 0.2);
  const Eigen::Vector3d moved = (quarter * east.homogeneous()).head<3>();
  EXPECT_TRUE(moved.isApprox(through + Eigen::Vector3d(0.0, 1.0, 0.2), 1e-12)) << moved.transpose();
  // A full turn is the identity; two half turns are too.
  EXPECT_TRUE(TurnAboutVertical(through, 2 * M_PI).isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  const Eigen::Matrix4d half = TurnAboutVertical(through, M_PI);
  EXPECT_TRUE((half * half).isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  EXPECT_DOUBLE_EQ(quarter(3, 3), 1.0);
}

}  // namespace
}  // namespace adpro
