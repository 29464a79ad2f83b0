// internal: fitness and inlier RMSE of an alignment against a prebuilt target kd-tree
// (the public ScoreAlignment builds the tree itself).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"
#include "adpro/cloud/kdtree.h"

namespace adpro::internal {

// `hints`, when not empty, holds per source point a target point near where it lands (or
// kNoHint): it only bounds each search, so the score is the same (PointKdTree::Nearest1Within).
inline constexpr std::uint32_t kNoHint = UINT32_MAX;
void ScoreWithTree(const PointCloud& source, const PointKdTree& target_tree,
                   const Eigen::Matrix4d& target_T_source, double inlier_distance_m, double* fitness,
                   double* inlier_rmse_m, const std::vector<std::uint32_t>& hints = {});

}  // namespace adpro::internal
