#include "radius_grid.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numeric>

#include "nearest_selection.h"
#include "simd_clones.h"

#if defined(ADPRO_GCC_X86_64)
#include <immintrin.h>
#endif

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

// The compaction below stores whole vectors: outputs need this many slots past the hits.
constexpr std::size_t kAppendSlack = 16;

// Appends the points of one contiguous run of sorted points that lie within sqrt(r2) of
// (qx, qy, qz), in the run's order: index[found..] = order[k], d2[found..] = |p_k - q|^2
// (as ((dx dx + dy dy) + dz dz), one rounding each: every variant gives the same bits).
// Returns the new count of hits. Branch-free: every candidate is written, the count
// advances for hits.
using AppendWithinKernel = std::size_t (*)(const float* x, const float* y, const float* z, const std::uint32_t* order,
                                           std::size_t count, float qx, float qy, float qz, float r2,
                                           std::uint32_t* index, float* d2, std::size_t found);

ADPRO_SIMD_CLONES
std::size_t AppendWithin(const float* __restrict x, const float* __restrict y, const float* __restrict z,
                         const std::uint32_t* __restrict order, std::size_t count, float qx, float qy, float qz,
                         float r2, std::uint32_t* __restrict index, float* __restrict d2, std::size_t found) {
  for (std::size_t k = 0; k < count; ++k) {
    const float dx = x[k] - qx, dy = y[k] - qy, dz = z[k] - qz;
    const float d = dx * dx + dy * dy + dz * dz;
    index[found] = order[k];
    d2[found] = d;
    found += d <= r2 ? 1 : 0;
  }
  return found;
}

#if defined(ADPRO_GCC_X86_64)
// Sixteen candidates at a time, the hits packed into registers (a compress to memory is
// microcoded on some CPUs) and stored whole.
__attribute__((target("avx512f,popcnt")))
std::size_t AppendWithinAvx512(const float* x, const float* y, const float* z, const std::uint32_t* order,
                               std::size_t count, float qx, float qy, float qz, float r2, std::uint32_t* index,
                               float* d2, std::size_t found) {
  const __m512 vx = _mm512_set1_ps(qx), vy = _mm512_set1_ps(qy), vz = _mm512_set1_ps(qz);
  const __m512 limit = _mm512_set1_ps(r2);
  for (std::size_t k = 0; k < count; k += 16) {
    const std::size_t left = count - k;
    const __mmask16 lanes = left >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << left) - 1u);
    const __m512 dx = _mm512_sub_ps(_mm512_maskz_loadu_ps(lanes, x + k), vx);
    const __m512 dy = _mm512_sub_ps(_mm512_maskz_loadu_ps(lanes, y + k), vy);
    const __m512 dz = _mm512_sub_ps(_mm512_maskz_loadu_ps(lanes, z + k), vz);
    const __m512 d = _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy)), _mm512_mul_ps(dz, dz));
    const __mmask16 hits = static_cast<__mmask16>(_mm512_cmp_ps_mask(d, limit, _CMP_LE_OQ) & lanes);
    const __m512i ids = _mm512_maskz_loadu_epi32(lanes, order + k);
    _mm512_storeu_ps(d2 + found, _mm512_maskz_compress_ps(hits, d));
    _mm512_storeu_si512(index + found, _mm512_maskz_compress_epi32(hits, ids));
    found += static_cast<std::size_t>(__builtin_popcount(hits));
  }
  return found;
}
#endif

std::atomic<bool> avx512_disabled{false};

AppendWithinKernel ChosenAppendWithin() {
#if defined(ADPRO_GCC_X86_64)
  static const bool avx512 = __builtin_cpu_supports("avx512f");
  if (avx512 && !avx512_disabled.load(std::memory_order_relaxed)) return AppendWithinAvx512;
#endif
  return AppendWithin;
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

void DisableRadiusGridAvx512(bool disabled) { avx512_disabled.store(disabled); }

void RadiusGrid::Neighbors(const Eigen::Vector3f& query, int max_neighbors, std::vector<Neighbor>* out) const {
  out->clear();
  if (cloud_.empty()) return;
  const AppendWithinKernel append_within = ChosenAppendWithin();
  const Eigen::Vector3i c = Cell(query);
  // The hits in the grid's order, indices and squared distances side by side.
  thread_local std::vector<std::uint32_t> hit_index;
  thread_local std::vector<float> hit_d2;
  std::size_t found = 0;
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
      if (hit_index.size() < found + count + kAppendSlack) {
        hit_index.resize(found + count + kAppendSlack);
        hit_d2.resize(found + count + kAppendSlack);
      }
      found = append_within(xs_.data() + begin, ys_.data() + begin, zs_.data() + begin, order_.data() + begin, count,
                            query.x(), query.y(), query.z(), radius2_, hit_index.data(), hit_d2.data(), found);
    }
  }
  const std::size_t k = static_cast<std::size_t>(std::max(max_neighbors, 0));
  if (k == 0 || found <= k) {
    out->resize(found);
    for (std::size_t i = 0; i < found; ++i) (*out)[i] = {hit_index[i], hit_d2[i]};
    return;
  }
  // The k nearest in the grid's order, ties to the earlier hits (KeepNearest's cut).
  NearestCutFilter filter(FindNearestCut(hit_d2.data(), found, k));
  out->resize(found);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < found; ++i) {
    (*out)[kept] = {hit_index[i], hit_d2[i]};
    kept += filter.Keeps(hit_d2[i]) ? 1 : 0;
  }
  out->resize(k);
}

}  // namespace adpro::internal
