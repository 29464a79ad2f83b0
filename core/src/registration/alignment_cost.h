// internal: every correspondence of one refinement step as one Ceres residual block, with
// the Cauchy loss applied per correspondence as iteratively reweighted least squares.
//
// One block per correspondence (hundreds of blocks of 1-3 residuals) made Ceres' per-block
// bookkeeping cost more than the residuals themselves. The weights w = rho'(r0^2) of the
// Cauchy loss rho(s) = b log(1 + s / b) are taken at the pose the step starts from and held
// for its solver iterations; every outer iteration of the refinement reweights.
#pragma once

#include <vector>

#include <ceres/cost_function.h>
#include <Eigen/Core>

namespace adpro::internal {

struct AlignmentPair {
  Eigen::Vector3d source;  // s, source frame
  Eigen::Vector3d target;  // m, target frame
  Eigen::Vector3d normal;  // n at m (plane pairs)
  bool plane = false;      // r = n . (R s + t - m), else r = R s + t - m
  double sqrt_weight = 1.0;
};

// Residual count of `pairs`: 1 per plane pair, 3 per point pair.
int ResidualCount(const std::vector<AlignmentPair>& pairs);

// sqrt(rho'(s)) of the Cauchy loss with scale `a` (b = a^2) at squared residual s.
double CauchySqrtWeight(double squared_residual, double scale);

// Parameters: the rotation as an Eigen quaternion (x, y, z, w), the translation (3).
class AlignmentCost final : public ceres::CostFunction {
 public:
  explicit AlignmentCost(std::vector<AlignmentPair> pairs);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  std::vector<AlignmentPair> pairs_;
};

}  // namespace adpro::internal
