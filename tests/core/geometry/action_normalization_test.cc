#include "adpro/geometry/action_normalization.h"

#include <random>

#include <gtest/gtest.h>

#include "adpro/random.h"

namespace adpro {
namespace {

WorkspaceBounds TableBounds() {
  WorkspaceBounds b;
  b.min_m = Vector3(-0.3, -0.5, 0.7);
  b.max_m = Vector3(0.7, 0.5, 1.5);
  return b;
}

TEST(ActionNormalizationTest, RoundTripInsideTheBounds) {
  const WorkspaceBounds b = TableBounds();
  ASSERT_TRUE(b.Validate().ok());
  std::mt19937_64 rng(7);
  for (int i = 0; i < 1000; ++i) {
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) p[k] = b.min_m[k] + UniformUnit(rng) * (b.max_m[k] - b.min_m[k]);
    const Eigen::Vector3d n = NormalizePosition(b, p);
    EXPECT_LE(n.cwiseAbs().maxCoeff(), 1.0);
    EXPECT_LT((DenormalizePosition(b, n) - p).norm(), 1e-12);
  }
  EXPECT_LT((NormalizePosition(b, Eigen::Vector3d(b.min_m)) + Eigen::Vector3d::Ones()).norm(), 1e-12);
  EXPECT_LT((NormalizePosition(b, Eigen::Vector3d(b.max_m)) - Eigen::Vector3d::Ones()).norm(), 1e-12);
  EXPECT_LT((NormalizePosition(b, Eigen::Vector3d(0.2, 0.0, 1.1))).norm(), 1e-12);
}

TEST(ActionNormalizationTest, ClampsAtTheBounds) {
  const WorkspaceBounds b = TableBounds();
  const Eigen::Vector3d n = NormalizePosition(b, Eigen::Vector3d(5.0, -5.0, 1.1));
  EXPECT_DOUBLE_EQ(n.x(), 1.0);
  EXPECT_DOUBLE_EQ(n.y(), -1.0);
  EXPECT_NEAR(n.z(), 0.0, 1e-12);
  const Eigen::Vector3d p = DenormalizePosition(b, Eigen::Vector3d(3.0, -2.0, 0.0));
  EXPECT_DOUBLE_EQ(p.x(), 0.7);
  EXPECT_DOUBLE_EQ(p.y(), -0.5);
}

TEST(ActionNormalizationTest, ScaleIsTheDerivative) {
  const WorkspaceBounds b = TableBounds();
  const Eigen::Vector3d s = NormalizationScale(b);
  const Eigen::Vector3d p(0.1, 0.1, 1.0);
  const Eigen::Vector3d dp(1e-6, -2e-6, 3e-6);
  const Eigen::Vector3d dn = NormalizePosition(b, p + dp) - NormalizePosition(b, p);
  EXPECT_LT((dn - s.cwiseProduct(dp)).norm(), 1e-12);
}

TEST(ActionNormalizationTest, InvalidBoundsNameTheAxis) {
  WorkspaceBounds b = TableBounds();
  b.max_m.y() = b.min_m.y();
  const Status s = b.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("max_m.y"), std::string::npos);
}

}  // namespace
}  // namespace adpro
