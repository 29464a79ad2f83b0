#include "adpro/geometry/interpolation.h"

#include <gtest/gtest.h>

namespace adpro {
namespace {

TEST(InterpolationTest, HitsBothEndsAndHalvesTheAngleAtTheMidpoint) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, -2, 0.5).normalized();
  const Pose from = Pose::FromRotationTranslation(
      Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix(), {0.1, 0.2, 0.3});
  const Eigen::Matrix3d delta = Eigen::AngleAxisd(2.4, axis).toRotationMatrix();
  const Pose to = Pose::FromRotationTranslation(delta * from.Rotation(), {0.5, -0.2, 0.9});

  const Pose at0 = InterpolatePose(from, to, 0.0);
  const Pose at1 = InterpolatePose(from, to, 1.0);
  EXPECT_LT((at0.Matrix() - from.Matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((at1.Matrix() - to.Matrix()).cwiseAbs().maxCoeff(), 1e-12);

  const Pose mid = InterpolatePose(from, to, 0.5);
  EXPECT_NEAR(RotationAngleBetween(from.Rotation(), mid.Rotation()), 1.2, 1e-9);
  EXPECT_NEAR(RotationAngleBetween(mid.Rotation(), to.Rotation()), 1.2, 1e-9);
  EXPECT_LT((Eigen::Vector3d(mid.position) - Eigen::Vector3d(0.3, 0.0, 0.6)).norm(), 1e-12);

  // Constant angular speed along the whole path.
  for (double s : {0.1, 0.25, 0.8}) {
    EXPECT_NEAR(RotationAngleBetween(from.Rotation(), InterpolatePose(from, to, s).Rotation()), 2.4 * s, 1e-9);
  }
  // Clamped outside [0, 1].
  EXPECT_LT((InterpolatePose(from, to, 1.7).Matrix() - to.Matrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(InterpolationTest, TakesTheShortArcWhateverTheQuaternionSign) {
  Pose from = Pose::Identity();
  Pose to = Pose::FromRotationTranslation(
      Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()).toRotationMatrix(), {0, 0, 0});
  to.orientation.coeffs() *= -1.0;  // same rotation, opposite hemisphere
  const Pose mid = InterpolatePose(from, to, 0.5);
  EXPECT_NEAR(RotationAngleBetween(from.Rotation(), mid.Rotation()), 0.3, 1e-9);
}

}  // namespace
}  // namespace adpro
