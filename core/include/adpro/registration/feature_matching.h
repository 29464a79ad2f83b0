// Correspondences for FGR (ALGORITHMS.md §1.3): mutual nearest neighbours in FPFH space,
// then the tuple test that keeps triples whose edge lengths agree in both clouds.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "adpro/registration/features.h"

namespace adpro {

struct Correspondence {
  std::uint32_t source = 0;  // index into the source cloud
  std::uint32_t target = 0;  // index into the target cloud
};

// Pairs (s, t) where t is the nearest target feature of s AND s the nearest source feature
// of t (exact search, ties to the lower index; points without a valid feature take no
// part). Every pair is screened in one pass that gives both directions, with bounds on its
// exact distance, and only the pairs that can be a row's or a column's minimum are computed
// exactly: the matches of a brute-force search at about half its arithmetic (on 4096 x 4096
// FPFH features at 2 threads ~6 ms, against 14-15 ms for the exact tiled kernel alone and
// ~60 ms for a 33-D kd-tree; docs/registration.md).
std::vector<Correspondence> MutualFeatureMatches(const CloudFeatures& source,
                                                 const CloudFeatures& target, int threads);

struct TupleTestOptions {
  double tuple_scale = 0.95;          // tau: tau * l_s < l_t < l_s / tau on all three edges
  int maximum_tuple_count = 1000;     // stop after this many accepted tuples
  int trials_per_match = 100;         // 100 * |matches| random draws at most
  std::uint64_t seed = 1;
};

// Draws triples of matches uniformly with replacement (a repeated index has a zero edge and
// fails); each accepted triple contributes its 3 pairs (duplicates weight them).
std::vector<Correspondence> TupleTest(const std::vector<Correspondence>& matches,
                                      const PointCloud& source, const PointCloud& target,
                                      const TupleTestOptions& options);

}  // namespace adpro
