#include "adpro/geometry/rotation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "adpro/random.h"

namespace adpro {
namespace {

Quaternion RandomQuaternion(std::mt19937_64& rng) {
  // Normalized 4-D Gaussian: uniform on SO(3).
  Quaternion q(StandardNormal(rng), StandardNormal(rng), StandardNormal(rng), StandardNormal(rng));
  return q.normalized();
}

TEST(RotationTest, QuaternionMatrixSixDRoundTripsOnManyRandomRotations) {
  std::mt19937_64 rng(1234);
  for (int i = 0; i < 10000; ++i) {
    const Quaternion q = RandomQuaternion(rng);
    const Eigen::Matrix3d r = RotationFromQuaternion(q);
    ASSERT_TRUE(IsRotationMatrix(r, 1e-12));

    const Quaternion q_back = QuaternionFromRotation(r);
    // q and -q are the same rotation.
    EXPECT_LT(1.0 - std::abs(q.dot(q_back)), 1e-12);

    const auto r_back = RotationFromRotation6d(Rotation6dFromRotation(r));
    ASSERT_TRUE(r_back.ok()) << r_back.status().ToString();
    EXPECT_LT((*r_back - r).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT(RotationAngleBetween(*r_back, r), 1e-6);

    const auto xyzw = QuaternionToXyzw(q);
    EXPECT_GE(xyzw[3], 0.0);
    const auto q_wire = QuaternionFromXyzw(xyzw);
    ASSERT_TRUE(q_wire.ok());
    EXPECT_LT((RotationFromQuaternion(*q_wire) - r).cwiseAbs().maxCoeff(), 1e-6);
  }
}

TEST(RotationTest, SixDLayoutIsFirstTwoColumns) {
  Eigen::Matrix3d r = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Rotation6d six = Rotation6dFromRotation(r);
  EXPECT_DOUBLE_EQ(six[0], r(0, 0));
  EXPECT_DOUBLE_EQ(six[1], r(1, 0));
  EXPECT_DOUBLE_EQ(six[2], r(2, 0));
  EXPECT_DOUBLE_EQ(six[3], r(0, 1));
  EXPECT_DOUBLE_EQ(six[4], r(1, 1));
  EXPECT_DOUBLE_EQ(six[5], r(2, 1));
}

TEST(RotationTest, NonOrthonormalSixDDecodesToAProperRotation) {
  std::mt19937_64 rng(99);
  for (int i = 0; i < 2000; ++i) {
    Rotation6d six;
    for (int k = 0; k < 6; ++k) six[k] = 3.0 * StandardNormal(rng);
    const auto r = RotationFromRotation6d(six);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_TRUE(IsRotationMatrix(*r, 1e-9));
    EXPECT_NEAR(r->determinant(), 1.0, 1e-9);
    // The first column keeps the direction of the first half.
    EXPECT_LT((r->col(0) - six.head<3>().normalized()).norm(), 1e-9);
    // The second column lies in the plane of both halves.
    EXPECT_NEAR(r->col(1).dot(six.head<3>().cross(six.tail<3>())), 0.0, 1e-9);
  }
}

TEST(RotationTest, DegenerateSixDIsAnErrorNotARotation) {
  Rotation6d zero_first = Rotation6d::Zero();
  zero_first.tail<3>() << 0, 1, 0;
  auto r = RotationFromRotation6d(zero_first);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("first column"), std::string::npos);

  Rotation6d parallel;
  parallel << 1, 2, 3, 2, 4, 6;
  r = RotationFromRotation6d(parallel);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("parallel"), std::string::npos);

  Rotation6d nan = Rotation6d::Ones();
  nan[4] = std::nan("");
  EXPECT_FALSE(RotationFromRotation6d(nan).ok());
}

TEST(RotationTest, WireQuaternionIsValidated) {
  auto bad_norm = QuaternionFromXyzw({0, 0, 0, 2}, "gripper_pose.orientation_xyzw");
  ASSERT_FALSE(bad_norm.ok());
  EXPECT_NE(bad_norm.status().message().find("gripper_pose.orientation_xyzw"), std::string::npos);
  EXPECT_NE(bad_norm.status().message().find("norm"), std::string::npos);

  EXPECT_FALSE(QuaternionFromXyzw({0, 0, 0, std::nan("")}).ok());
  EXPECT_FALSE(QuaternionFromXyzw({0, 0, 0, 0}).ok());

  // Within tolerance: accepted and normalized.
  const auto near_unit = QuaternionFromXyzw({0, 0, 0, 1.0005});
  ASSERT_TRUE(near_unit.ok());
  EXPECT_NEAR(near_unit->norm(), 1.0, 1e-15);
  // Order is x y z w: (1, 0, 0, 0) is a half turn about x.
  const auto half_turn_x = QuaternionFromXyzw({1, 0, 0, 0});
  ASSERT_TRUE(half_turn_x.ok());
  EXPECT_LT((RotationFromQuaternion(*half_turn_x) - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-12);
}

TEST(RotationTest, AngleBetweenIsAccurateNearZeroAndPi) {
  const Eigen::Matrix3d i = Eigen::Matrix3d::Identity();
  for (double angle : {1e-7, 0.1, 1.0, 3.0, M_PI - 1e-6}) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, Eigen::Vector3d(0.2, -1, 0.5).normalized()).toRotationMatrix();
    EXPECT_NEAR(RotationAngleBetween(i, r), angle, 1e-9) << angle;
    EXPECT_NEAR(RotationAngleBetween(r, i), angle, 1e-9) << angle;
  }
}

}  // namespace
}  // namespace adpro
