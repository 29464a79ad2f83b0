#include "radius_grid.h"

#include <algorithm>
#include <cmath>
#include <numeric>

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
  sorted_points_.resize(cloud.size());
  for (std::size_t k = 0; k < order_.size(); ++k) sorted_points_[k] = cloud.points[order_[k]];
  cells_.reserve(cloud.size());
  for (std::uint32_t begin = 0; begin < order_.size();) {
    std::uint32_t end = begin + 1;
    while (end < order_.size() && keys[order_[end]] == keys[order_[begin]]) ++end;
    cells_.emplace(keys[order_[begin]], std::make_pair(begin, end));
    begin = end;
  }
}

void RadiusGrid::Neighbors(const Eigen::Vector3f& query, int max_neighbors, std::vector<Neighbor>* out) const {
  out->clear();
  if (cloud_.empty()) return;
  const Eigen::Vector3i c = Cell(query);
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        const auto it = cells_.find(Key(c.x() + dx, c.y() + dy, c.z() + dz));
        if (it == cells_.end()) continue;
        for (std::uint32_t k = it->second.first; k < it->second.second; ++k) {
          const float d2 = (sorted_points_[k] - query).squaredNorm();
          if (d2 <= radius2_) out->push_back({order_[k], d2});
        }
      }
    }
  }
  if (max_neighbors > 0 && out->size() > static_cast<std::size_t>(max_neighbors)) {
    std::nth_element(out->begin(), out->begin() + max_neighbors, out->end(),
                     [](const Neighbor& a, const Neighbor& b) { return a.squared_distance < b.squared_distance; });
    out->resize(static_cast<std::size_t>(max_neighbors));
  }
}

}  // namespace adpro::internal
