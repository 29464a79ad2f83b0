// The whole registration of ADP's task-aware initialization: preprocess both clouds
// (optional voxel grid, seeded random subsample to `num_points`), normals + FPFH with
// radii derived from the clouds' scale, FGR, then Ceres refinement.
//
//   target_T_source = RegisterClouds(source, target).target_T_source
// maps source points onto the target (for ADP: source = gripper cloud, target = scene).
//
// Both clouds' features use the same metric radii (FPFH is only comparable at equal
// radii): derived from the larger of the two clouds' voxel-equivalent spacings unless
// given explicitly. With a FeatureCache, a cloud seen before (same bytes, same options)
// reuses its features.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/cloud_validation.h"
#include "adpro/cloud/point_cloud.h"
#include "adpro/registration/compatible_hypotheses.h"
#include "adpro/registration/feature_cache.h"
#include "adpro/registration/features.h"
#include "adpro/registration/fgr.h"
#include "adpro/registration/refine.h"
#include "adpro/status.h"

namespace adpro {

struct RegistrationOptions {
  std::size_t num_points = 4096;   // random points kept per cloud (the paper's 4096); 0 = all
  double voxel_size_m = 0.0;       // voxel grid before subsampling; 0 = off
  std::uint64_t seed = 1;          // subsampling and tuple test
  // Input limits; clouds beyond them are kInvalidArgument naming "source" or "target".
  CloudLimits limits{/*min_points=*/10, /*max_points=*/std::size_t{50'000'000},
                     /*max_abs_coordinate_m=*/1e4};
  FeatureOptions features;         // radii 0 = derived from both clouds' scale
  FgrOptions fgr;
  bool refine = true;
  RefineOptions refinement;
  // With refinement on: when the refined fitness of FGR's answer is below
  // retry_below_fitness (or its refinement fails), the alternative alignments that the
  // geometrically compatible mutual matches support (CompatibleHypotheses) are screened
  // with a cheap refinement, the best of them is refined fully and replaces FGR's answer
  // when it fits better by more than retry_min_gain; at most max_attempts answers in all,
  // FGR's included. Costs nothing when FGR's answer fits. On B1's scene crops the flipped answers'
  // fitness is mostly 0.3-0.7, the right ones' 0.6-0.9 (B1, 200 asymmetric pairs: 194
  // successes at 0.75, 193 at 0.7). At 0.7 the retry runs on 22-25% of the pairs instead of
  // 29-39%; on the milk box that kept the median time under half of Open3D's.
  double retry_below_fitness = 0.7;
  int max_attempts = 5;
  // An alternative replaces the answer in hand only when its refined fitness is higher by
  // more than this: on a box seen in part, sliding the view along a face can fit a little
  // better than the truth (B1: such switches gained 0.01-0.08, the rescued flips 0.12-0.72).
  double retry_min_gain = 0.1;
  // When FGR's tuple test leaves too few correspondences, try the compatible hypotheses of
  // the mutual matches anyway (with refine and max_attempts > 1): the tuple test's random
  // triples hold almost no all-true one when ~5% of the matches are true, and a group of
  // mutually compatible matches still stands out. The best one is returned when its refined
  // fitness exceeds retry_min_gain; otherwise the tuple test's failure is.
  bool retry_when_fgr_fails = true;
  // Alternatives are first refined on screen_points source points with
  // screen_outer_iterations outer iterations; only the best gets the full refinement
  // (B1: the retried pairs took 342 -> 258 ms at the median, the same successes; 512
  // points and 6 iterations: 213 ms, one success fewer). Two screenings run side by side
  // when features.threads allows (-> 195 ms).
  std::size_t screen_points = 1024;
  int screen_outer_iterations = 8;
  CompatibleHypothesesOptions hypotheses;  // its max_hypotheses is set to max_attempts - 1 here

  Status Validate() const;
};

struct RegistrationTimingMs {
  double features = 0.0;  // preprocessing, normals and FPFH of both clouds
  double matching = 0.0;  // mutual feature matches and tuple test
  double fgr = 0.0;       // FGR's Gauss-Newton
  double refine = 0.0;    // Ceres refinement and scoring, plus any retries (hypotheses + refinement)
  double total = 0.0;
};

struct RegistrationResult {
  Eigen::Matrix4d target_T_source = Eigen::Matrix4d::Identity();
  double fitness = 0.0;            // fraction of source points within inlier_distance_m of the target
  double inlier_rmse_m = 0.0;
  double inlier_distance_m = 0.0;
  bool refined = false;
  bool refine_converged = false;
  FgrResult fgr;                   // FGR's answer (its `used` and `mutual` lists are cleared)
  RefineResult refinement;         // valid when refined
  // The coarse alignment the returned answer was refined from: FGR's, or the compatible
  // hypothesis that won (answer_attempt > 1).
  Eigen::Matrix4d coarse_target_T_source = Eigen::Matrix4d::Identity();
  int attempts = 0;                // refined answers tried (see RegistrationOptions::max_attempts)
  int answer_attempt = 0;          // which of them was returned; 1 = FGR's
  double fgr_refined_fitness = 0.0;  // fitness of FGR's answer after refinement (0 if that failed)
  std::size_t source_points = 0;   // after preprocessing
  std::size_t target_points = 0;
  double normal_radius_m = 0.0;
  double feature_radius_m = 0.0;
  bool source_features_cached = false;
  bool target_features_cached = false;
  RegistrationTimingMs time_ms;
};

// Errors: kInvalidArgument for bad options or input (empty, non-finite, beyond limits),
// kFailedPrecondition for degenerate geometry (all points equal or on a line, no
// usable normals, too few correspondences). Never returns a silent identity.
StatusOr<RegistrationResult> RegisterClouds(const PointCloud& source, const PointCloud& target,
                                            const RegistrationOptions& options,
                                            FeatureCache* cache = nullptr);

// Refines given alignments of `source` onto `target` with the same preprocessing, features
// and final refinement as RegisterClouds, but no feature matching, FGR or retry: for
// checking answers that something other than the features proposed. The preprocessing,
// the features and the target's search trees are made once for all `starts`; the features
// come from `cache` when a registration of the same clouds and options left them there
// (else they are computed, which is most of a registration's cost). One result per start,
// in order (its own error when that refinement fails); the outer error is the shared
// part's, as RegisterClouds' for bad input. In each result `fgr` stays empty, attempts is
// 1 and coarse_target_T_source is its start. With options.features.descriptors off, the
// features are only what the refinement reads (features.h), a fraction of their cost.
// When options.features.threads resolves to >= 2 (0 = every usable CPU) the starts are
// refined side by side, one thread each: the same results as one after the other.
StatusOr<std::vector<StatusOr<RegistrationResult>>> RefineRegistration(
    const PointCloud& source, const PointCloud& target, const RegistrationOptions& options,
    const std::vector<Eigen::Matrix4d>& starts, FeatureCache* cache = nullptr);

// The preprocessing step alone (voxel grid, then subsample with `seed`).
StatusOr<PointCloud> PreprocessCloud(const PointCloud& cloud, const RegistrationOptions& options,
                                     std::uint64_t seed);

}  // namespace adpro
