#include "adpro/registration/refine.h"

#include <cmath>
#include <memory>
#include <numeric>
#include <string>

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <Eigen/Geometry>

#include "adpro/cloud/subsample.h"
#include "alignment_cost.h"
#include "alignment_score.h"
#include "adpro/cloud/kdtree.h"
#include "parallel_for.h"

namespace adpro {
namespace {

// The cloud with every point on its fitted local surface.
PointCloud SmoothedCloud(const CloudFeatures& features) {
  PointCloud out;
  out.points = features.smoothed_points;
  return out;
}

}  // namespace

Status RefineOptions::Validate() const {
  for (double d : {initial_correspondence_distance_m, final_correspondence_distance_m, loss_scale_m,
                   inlier_distance_m}) {
    if (!(d >= 0.0)) return InvalidArgument("refine: distances must be >= 0 (0 = derived)");
  }
  for (double f : {initial_correspondence_voxels, final_correspondence_voxels, loss_scale_voxels,
                   inlier_distance_voxels}) {
    if (!(f > 0.0)) return InvalidArgument("refine: *_voxels factors must be > 0");
  }
  if (outer_iterations < 1 || outer_iterations > 1000) {
    return InvalidArgument("refine: outer_iterations must be in [1, 1000]");
  }
  if (solver_iterations < 1 || solver_iterations > 1000) {
    return InvalidArgument("refine: solver_iterations must be in [1, 1000]");
  }
  if (min_correspondences < 3) return InvalidArgument("refine: min_correspondences must be >= 3");
  if (threads < 0) return InvalidArgument("refine: threads must be >= 0");
  return Status::Ok();
}

namespace internal {

void ScoreWithTree(const PointCloud& source, const PointKdTree& tree,
                   const Eigen::Matrix4d& target_T_source, double inlier_distance_m, double* fitness,
                   double* inlier_rmse_m, const std::vector<std::uint32_t>& hints) {
  *fitness = 0.0;
  *inlier_rmse_m = 0.0;
  if (source.empty()) return;
  const Eigen::Matrix3f r = target_T_source.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f t = target_T_source.topRightCorner<3, 1>().cast<float>();
  const double limit2 = inlier_distance_m * inlier_distance_m;
  std::size_t inliers = 0;
  double sum2 = 0.0;
  const bool hinted = hints.size() == source.size();
  for (std::size_t i = 0; i < source.size(); ++i) {
    const Eigen::Vector3f query = r * source.points[i] + t;
    const double d2 = (hinted ? tree.Nearest1Within(query, static_cast<float>(limit2), hints[i])
                              : tree.Nearest1Within(query, static_cast<float>(limit2)))
                          .squared_distance;
    if (d2 <= limit2) {
      ++inliers;
      sum2 += d2;
    }
  }
  *fitness = static_cast<double>(inliers) / static_cast<double>(source.size());
  *inlier_rmse_m = inliers > 0 ? std::sqrt(sum2 / static_cast<double>(inliers)) : 0.0;
}

}  // namespace internal

void ScoreAlignment(const PointCloud& source, const PointCloud& target,
                    const Eigen::Matrix4d& target_T_source, double inlier_distance_m, double* fitness,
                    double* inlier_rmse_m) {
  const PointKdTree tree(target);
  internal::ScoreWithTree(source, tree, target_T_source, inlier_distance_m, fitness, inlier_rmse_m);
}

namespace {

// `matched_source` and `matched_target` are what the residuals use (projected or as
// given); `source` and `target.cloud` are what fitness and RMSE are measured on.
StatusOr<RefineResult> Refine(const PointCloud& source, const PointCloud& matched_source,
                              const RefinementTarget& prepared, const Eigen::Matrix4d& initial_target_T_source,
                              const RefineOptions& options) {
  const CloudFeatures& target = prepared.features();
  if (Status s = options.Validate(); !s.ok()) return s;
  if (!initial_target_T_source.allFinite()) return InvalidArgument("refine: initial transform is not finite");
  const double voxel = target.scale.voxel_equivalent_m();
  const auto derived = [voxel](double given, double factor) { return given > 0.0 ? given : factor * voxel; };
  const double initial_distance = derived(options.initial_correspondence_distance_m, options.initial_correspondence_voxels);
  const double final_distance = derived(options.final_correspondence_distance_m, options.final_correspondence_voxels);
  const double loss_scale = derived(options.loss_scale_m, options.loss_scale_voxels);
  const double inlier_distance = options.InlierDistance(voxel);
  if (!(initial_distance > 0.0) || !(final_distance > 0.0) || !(loss_scale > 0.0)) {
    return FailedPrecondition("refine: target spacing is zero; no correspondence radius can be derived");
  }

  const bool project = options.match_smoothed_points;
  const std::vector<Eigen::Vector3f>& matched_target = project ? target.smoothed_points : target.cloud.points;
  const PointKdTree& tree = project ? prepared.smoothed_tree() : prepared.tree();
  // Residual point k is source point residual_index[k] (the seeded sample RandomSubsample draws).
  std::vector<std::size_t> residual_index;
  if (options.max_points > 0 && options.max_points < matched_source.size()) {
    residual_index = RandomSubsampleIndices(matched_source.size(), options.max_points, options.seed);
  } else {
    residual_index.resize(matched_source.size());
    std::iota(residual_index.begin(), residual_index.end(), std::size_t{0});
  }
  PointCloud residual_points;
  residual_points.points.reserve(residual_index.size());
  for (std::size_t i : residual_index) residual_points.points.push_back(matched_source.points[i]);
  Eigen::Quaterniond q(Eigen::Matrix3d(initial_target_T_source.topLeftCorner<3, 3>()));
  q.normalize();
  Eigen::Vector3d t = initial_target_T_source.topRightCorner<3, 1>();
  const int threads = internal::ResolveThreadCount(options.threads);

  std::vector<internal::AlignmentPair> slots(residual_points.size());
  std::vector<std::uint8_t> found(residual_points.size());
  // Each point's correspondence of the last outer iteration: the pose moved little since,
  // so its distance bounds the new nearest one and prunes that search from the start (the
  // same point as without the hint: PointKdTree::Nearest1Within).
  std::vector<std::uint32_t> last_match(residual_points.size());
  RefineResult result;
  for (int outer = 0; outer < options.outer_iterations; ++outer) {
    // Geometric shrink of the correspondence radius over the first half of the iterations.
    const double progress =
        options.outer_iterations > 1 ? std::min(1.0, 2.0 * outer / (options.outer_iterations - 1)) : 1.0;
    const double radius = initial_distance * std::pow(final_distance / initial_distance, progress);
    const float radius2 = static_cast<float>(radius * radius);

    // The loss scale shrinks with the radius: far pairs count while the radius is wide.
    const double loss_at_radius = loss_scale * radius / final_distance;
    const Eigen::Matrix3d rd = q.toRotationMatrix();
    const Eigen::Matrix3f rf = rd.cast<float>();
    const Eigen::Vector3f tf = t.cast<float>();
    // Each source point's correspondence, found in parallel into its own slot, then kept in
    // the points' order (the cost's sums run in it, so the thread count changes no bit).
    internal::ParallelFor(residual_points.size(), threads, [&](std::size_t begin, std::size_t end) {
      for (std::size_t k = begin; k < end; ++k) {
        const Eigen::Vector3f& s = residual_points.points[k];
        const Eigen::Vector3f query = rf * s + tf;
        const Neighbor nn = outer > 0 && found[k]
                                ? tree.Nearest1Within(query, radius2, last_match[k])
                                : tree.Nearest1Within(query, radius2);
        found[k] = nn.squared_distance <= radius2;
        if (!found[k]) continue;
        const std::uint32_t m = nn.index;
        last_match[k] = m;
        internal::AlignmentPair& pair = slots[k];
        pair.source = s.cast<double>();
        pair.target = matched_target[m].cast<double>();
        pair.plane =
            target.valid[m] && static_cast<double>(target.surface_variation[m]) < options.max_plane_surface_variation;
        const Eigen::Vector3d offset = rd * pair.source + t - pair.target;
        double squared_residual = offset.squaredNorm();
        if (pair.plane) {
          pair.normal = target.normals[m].cast<double>();
          squared_residual = pair.normal.dot(offset) * pair.normal.dot(offset);
        }
        pair.sqrt_weight = internal::CauchySqrtWeight(squared_residual, loss_at_radius);
      }
    }, /*block=*/256);
    std::vector<internal::AlignmentPair> pairs;
    pairs.reserve(residual_points.size());
    std::size_t planes = 0;
    for (std::size_t k = 0; k < residual_points.size(); ++k) {
      if (!found[k]) continue;
      pairs.push_back(slots[k]);
      planes += slots[k].plane ? 1 : 0;
    }
    const std::size_t pair_count = pairs.size();
    if (pair_count < static_cast<std::size_t>(options.min_correspondences)) {
      return FailedPrecondition("refine: " + std::to_string(pair_count) + " source points within " +
                                std::to_string(radius) + " m of the target after outer iteration " +
                                std::to_string(outer) + " (need " + std::to_string(options.min_correspondences) +
                                "); the coarse alignment is too far off");
    }
    double q_xyzw[4] = {q.x(), q.y(), q.z(), q.w()};
    double translation[3] = {t.x(), t.y(), t.z()};
    ceres::Problem problem;
    problem.AddParameterBlock(q_xyzw, 4, new ceres::EigenQuaternionManifold);
    problem.AddParameterBlock(translation, 3);
    problem.AddResidualBlock(new internal::AlignmentCost(std::move(pairs)), nullptr, q_xyzw, translation);

    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;  // 7 unknowns: normal equations are cheap and well conditioned
    solver_options.max_num_iterations = options.solver_iterations;
    solver_options.num_threads = 1;  // one residual block: a second thread only synchronizes
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      return Internal("refine: Ceres produced no usable solution: " + summary.message);
    }

    Eigen::Quaterniond q_new(q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]);
    q_new.normalize();
    const Eigen::Vector3d t_new(translation[0], translation[1], translation[2]);
    const double rotation_change = q.angularDistance(q_new);
    const double translation_change = (t_new - t).norm();
    q = q_new;
    t = t_new;
    result.outer_iterations = outer + 1;
    result.correspondences = pair_count;
    result.point_to_plane = planes;
    result.message = summary.BriefReport();
    // Only converged once the radius has finished shrinking.
    if (progress >= 1.0 && rotation_change < options.convergence_rotation_rad &&
        translation_change < options.convergence_translation_m) {
      result.converged = true;
      break;
    }
  }

  result.target_T_source.setIdentity();
  result.target_T_source.topLeftCorner<3, 3>() = q.toRotationMatrix();
  result.target_T_source.topRightCorner<3, 1>() = t;
  result.inlier_distance_m = inlier_distance;
  // The last correspondences as the score's hints: the smoothed target shares the target's
  // indices, and a point's correspondence lies near where it lands.
  std::vector<std::uint32_t> hints(source.size(), internal::kNoHint);
  for (std::size_t k = 0; k < residual_index.size(); ++k) {
    if (found[k]) hints[residual_index[k]] = last_match[k];
  }
  internal::ScoreWithTree(source, prepared.tree(), result.target_T_source, inlier_distance, &result.fitness,
                          &result.inlier_rmse_m, hints);
  return result;
}

}  // namespace

RefinementTarget::RefinementTarget(const CloudFeatures& target)
    : features_(target),
      tree_(std::make_unique<PointKdTree>(target.cloud)),
      smoothed_tree_(std::make_unique<PointKdTree>(SmoothedCloud(target))) {}  // the tree keeps its own copy

RefinementTarget::~RefinementTarget() = default;

StatusOr<RefineResult> RefineAlignment(const CloudFeatures& source, const RefinementTarget& target,
                                       const Eigen::Matrix4d& initial_target_T_source,
                                       const RefineOptions& options) {
  if (!options.match_smoothed_points) return Refine(source.cloud, source.cloud, target, initial_target_T_source, options);
  return Refine(source.cloud, SmoothedCloud(source), target, initial_target_T_source, options);
}

StatusOr<RefineResult> RefineAlignment(const CloudFeatures& source, const CloudFeatures& target,
                                       const Eigen::Matrix4d& initial_target_T_source,
                                       const RefineOptions& options) {
  const RefinementTarget prepared(target);
  return RefineAlignment(source, prepared, initial_target_T_source, options);
}

StatusOr<RefineResult> RefineAlignment(const PointCloud& source, const CloudFeatures& target,
                                       const Eigen::Matrix4d& initial_target_T_source,
                                       const RefineOptions& options) {
  const RefinementTarget prepared(target);
  return Refine(source, source, prepared, initial_target_T_source, options);
}

}  // namespace adpro
