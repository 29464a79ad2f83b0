// internal: which distance kernel MutualFeatureMatches runs. Every variant gives the same
// bits; tests switch the AVX-512 one off to check that against the portable one.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "adpro/registration/feature_matching.h"

namespace adpro::internal {

// True when the matching runs its AVX-512 kernel (the CPU and OS have AVX-512F and no test
// has switched it off).
bool MatchingUsesAvx512();
// Tests only: true makes MutualFeatureMatches run the portable kernel; false restores the
// default choice.
void DisableMatchingAvx512(bool disabled);
// The squared distances of `query` to every column of `targets` (kFpfhDimension rows), as
// the chosen kernel computes them for MutualFeatureMatches.
std::vector<float> MatchingDistances(const Eigen::MatrixXf& targets, const Eigen::VectorXf& query);
// MutualFeatureMatches without the screening: every pair through the exact kernel (its
// definition, for tests).
std::vector<Correspondence> ExhaustiveMutualFeatureMatches(const CloudFeatures& source, const CloudFeatures& target,
                                                           int threads);

}  // namespace adpro::internal
