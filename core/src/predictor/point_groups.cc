#include "point_groups.h"

#include <numeric>

#include "cloud/nearest_cut.h"

namespace adpro::predictor_internal {
namespace {

// (dx*dx + dy*dy) + dz*dz, as torch evaluates d[...,0]*d[...,0] + d[...,1]*d[...,1] + ...
inline float SquaredDistance(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const float dx = a.x() - b.x();
  const float dy = a.y() - b.y();
  const float dz = a.z() - b.z();
  const float xy = dx * dx + dy * dy;
  return xy + dz * dz;
}

}  // namespace

std::vector<Eigen::Vector3f> NormalizeToWorkspace(const PointCloud& cloud, const WorkspaceBounds& bounds) {
  Eigen::Vector3f lo, span;
  for (int k = 0; k < 3; ++k) {
    lo[k] = static_cast<float>(bounds.min_m[k]);
    span[k] = static_cast<float>(bounds.max_m[k]) - lo[k];
  }
  std::vector<Eigen::Vector3f> out(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) out[i][k] = 2.0f * (cloud.points[i][k] - lo[k]) / span[k] - 1.0f;
  }
  return out;
}

void GroupOne(const std::vector<Eigen::Vector3f>& points, int g, int k, float local_scale, float* local_rows,
              GroupScratch* scratch) {
  const std::size_t n = points.size();
  std::vector<std::int32_t>& order = scratch->order;
  std::vector<float>& d = scratch->d;
  order.resize(n);
  d.resize(n);
  const Eigen::Vector3f& c = points[static_cast<std::size_t>(g)];
  for (std::size_t i = 0; i < n; ++i) d[i] = SquaredDistance(c, points[i]);
  // (distance, index) is a strict total order, so the k nearest are unique: the points
  // nearer than the k-th smallest distance, then those at it in index order (the
  // registration's cut, ties to the earlier entries). They are kept in index order: the
  // PointNet pools them with a max, which no order changes.
  if (static_cast<std::size_t>(k) < n) {
    internal::NearestCutFilter filter(internal::FindNearestCut(d.data(), n, static_cast<std::size_t>(k)));
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (filter.Keeps(d[i])) order[kept++] = static_cast<std::int32_t>(i);
    }
  } else {
    std::iota(order.begin(), order.end(), 0);
  }
  for (int j = 0; j < k; ++j) {
    // Component by component: Eigen's 3-float expressions under AVX-512 trip GCC 12's
    // -Warray-bounds, and scalar code keeps the arithmetic order explicit.
    const Eigen::Vector3f& p = points[static_cast<std::size_t>(order[static_cast<std::size_t>(j)])];
    for (int a = 0; a < 3; ++a) local_rows[3 * j + a] = (p[a] - c[a]) * local_scale;
  }
}

}  // namespace adpro::predictor_internal
