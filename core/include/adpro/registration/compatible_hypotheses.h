// Alternative alignments from geometrically compatible feature matches, for when FGR's
// answer explains little of the source (second-order spatial compatibility, after
// SC^2-PCR, Chen et al., CVPR 2022).
//
// Two matches (s_i, t_i) and (s_j, t_j) are compatible when a rigid motion could map both:
// |s_i - s_j| and |t_i - t_j| agree within `distance_tolerance`, and so do the angles
// their normals make with each other and with the line between them. One true match is
// compatible with every other true match; a false one only with a few by chance. The
// second-order score of a compatible pair is the number of matches compatible with both,
// which separates the true group from chance far better than the pairwise test alone.
//
// FGR takes the largest group its tuple test samples, which on near-symmetric crops
// (a table plane with a cylinder on it) is often the group of a 180 degree flip: with 2-3%
// of the mutual matches true, the tuple test draws almost no all-true triple. Here each
// well-connected match that no earlier hypothesis explains seeds its own hypothesis, so
// the true group need not be the largest, and the hypotheses are ranked by how much of
// the source they put on the target (the flip is the best supported group, not the best
// fit). The caller refines a few and keeps the best refined fitness.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/kdtree.h"
#include "adpro/registration/feature_matching.h"
#include "adpro/registration/features.h"
#include "adpro/status.h"

namespace adpro {

struct CompatibleHypothesesOptions {
  // Distances in units of the target's voxel-equivalent spacing v.
  double distance_tolerance_voxels = 1.0;  // | |s_i - s_j| - |t_i - t_j| | below this
  double min_pair_distance_voxels = 2.0;   // closer pairs carry no direction and are not counted
  double normal_tolerance = 0.15;          // on |cos| of the three normal angles
  double inlier_voxels = 2.0;              // a match agrees with a hypothesis within this
  std::size_t max_matches = 1500;          // seeded random subset above this (the test is quadratic)
  int seeds = 64;                          // hypotheses grown, from the matches with the most compatible
                                           // partners that no earlier hypothesis explains
  int consensus_size = 30;                 // partners per seed, by second-order score
  int max_hypotheses = 4;                  // distinct answers returned, best first
  double distinct_rotation_deg = 10.0;     // closer hypotheses count as one
  // Source points (seeded subset) on which each hypothesis' coarse fitness is measured
  // (share within inlier_voxels of the target); hypotheses are ranked by it. 0 ranks by
  // agreeing matches alone.
  std::size_t score_points = 512;
  std::uint64_t seed = 1;
  // Threads for the coarse fitness of the hypotheses (up to `seeds` of them, score_points
  // nearest-neighbour queries each: most of this function's time). The answer does not
  // depend on it; 0 = the CPUs this process may run on.
  int threads = 1;

  Status Validate() const;
};

struct AlignmentHypothesis {
  Eigen::Matrix4d target_T_source = Eigen::Matrix4d::Identity();
  std::size_t agreeing_matches = 0;  // of all the matches given, within inlier_voxels
  double coarse_fitness = 0.0;       // share of score_points source points within inlier_voxels of the target
};

// Best first by coarse fitness, then agreeing matches; hypotheses within
// distinct_rotation_deg of `known_answer` (when given: the answer the caller already has)
// are left out. Empty when fewer than 3 matches are usable, when a match indexes past
// either cloud, or when the options are invalid. `target_tree`, when given, is a kd-tree
// over target.cloud (a registration already has one: RefinementTarget::tree()); otherwise
// one is built.
std::vector<AlignmentHypothesis> CompatibleHypotheses(const CloudFeatures& source, const CloudFeatures& target,
                                                      const std::vector<Correspondence>& matches,
                                                      const CompatibleHypothesesOptions& options,
                                                      const Eigen::Matrix4d* known_answer = nullptr,
                                                      const PointKdTree* target_tree = nullptr);

}  // namespace adpro
