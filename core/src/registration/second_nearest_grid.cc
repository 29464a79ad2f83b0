#include "second_nearest_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace adpro::internal {
namespace {

// The grid holds at most this many cells per point (a wider one is coarsened).
constexpr double kMaxCellsPerPoint = 8.0;

}  // namespace

SecondNearestGrid::SecondNearestGrid(const PointCloud& cloud) {
  if (cloud.size() < 2) return;
  low_ = high_ = cloud.points.front();
  for (const auto& p : cloud.points) {
    if (!p.allFinite()) return;  // no cell holds it
    low_ = low_.cwiseMin(p);
    high_ = high_.cwiseMax(p);
  }
  std::array<double, 3> extent{};
  for (int a = 0; a < 3; ++a) extent[static_cast<std::size_t>(a)] = static_cast<double>(high_[a]) - low_[a];
  std::array<double, 3> sorted = extent;
  std::sort(sorted.begin(), sorted.end());
  const double n = static_cast<double>(cloud.size());
  // About one point per cell on a surface spanning the two larger extents.
  double cell = std::sqrt(sorted[2] * sorted[1] / n);
  if (!(std::isfinite(cell) && cell > 0.0)) cell = sorted[2] / n;  // a line
  if (!(std::isfinite(cell) && cell > 0.0) || !std::isfinite(sorted[2])) return;
  const auto cells_for = [&](double c) {
    double total = 1.0;
    for (double e : extent) total *= std::floor(e / c) + 1.0;
    return total;
  };
  while (cells_for(cell) > kMaxCellsPerPoint * n + 64.0) cell *= 1.5;
  cell_ = static_cast<float>(cell);
  inverse_cell_ = static_cast<float>(1.0 / cell);
  if (!(cell_ > 0.f) || !(inverse_cell_ > 0.f) || !std::isfinite(inverse_cell_)) return;
  for (int a = 0; a < 3; ++a) cells_[a] = CellOf(high_[a] - low_[a]) + 1;
  const std::size_t total = static_cast<std::size_t>(cells_[0]) * static_cast<std::size_t>(cells_[1]) *
                            static_cast<std::size_t>(cells_[2]);
  std::vector<std::uint32_t> cell_of(cloud.size());
  start_.assign(total + 1, 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::size_t c = 0;
    for (int a = 0; a < 3; ++a) {
      const int v = std::min(CellOf(cloud.points[i][a] - low_[a]), cells_[a] - 1);
      c = c * static_cast<std::size_t>(cells_[a]) + static_cast<std::size_t>(v);
    }
    cell_of[i] = static_cast<std::uint32_t>(c);
    ++start_[c + 1];
  }
  std::partial_sum(start_.begin(), start_.end(), start_.begin());
  std::vector<std::uint32_t> next(start_.begin(), start_.end() - 1);
  xs_.resize(cloud.size());
  ys_.resize(cloud.size());
  zs_.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t k = next[cell_of[i]]++;
    xs_[k] = cloud.points[i].x();
    ys_[k] = cloud.points[i].y();
    zs_[k] = cloud.points[i].z();
  }
  ok_ = true;
}

float SecondNearestGrid::SecondNearest(const Eigen::Vector3f& q) const {
  float best1 = std::numeric_limits<float>::infinity(), best2 = best1;
  const int cx = CellOf(q.x() - low_.x()), cy = CellOf(q.y() - low_.y()), cz = CellOf(q.z() - low_.z());
  const auto scan = [&](int x, int y, int z0, int z1) {
    if (x < 0 || y < 0 || x >= cells_[0] || y >= cells_[1]) return;
    z0 = std::max(z0, 0);
    z1 = std::min(z1, cells_[2] - 1);
    if (z0 > z1) return;
    const std::size_t column =
        (static_cast<std::size_t>(x) * static_cast<std::size_t>(cells_[1]) + static_cast<std::size_t>(y)) *
        static_cast<std::size_t>(cells_[2]);
    const std::uint32_t end = start_[column + static_cast<std::size_t>(z1) + 1];
    for (std::uint32_t k = start_[column + static_cast<std::size_t>(z0)]; k < end; ++k) {
      const float dx = q.x() - xs_[k], dy = q.y() - ys_[k], dz = q.z() - zs_[k];
      float d = dx * dx;
      d += dy * dy;
      d += dz * dz;
      if (d < best2) {
        best2 = d < best1 ? best1 : d;
        best1 = std::min(best1, d);
      }
    }
  };
  // Shell k: the cells k steps away (Chebyshev). After shells 0..k every other point lies
  // at least k cells away (less a margin for the rounding of a point at a cell's face).
  for (int k = 1;; ++k) {
    for (int x = cx - k; x <= cx + k; ++x) {
      for (int y = cy - k; y <= cy + k; ++y) {
        if (k == 1 || x == cx - k || x == cx + k || y == cy - k || y == cy + k) {
          scan(x, y, cz - k, cz + k);
        } else {
          scan(x, y, cz - k, cz - k);
          scan(x, y, cz + k, cz + k);
        }
      }
    }
    const double reach = (static_cast<double>(k) - 1e-3) * cell_;
    if (reach * reach > static_cast<double>(best2)) break;
    if (cx - k <= 0 && cy - k <= 0 && cz - k <= 0 && cx + k >= cells_[0] - 1 && cy + k >= cells_[1] - 1 &&
        cz + k >= cells_[2] - 1) {
      break;  // every cell read
    }
  }
  return best2;
}

int SecondNearestGrid::CellOf(float offset) const {
  return static_cast<int>(std::clamp(std::floor(offset * inverse_cell_), -1.0e8f, 1.0e8f));
}

}  // namespace adpro::internal
