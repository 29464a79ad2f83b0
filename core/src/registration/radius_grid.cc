#include "radius_grid.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "nearest_selection.h"
#include "simd_clones.h"

namespace adpro::internal {

// 21 bits per axis: grids up to two million cells wide, far beyond any cloud and radius
// the feature code derives (a cloud's diagonal over its point spacing).
std::int64_t RadiusGrid::Key(int x, int y, int z) const {
  constexpr std::int64_t kMask = (std::int64_t{1} << 21) - 1;
  return ((static_cast<std::int64_t>(x) & kMask) << 42) | ((static_cast<std::int64_t>(y) & kMask) << 21) |
         (static_cast<std::int64_t>(z) & kMask);
}

Eigen::Vector3i RadiusGrid::Cell(const Eigen::Vector3f& p) const {
  return ((p - origin_) * inverse_cell_).array().floor().cast<int>();
}

namespace {

// d2[k] = |p_k - query|^2 over one contiguous run of sorted points; vectorized.
ADPRO_SIMD_CLONES
void RunDistances(const float* __restrict x, const float* __restrict y, const float* __restrict z, std::size_t count,
                  float qx, float qy, float qz, float* __restrict d2) {
  for (std::size_t k = 0; k < count; ++k) {
    const float dx = x[k] - qx, dy = y[k] - qy, dz = z[k] - qz;
    d2[k] = dx * dx + dy * dy + dz * dz;
  }
}

}  // namespace

RadiusGrid::RadiusGrid(const PointCloud& cloud, double radius)
    : cloud_(cloud),
      radius2_(static_cast<float>(radius * radius)),
      inverse_cell_(static_cast<float>(1.0 / radius)),
      origin_(Eigen::Vector3f::Zero()) {
  if (cloud.empty()) return;
  origin_ = cloud.points.front();
  for (const auto& p : cloud.points) origin_ = origin_.cwiseMin(p);
  std::vector<std::int64_t> keys(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3i c = Cell(cloud.points[i]);
    keys[i] = Key(c.x(), c.y(), c.z());
  }
  order_.resize(cloud.size());
  std::iota(order_.begin(), order_.end(), 0u);
  std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) { return keys[a] < keys[b]; });
  xs_.resize(cloud.size());
  ys_.resize(cloud.size());
  zs_.resize(cloud.size());
  for (std::size_t k = 0; k < order_.size(); ++k) {
    const Eigen::Vector3f& p = cloud.points[order_[k]];
    xs_[k] = p.x();
    ys_[k] = p.y();
    zs_[k] = p.z();
    if (k == 0 || keys[order_[k]] != keys[order_[k - 1]]) {
      cell_keys_.push_back(keys[order_[k]]);
      cell_start_.push_back(static_cast<std::uint32_t>(k));
    }
  }
  cell_start_.push_back(static_cast<std::uint32_t>(order_.size()));
}

void RadiusGrid::Neighbors(const Eigen::Vector3f& query, int max_neighbors, std::vector<Neighbor>* out) const {
  out->clear();
  if (cloud_.empty()) return;
  const Eigen::Vector3i c = Cell(query);
  thread_local std::vector<float> d2;
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      // Cells below the origin hold no point (and their keys would wrap).
      if (c.x() + dx < 0 || c.y() + dy < 0 || c.z() + 1 < 0) continue;
      const std::int64_t first_key = Key(c.x() + dx, c.y() + dy, std::max(c.z() - 1, 0));
      const std::int64_t last_key = Key(c.x() + dx, c.y() + dy, c.z() + 1);
      const auto lo = std::lower_bound(cell_keys_.begin(), cell_keys_.end(), first_key);
      const auto hi = std::upper_bound(lo, cell_keys_.end(), last_key);
      if (lo == hi) continue;
      const std::size_t begin = cell_start_[static_cast<std::size_t>(lo - cell_keys_.begin())];
      const std::size_t end = cell_start_[static_cast<std::size_t>(hi - cell_keys_.begin())];
      const std::size_t count = end - begin;
      if (d2.size() < count) d2.resize(count);
      RunDistances(xs_.data() + begin, ys_.data() + begin, zs_.data() + begin, count, query.x(), query.y(), query.z(),
                   d2.data());
      // Branch-free compaction: every candidate is written, the count advances for hits.
      std::size_t found = out->size();
      out->resize(found + count);
      Neighbor* slots = out->data();
      for (std::size_t k = 0; k < count; ++k) {
        slots[found] = {order_[begin + k], d2[k]};
        found += d2[k] <= radius2_ ? 1 : 0;
      }
      out->resize(found);
    }
  }
  if (max_neighbors > 0) KeepNearest(out, static_cast<std::size_t>(max_neighbors));
}

}  // namespace adpro::internal
