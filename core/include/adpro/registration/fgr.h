// Fast Global Registration (Zhou, Park, Koltun, ECCV 2016), as ALGORITHMS.md §1 describes
// the original code: normalization, mutual feature matches, tuple test, and Gauss-Newton
// on the Black-Rangarajan form of the scaled Geman-McClure objective
//   E(T, l) = sum_(p,q) l_pq ||p - T q||^2 + mu (sqrt(l_pq) - 1)^2,
//   l_pq = (mu / (mu + ||p - T q||^2))^2,
// with graduated non-convexity: mu starts at 1 (normalized units^2) and is divided by
// division_factor every 4 iterations, before that iteration's solve, until it is at most
// maximum_correspondence_distance.
//
// Frames: p = target (fixed), q = source (moved); the result maps source onto target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <Eigen/Core>

#include "adpro/registration/feature_matching.h"
#include "adpro/registration/features.h"
#include "adpro/status.h"

namespace adpro {

struct FgrOptions {
  double division_factor = 1.4;                  // mu /= this in GNC
  bool use_absolute_scale = false;               // false: distances relative to the unit-radius normalization
  bool decrease_mu = true;                       // graduated non-convexity on
  double maximum_correspondence_distance = 0.025;  // GNC stops once mu <= this (squared, normalized units)
  int iteration_number = 64;                     // Gauss-Newton iterations (fixed; no convergence test)
  bool tuple_test = true;
  double tuple_scale = 0.95;
  int maximum_tuple_count = 1000;
  // Fewer correspondences than this is a kFailedPrecondition, never a silent identity.
  int min_correspondences = 10;
  std::uint64_t seed = 1;                        // for the tuple test's draws
  int threads = 0;                               // feature matching; 0 = all hardware threads

  Status Validate() const;
};

struct FgrResult {
  // The correspondences the optimization used (source, target indices).
  std::vector<Correspondence> used;
  // The mutual feature matches before the tuple test (RegisterFgr only).
  std::vector<Correspondence> mutual;
  Eigen::Matrix4d target_T_source = Eigen::Matrix4d::Identity();
  std::size_t mutual_matches = 0;     // after the reciprocity test
  std::size_t correspondences = 0;    // used by the optimization (after the tuple test)
  int iterations = 0;
  double final_mu = 0.0;              // normalized units^2
  // Fraction of correspondences whose line process weight l_pq ended above 0.5
  // (residual below ~0.64 sqrt(mu)): how much of the matching agreed with the answer.
  double inlier_fraction = 0.0;
  double matching_ms = 0.0;
  double optimization_ms = 0.0;
};

// FGR's tuple test on given mutual matches when options.tuple_test is on (else the matches).
std::vector<Correspondence> FgrTupleTest(const std::vector<Correspondence>& mutual, const CloudFeatures& source,
                                         const CloudFeatures& target, const FgrOptions& options);

// Correspondences for FGR: mutual feature matches, then the tuple test when enabled.
// `mutual` (optional) receives the mutual matches themselves.
std::vector<Correspondence> FgrCorrespondences(const CloudFeatures& source, const CloudFeatures& target,
                                               const FgrOptions& options,
                                               std::vector<Correspondence>* mutual = nullptr);

// The kFailedPrecondition of a tuple test that left fewer than options.min_correspondences.
Status TooFewCorrespondences(std::size_t mutual_matches, std::size_t after_tuple_test, const FgrOptions& options);

// kInvalidArgument for bad options, kFailedPrecondition when too few correspondences
// survive or the normal equations are singular.
StatusOr<FgrResult> RegisterFgr(const CloudFeatures& source, const CloudFeatures& target,
                                const FgrOptions& options);

// The optimization alone, on given correspondences (exposed for tests and for callers
// with their own matching).
StatusOr<FgrResult> OptimizeFgr(const PointCloud& source, const PointCloud& target,
                                const std::vector<Correspondence>& correspondences,
                                const FgrOptions& options);

}  // namespace adpro
