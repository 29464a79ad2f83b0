#include "adpro/geometry/pose.h"

#include <cmath>

#include <gtest/gtest.h>

namespace adpro {
namespace {

Pose MakePose(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  return Pose::FromRotationTranslation(Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(), t);
}

TEST(PoseTest, ComposeMatchesMatrixProductAndInverseUndoes) {
  const Pose a = MakePose(0.7, {1, 2, 3}, {0.1, -0.2, 0.3});
  const Pose b = MakePose(-1.9, {0, 1, -1}, {1.0, 0.5, -0.25});
  const Eigen::Vector3d p(0.3, -0.4, 0.9);

  EXPECT_LT(((a * b).Matrix() - a.Matrix() * b.Matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(((a * b).Apply(p) - a.Apply(b.Apply(p))).norm(), 1e-12);
  EXPECT_LT((a.Inverse().Apply(a.Apply(p)) - p).norm(), 1e-12);
  EXPECT_LT(((a * a.Inverse()).Matrix() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((Pose::FromMatrix(a.Matrix()).Matrix() - a.Matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(PoseTest, DistanceReportsTranslationAndAngle) {
  const Pose a = MakePose(0.2, {0, 0, 1}, {0, 0, 0});
  const Pose b = MakePose(0.5, {0, 0, 1}, {0.03, 0.04, 0});
  const PoseError e = PoseDistance(a, b);
  EXPECT_NEAR(e.translation_m, 0.05, 1e-12);
  EXPECT_NEAR(e.rotation_rad, 0.3, 1e-12);
}

TEST(PoseTest, FromWireValidatesAndNamesTheField) {
  auto ok = PoseFromWire({1, 2, 3}, {0, 0, 0, 1}, "gripper_pose");
  ASSERT_TRUE(ok.ok());
  EXPECT_DOUBLE_EQ(ok->position.y(), 2.0);

  auto bad_position = PoseFromWire({1, INFINITY, 3}, {0, 0, 0, 1}, "gripper_pose");
  ASSERT_FALSE(bad_position.ok());
  EXPECT_NE(bad_position.status().message().find("gripper_pose.position"), std::string::npos);

  auto bad_quaternion = PoseFromWire({1, 2, 3}, {0.5, 0, 0, 0.5}, "gripper_pose");
  ASSERT_FALSE(bad_quaternion.ok());
  EXPECT_NE(bad_quaternion.status().message().find("gripper_pose.orientation_xyzw"), std::string::npos);
}

}  // namespace
}  // namespace adpro
