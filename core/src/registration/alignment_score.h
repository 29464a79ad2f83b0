// internal: fitness and inlier RMSE of an alignment against a prebuilt target kd-tree
// (the public ScoreAlignment builds the tree itself).
#pragma once

#include <Eigen/Core>

#include "adpro/cloud/point_cloud.h"
#include "adpro/cloud/kdtree.h"

namespace adpro::internal {

void ScoreWithTree(const PointCloud& source, const PointKdTree& target_tree,
                   const Eigen::Matrix4d& target_T_source, double inlier_distance_m, double* fitness,
                   double* inlier_rmse_m);

}  // namespace adpro::internal
