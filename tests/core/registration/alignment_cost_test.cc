#include "alignment_cost.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace adpro::internal {
namespace {

TEST(AlignmentCostTest, ResidualsAndJacobiansMatchTheDefinitionAndFiniteDifferences) {
  std::vector<AlignmentPair> pairs(2);
  pairs[0] = {Eigen::Vector3d(0.1, -0.2, 0.05), Eigen::Vector3d(0.3, 0.1, 0.0), Eigen::Vector3d(0, 0.6, 0.8), true, 0.7};
  pairs[1] = {Eigen::Vector3d(-0.05, 0.02, 0.3), Eigen::Vector3d(0.2, 0.2, 0.1), Eigen::Vector3d::Zero(), false, 0.5};
  const AlignmentCost cost(pairs);
  ASSERT_EQ(cost.num_residuals(), 4);
  const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  double qx[4] = {q.x(), q.y(), q.z(), q.w()};
  double t[3] = {0.01, -0.02, 0.03};
  double r[4], jq[16], jt[12];
  const double* params[2] = {qx, t};
  double* jacobians[2] = {jq, jt};
  ASSERT_TRUE(cost.Evaluate(params, r, jacobians));
  const Eigen::Vector3d tv(t[0], t[1], t[2]);
  const Eigen::Vector3d x0 = q * pairs[0].source + tv, x1 = q * pairs[1].source + tv;
  EXPECT_NEAR(r[0], 0.7 * pairs[0].normal.dot(x0 - pairs[0].target), 1e-12);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(r[1 + k], 0.5 * (x1 - pairs[1].target)[k], 1e-12);
  // Finite differences in the ambient quaternion coordinates (Ceres' convention).
  const double h = 1e-6;
  for (int p = 0; p < 7; ++p) {
    double qh[4] = {qx[0], qx[1], qx[2], qx[3]}, th[3] = {t[0], t[1], t[2]};
    (p < 4 ? qh[p] : th[p - 4]) += h;
    const double* shifted[2] = {qh, th};
    double rh[4];
    ASSERT_TRUE(cost.Evaluate(shifted, rh, nullptr));
    for (int i = 0; i < 4; ++i) {
      const double analytic = p < 4 ? jq[4 * i + p] : jt[3 * i + (p - 4)];
      EXPECT_NEAR((rh[i] - r[i]) / h, analytic, 1e-5) << "residual " << i << " parameter " << p;
    }
  }
}

TEST(AlignmentCostTest, CauchyWeightIsOneAtZeroAndHalfTheSquareAtTheScale) {
  EXPECT_DOUBLE_EQ(CauchySqrtWeight(0.0, 0.01), 1.0);
  EXPECT_NEAR(CauchySqrtWeight(1e-4, 0.01), std::sqrt(0.5), 1e-12);  // rho'(b) = 1/2
  EXPECT_LT(CauchySqrtWeight(1.0, 0.01), 0.02);
}

}  // namespace
}  // namespace adpro::internal
