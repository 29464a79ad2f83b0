// Point tokens' grouping: workspace normalization and the k nearest neighbours of each
// group center, bit-for-bit as train/adp/model.py computes them (float32, the same operation
// order, no fused multiply-add: this file is compiled with -ffp-contract=off) so that the
// same points are chosen on both sides.
//
// The centers are the cloud's first G points. The pipeline hands the predictor a seeded
// random subsample, so these are a random, density-weighted choice: they land on the
// objects, where farthest point sampling spread them over the empty table.
#pragma once
#include <cstdint>
#include <vector>

#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/action_normalization.h"

namespace adpro::predictor_internal {

// 2 (p - min) / (max - min) - 1 per axis, in float, not clamped.
std::vector<Eigen::Vector3f> NormalizeToWorkspace(const PointCloud& cloud, const WorkspaceBounds& bounds);

// A caller's buffers for GroupOne (reused across groups).
struct GroupScratch {
  std::vector<std::int32_t> order;
  std::vector<float> d;
};

// Group g: the centre is points[g]; its k nearest points (ties to the lower index) written
// to local_rows[0, 3k) as (neighbour - centre) * local_scale, row-major, in the points'
// order: the PointNet max-pools a group, so its order changes nothing downstream (model.py's
// topk gives them nearest first). Groups are independent, so the encode splits them over
// threads. Requires points.size() > g and >= k.
void GroupOne(const std::vector<Eigen::Vector3f>& points, int g, int k, float local_scale, float* local_rows,
              GroupScratch* scratch);

}  // namespace adpro::predictor_internal
