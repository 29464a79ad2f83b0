#include "point_groups.h"

#include <algorithm>
#include <cstring>
#include <numeric>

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

namespace {

// How many of the n keys are <= t: a compare-and-add loop that vectorizes.
std::size_t CountAtMost(const std::uint32_t* keys, std::size_t n, std::uint32_t t) {
  std::size_t count = 0;
  for (std::size_t i = 0; i < n; ++i) count += keys[i] <= t ? 1u : 0u;
  return count;
}

// The k-th smallest (1-based) of n keys, 1 <= k <= n: the least t with at least k keys <= t,
// by bisection over the key range. 32 vectorized counts instead of a selection whose
// comparisons mispredict half the time.
std::uint32_t KthSmallest(const std::uint32_t* keys, std::size_t n, std::size_t k) {
  std::uint32_t lo = keys[0], hi = keys[0];
  for (std::size_t i = 1; i < n; ++i) {
    lo = std::min(lo, keys[i]);
    hi = std::max(hi, keys[i]);
  }
  while (lo < hi) {  // invariant: the answer is in [lo, hi]
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (CountAtMost(keys, n, mid) >= k) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  return lo;
}

}  // namespace

PointGroups GroupPoints(const std::vector<Eigen::Vector3f>& points, int groups, int k, float local_scale) {
  const std::size_t n = points.size();
  PointGroups out;
  out.centers.resize(groups, 3);
  out.local.resize(static_cast<Eigen::Index>(groups) * k, 3);
  std::vector<std::int32_t> order(n);
  // The squared distances' bit patterns: for floats >= +0 (sums of squares; +inf included)
  // they order as the floats do, and equal floats have equal bits.
  std::vector<std::uint32_t> keys(n);
  for (int g = 0; g < groups; ++g) {
    const Eigen::Vector3f& c = points[static_cast<std::size_t>(g)];
    for (int a = 0; a < 3; ++a) out.centers(g, a) = c[a];
    for (std::size_t i = 0; i < n; ++i) {
      const float d = SquaredDistance(c, points[i]);
      std::memcpy(&keys[i], &d, sizeof d);
    }
    // (distance, index) is a strict total order, so the k nearest are unique: the points
    // nearer than the k-th smallest distance, then those at it in index order. They are
    // kept in index order: the PointNet pools them with a max, which no order changes.
    if (static_cast<std::size_t>(k) < n) {
      const std::uint32_t kth = KthSmallest(keys.data(), n, static_cast<std::size_t>(k));
      // kth > 0 whenever fewer than k keys are 0, so kth - 1 does not wrap.
      const std::size_t less = kth > 0 ? CountAtMost(keys.data(), n, kth - 1) : 0;
      const std::size_t ties_kept = static_cast<std::size_t>(k) - less;
      std::size_t kept = 0, at_kth = 0;
      for (std::size_t i = 0; i < n; ++i) {
        if (keys[i] < kth || (keys[i] == kth && at_kth++ < ties_kept)) order[kept++] = static_cast<std::int32_t>(i);
      }
    } else {
      std::iota(order.begin(), order.end(), 0);
    }
    for (int j = 0; j < k; ++j) {
      // Component by component: Eigen's 3-float expressions under AVX-512 trip GCC 12's
      // -Warray-bounds, and scalar code keeps the arithmetic order explicit.
      const Eigen::Vector3f& p = points[static_cast<std::size_t>(order[static_cast<std::size_t>(j)])];
      const Eigen::Index row = static_cast<Eigen::Index>(g) * k + j;
      for (int a = 0; a < 3; ++a) out.local(row, a) = (p[a] - c[a]) * local_scale;
    }
  }
  return out;
}

}  // namespace adpro::predictor_internal
