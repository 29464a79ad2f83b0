// Ceres refinement of a coarse alignment (the design card's "Ceres refines the FGR
// alignment"): ICP-style outer iterations, each re-finding nearest-neighbour
// correspondences within a radius that shrinks from `initial` to `final`, then solving
//
//   min_{q, t}  sum_i rho( r_i^2 ),   x_i = R(q) s_i + t,
//   r_i = n_i . (x_i - m_i)     point-to-plane, where the target is locally flat
//   r_i = x_i - m_i             point-to-point, where it is not (surface variation high)
//
// over SE(3): the rotation is an Eigen quaternion (x, y, z, w storage) on
// ceres::EigenQuaternionManifold, the translation a 3-vector; rho is a Cauchy loss.
// The target's normals come from its CloudFeatures.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "adpro/cloud/kdtree.h"
#include "adpro/registration/features.h"
#include "adpro/status.h"

namespace adpro {

struct RefineOptions {
  // Distances in meters; 0 derives them from the target's voxel-equivalent spacing v
  // (CloudScale) times the *_voxels factor below.
  double initial_correspondence_distance_m = 0.0;
  double final_correspondence_distance_m = 0.0;
  double loss_scale_m = 0.0;             // Cauchy loss scale
  double inlier_distance_m = 0.0;        // for fitness and RMSE
  double initial_correspondence_voxels = 4.0;
  double final_correspondence_voxels = 0.6;
  double loss_scale_voxels = 0.3;
  double inlier_distance_voxels = 1.0;
  int outer_iterations = 12;
  int solver_iterations = 5;             // Ceres iterations per outer iteration
  // Point-to-plane where the target's surface variation is below this, else point-to-point
  // (1/3 is an isotropic neighbourhood: no plane at all). A stricter bound (0.05) sent the
  // curved and noisy parts to point-to-point, whose pairs slide slowly, and lost precision.
  double max_plane_surface_variation = 0.25;
  // Stop when an outer iteration moves the pose by less than these.
  double convergence_rotation_rad = 2e-4;
  double convergence_translation_m = 2e-5;
  int min_correspondences = 6;
  // Match and solve on the smoothed clouds (CloudFeatures::smoothed_points): each point loses most of its noise along the normal, so the
  // residuals are smaller and the weakly constrained directions of a nearly flat scene
  // are pinned better. Fitness and RMSE are still measured on the clouds as given.
  bool match_smoothed_points = true;
  // Source points used per outer iteration: a seeded random subset when the source is
  // larger (the pose has 6 degrees of freedom; a few thousand residuals pin it as well as
  // all of them, at a fraction of the cost). Fitness and RMSE always use every point.
  std::size_t max_points = 2048;
  std::uint64_t seed = 1;
  // Threads of the correspondence search (0 = every usable CPU). Ceres runs on one: its
  // problem is one residual block of 7 unknowns, and a second Ceres thread measured slower
  // (synchronization outweighs the Jacobian work).
  int threads = 1;

  Status Validate() const;
  // inlier_distance_m, or inlier_distance_voxels * voxel when that is 0.
  double InlierDistance(double voxel_m) const {
    return inlier_distance_m > 0.0 ? inlier_distance_m : inlier_distance_voxels * voxel_m;
  }
};

struct RefineResult {
  Eigen::Matrix4d target_T_source = Eigen::Matrix4d::Identity();
  double fitness = 0.0;          // fraction of source points within inlier_distance_m of the target
  double inlier_rmse_m = 0.0;    // RMSE of those distances
  int outer_iterations = 0;
  bool converged = false;        // the last pose change was below the thresholds
  std::size_t correspondences = 0;  // in the last outer iteration
  std::size_t point_to_plane = 0;   // of those, how many used the plane residual
  double inlier_distance_m = 0.0;
  std::string message;           // Ceres' brief report of the last solve
};

// A target's nearest-neighbour search structures (over its points as given and over its
// smoothed points), built once and shared by every refinement against that target: a
// registration refines FGR's answer and up to max_attempts - 1 alternatives. Refers to
// `target`, which must outlive it. Thread-safe for concurrent refinements.
class RefinementTarget {
 public:
  explicit RefinementTarget(const CloudFeatures& target);
  ~RefinementTarget();
  RefinementTarget(const RefinementTarget&) = delete;
  RefinementTarget& operator=(const RefinementTarget&) = delete;

  const CloudFeatures& features() const { return features_; }
  const PointKdTree& tree() const { return *tree_; }                // over features().cloud
  const PointKdTree& smoothed_tree() const { return *smoothed_tree_; }  // over features().smoothed_points

 private:
  const CloudFeatures& features_;
  std::unique_ptr<PointKdTree> tree_;
  std::unique_ptr<PointKdTree> smoothed_tree_;
};

// kInvalidArgument for bad options; kFailedPrecondition when fewer than
// min_correspondences pairs fall inside the correspondence radius.
StatusOr<RefineResult> RefineAlignment(const CloudFeatures& source, const RefinementTarget& target,
                                       const Eigen::Matrix4d& initial_target_T_source,
                                       const RefineOptions& options);
// The same, building the target's search structures for this one call.
StatusOr<RefineResult> RefineAlignment(const CloudFeatures& source, const CloudFeatures& target,
                                       const Eigen::Matrix4d& initial_target_T_source,
                                       const RefineOptions& options);
// The same without the source's normals: only the target is projected.
StatusOr<RefineResult> RefineAlignment(const PointCloud& source, const CloudFeatures& target,
                                       const Eigen::Matrix4d& initial_target_T_source,
                                       const RefineOptions& options);

// Fitness and inlier RMSE of `target_T_source` (see RefineResult).
void ScoreAlignment(const PointCloud& source, const PointCloud& target,
                    const Eigen::Matrix4d& target_T_source, double inlier_distance_m,
                    double* fitness, double* inlier_rmse_m);

}  // namespace adpro
