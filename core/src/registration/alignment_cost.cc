#include "alignment_cost.h"

#include <cmath>
#include <utility>

#include <Eigen/Geometry>  // cross(): without it the call resolves to an out-of-line instantiation in a shared library

namespace adpro::internal {
namespace {

// d(R(q) s)/dq for a unit quaternion stored as Eigen's (x, y, z, w), in the ambient 4-D
// coordinates Ceres expects (the manifold projects onto the tangent space). With q = (v, w),
// R s = s + 2w (v x s) + 2 v x (v x s) (ALGORITHMS.md §5):
//   d/dv = -2w [s]x + 2((v.s) I + v s^T - 2 s v^T),   d/dw = 2 (v x s).
Eigen::Matrix<double, 3, 4> RotatedPointJacobian(const Eigen::Vector3d& v, double w, const Eigen::Vector3d& s) {
  Eigen::Matrix3d s_cross;
  s_cross << 0, -s.z(), s.y(), s.z(), 0, -s.x(), -s.y(), s.x(), 0;
  Eigen::Matrix<double, 3, 4> j;
  j.leftCols<3>() = -2.0 * w * s_cross +
                    2.0 * (v.dot(s) * Eigen::Matrix3d::Identity() + v * s.transpose() - 2.0 * s * v.transpose());
  j.col(3) = 2.0 * v.cross(s);
  return j;
}

}  // namespace

int ResidualCount(const std::vector<AlignmentPair>& pairs) {
  int n = 0;
  for (const AlignmentPair& p : pairs) n += p.plane ? 1 : 3;
  return n;
}

double CauchySqrtWeight(double squared_residual, double scale) {
  return 1.0 / std::sqrt(1.0 + squared_residual / (scale * scale));
}

AlignmentCost::AlignmentCost(std::vector<AlignmentPair> pairs) : pairs_(std::move(pairs)) {
  set_num_residuals(ResidualCount(pairs_));
  mutable_parameter_block_sizes()->push_back(4);
  mutable_parameter_block_sizes()->push_back(3);
}

bool AlignmentCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Vector3d v(parameters[0][0], parameters[0][1], parameters[0][2]);
  const double w = parameters[0][3];
  const Eigen::Vector3d t(parameters[1][0], parameters[1][1], parameters[1][2]);
  double* jq = jacobians != nullptr ? jacobians[0] : nullptr;  // num_residuals x 4, row-major
  double* jt = jacobians != nullptr ? jacobians[1] : nullptr;  // num_residuals x 3, row-major
  int row = 0;
  for (const AlignmentPair& p : pairs_) {
    const Eigen::Vector3d vxs = v.cross(p.source);
    const Eigen::Vector3d x = p.source + 2.0 * w * vxs + 2.0 * v.cross(vxs) + t;
    const double k = p.sqrt_weight;
    if (p.plane) {
      residuals[row] = k * p.normal.dot(x - p.target);
      if (jq != nullptr) {
        // n^T of RotatedPointJacobian, in closed form: n^T [s]x = (n x s)^T, so
        //   n^T d/dv = 2 (-w (n x s) + (v.s) n + (n.v) s - 2 (n.s) v),   n^T d/dw = 2 n.(v x s).
        const Eigen::Vector3d& n = p.normal;
        const Eigen::Vector3d& s = p.source;
        const Eigen::Vector3d dv = 2.0 * k * (-w * n.cross(s) + v.dot(s) * n + n.dot(v) * s - 2.0 * n.dot(s) * v);
        jq[4 * row + 0] = dv.x();
        jq[4 * row + 1] = dv.y();
        jq[4 * row + 2] = dv.z();
        jq[4 * row + 3] = 2.0 * k * n.dot(vxs);
      }
      if (jt != nullptr) Eigen::Map<Eigen::Matrix<double, 1, 3>>(jt + 3 * row) = k * p.normal.transpose();
      row += 1;
    } else {
      Eigen::Map<Eigen::Vector3d>(residuals + row) = k * (x - p.target);
      if (jq != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>(jq + 4 * row) = k * RotatedPointJacobian(v, w, p.source);
      }
      if (jt != nullptr) {
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(jt + 3 * row) = k * Eigen::Matrix3d::Identity();
      }
      row += 3;
    }
  }
  return true;
}

}  // namespace adpro::internal
