#include "adpro/registration/fgr.h"

#include <chrono>
#include <cmath>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <spdlog/spdlog.h>

#include "elapsed_ms.h"

namespace adpro {
namespace {

using internal::MsSince;

// Rz(gamma) Ry(beta) Rx(alpha) with translation (a, b, c): FGR's update from the 6-vector
// xi = (alpha, beta, gamma, a, b, c).
Eigen::Matrix4d UpdateFromXi(const Eigen::Matrix<double, 6, 1>& xi) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(xi(2), Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(xi(1), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(xi(0), Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  m.topRightCorner<3, 1>() = xi.tail<3>();
  return m;
}

}  // namespace

Status FgrOptions::Validate() const {
  if (!(division_factor > 1.0)) return InvalidArgument("fgr: division_factor must be > 1");
  if (!(maximum_correspondence_distance > 0.0)) {
    return InvalidArgument("fgr: maximum_correspondence_distance must be > 0");
  }
  if (iteration_number < 1 || iteration_number > 10000) {
    return InvalidArgument("fgr: iteration_number must be in [1, 10000], got " + std::to_string(iteration_number));
  }
  if (!(tuple_scale > 0.0 && tuple_scale < 1.0)) return InvalidArgument("fgr: tuple_scale must be in (0, 1)");
  if (maximum_tuple_count < 1) return InvalidArgument("fgr: maximum_tuple_count must be >= 1");
  if (min_correspondences < 3) return InvalidArgument("fgr: min_correspondences must be >= 3");
  if (threads < 0) return InvalidArgument("fgr: threads must be >= 0");
  return Status::Ok();
}

StatusOr<FgrResult> OptimizeFgr(const PointCloud& source, const PointCloud& target,
                                const std::vector<Correspondence>& correspondences,
                                const FgrOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  const auto start = std::chrono::steady_clock::now();
  if (correspondences.size() < static_cast<std::size_t>(options.min_correspondences)) {
    return FailedPrecondition("fgr: " + std::to_string(correspondences.size()) +
                              " correspondences, need at least " + std::to_string(options.min_correspondences));
  }
  // Normalization (§1.2): centre each cloud on its mean, divide both by the largest radius.
  const Eigen::Vector3d mean_target = Centroid(target);
  const Eigen::Vector3d mean_source = Centroid(source);
  double max_radius = 0.0;
  for (const auto& p : target.points) max_radius = std::max(max_radius, (p.cast<double>() - mean_target).norm());
  for (const auto& p : source.points) max_radius = std::max(max_radius, (p.cast<double>() - mean_source).norm());
  if (!(max_radius > 0.0)) return FailedPrecondition("fgr: both clouds collapse to a point");
  const double global_scale = options.use_absolute_scale ? 1.0 : max_radius;
  const double start_scale = options.use_absolute_scale ? max_radius : 1.0;

  const std::size_t k = correspondences.size();
  std::vector<Eigen::Vector3d> p(k), q(k);
  for (std::size_t i = 0; i < k; ++i) {
    p[i] = (target.points[correspondences[i].target].cast<double>() - mean_target) / global_scale;
    q[i] = (source.points[correspondences[i].source].cast<double>() - mean_source) / global_scale;
  }

  double mu = start_scale;
  Eigen::Matrix4d trans = Eigen::Matrix4d::Identity();
  int iterations = 0;
  for (int itr = 0; itr < options.iteration_number; ++itr) {
    // The original code lowers mu BEFORE the solve (ALGORITHMS.md §1.5).
    if (options.decrease_mu && itr % 4 == 0 && mu > options.maximum_correspondence_distance) {
      mu /= options.division_factor;
    }
    Eigen::Matrix<double, 6, 6> jtj = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> jtr = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < k; ++i) {
      const Eigen::Vector3d& qi = q[i];
      const Eigen::Vector3d r = p[i] - qi;
      const double w = std::pow(mu / (r.squaredNorm() + mu), 2);
      Eigen::Matrix<double, 6, 1> jx, jy, jz;
      jx << 0, -qi.z(), qi.y(), -1, 0, 0;
      jy << qi.z(), 0, -qi.x(), 0, -1, 0;
      jz << -qi.y(), qi.x(), 0, 0, 0, -1;
      jtj.noalias() += w * (jx * jx.transpose() + jy * jy.transpose() + jz * jz.transpose());
      jtr.noalias() += w * (jx * r.x() + jy * r.y() + jz * r.z());
    }
    Eigen::LDLT<Eigen::Matrix<double, 6, 6>> solver(jtj);
    if (solver.info() != Eigen::Success || !(jtj.diagonal().minCoeff() > 0.0)) {
      return FailedPrecondition("fgr: singular normal equations at iteration " + std::to_string(itr) +
                                " (correspondences degenerate, e.g. all on a line)");
    }
    const Eigen::Matrix<double, 6, 1> xi = -solver.solve(jtr);
    if (!xi.allFinite()) return FailedPrecondition("fgr: non-finite update at iteration " + std::to_string(itr));
    const Eigen::Matrix4d delta = UpdateFromXi(xi);
    trans = delta * trans;
    for (auto& qi : q) qi = delta.topLeftCorner<3, 3>() * qi + delta.topRightCorner<3, 1>();
    iterations = itr + 1;
  }

  FgrResult result;
  std::size_t inliers = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const double w = std::pow(mu / ((p[i] - q[i]).squaredNorm() + mu), 2);
    if (w > 0.5) ++inliers;
  }
  // Back to original units (§1.6): T = [R | -R mu_s + t * scale + mu_t].
  const Eigen::Matrix3d rotation = trans.topLeftCorner<3, 3>();
  result.target_T_source.topLeftCorner<3, 3>() = rotation;
  result.target_T_source.topRightCorner<3, 1>() =
      -rotation * mean_source + trans.topRightCorner<3, 1>() * global_scale + mean_target;
  result.correspondences = k;
  result.used = correspondences;
  result.iterations = iterations;
  result.final_mu = mu;
  result.inlier_fraction = static_cast<double>(inliers) / static_cast<double>(k);
  result.optimization_ms = MsSince(start);
  return result;
}

std::vector<Correspondence> FgrTupleTest(const std::vector<Correspondence>& mutual, const CloudFeatures& source,
                                         const CloudFeatures& target, const FgrOptions& options) {
  if (!options.tuple_test) return mutual;
  TupleTestOptions tuple;
  tuple.tuple_scale = options.tuple_scale;
  tuple.maximum_tuple_count = options.maximum_tuple_count;
  tuple.seed = options.seed;
  return TupleTest(mutual, source.cloud, target.cloud, tuple);
}

std::vector<Correspondence> FgrCorrespondences(const CloudFeatures& source, const CloudFeatures& target,
                                               const FgrOptions& options, std::vector<Correspondence>* mutual_out) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<Correspondence> mutual = MutualFeatureMatches(source, target, options.threads);
  spdlog::debug("fgr: {} mutual matches in {:.1f} ms", mutual.size(), MsSince(start));
  std::vector<Correspondence> used = FgrTupleTest(mutual, source, target, options);
  if (mutual_out != nullptr) *mutual_out = std::move(mutual);
  return used;
}

Status TooFewCorrespondences(std::size_t mutual_matches, std::size_t after_tuple_test, const FgrOptions& options) {
  return FailedPrecondition("fgr: too few correspondences: " + std::to_string(mutual_matches) +
                            " mutual feature matches, " + std::to_string(after_tuple_test) +
                            " after the tuple test (need " + std::to_string(options.min_correspondences) + ")");
}

StatusOr<FgrResult> RegisterFgr(const CloudFeatures& source, const CloudFeatures& target,
                                const FgrOptions& options) {
  if (Status s = options.Validate(); !s.ok()) return s;
  const auto start = std::chrono::steady_clock::now();
  std::vector<Correspondence> mutual_matches;
  const std::vector<Correspondence> used = FgrCorrespondences(source, target, options, &mutual_matches);
  const std::size_t mutual = mutual_matches.size();
  const double matching_ms = MsSince(start);
  if (used.size() < static_cast<std::size_t>(options.min_correspondences)) {
    return TooFewCorrespondences(mutual, used.size(), options);
  }
  auto result = OptimizeFgr(source.cloud, target.cloud, used, options);
  if (!result.ok()) return result.status();
  result->mutual_matches = mutual;
  result->mutual = std::move(mutual_matches);
  result->matching_ms = matching_ms;
  return result;
}

}  // namespace adpro
