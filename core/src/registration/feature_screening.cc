#include "feature_screening.h"

#include <cstring>

#include "simd_clones.h"

#if defined(ADPRO_GCC_X86_64)
#include <immintrin.h>
#endif

namespace adpro::internal {
namespace {

// Tiles of two vectors of targets x Queries queries, their sums in registers across all
// dimensions (as the exact kernel in feature_matching.cc); the norms and the row minima are
// applied as each tile is stored. No Eigen in here: code compiled for several SIMD widths
// in one binary must include no inline Eigen (FASTDDS.md, "Eigen, PCL and SIMD"). This file
// is built with -ffp-contract=fast: each term is one FMA where the ISA has it; its rounding
// is bounded, not matched (feature_screening.h).
template <typename Vector, int Queries>
__attribute__((always_inline)) inline void ScreenTiles(const float* targets, const float* target_norms, int dims,
                                                       int stride, const float* const* queries,
                                                       const float* query_norms, float relative_error,
                                                       float* const* out, float* row_upper_minima) {
  constexpr int kLanes = static_cast<int>(sizeof(Vector) / sizeof(float));
  static_assert(kScreenQueries % Queries == 0, "a call covers kScreenQueries queries in whole groups");
  for (int group = 0; group < kScreenQueries; group += Queries) {
    Vector minimum[Queries];
    for (int q = 0; q < Queries; ++q) minimum[q] = Vector{} + __builtin_inff();
    for (int t0 = 0; t0 < stride; t0 += 2 * kLanes) {
      Vector lo_sum[Queries] = {};
      Vector hi_sum[Queries] = {};
      const float* row = targets + t0;
      for (int k = 0; k < dims; ++k, row += stride) {
        Vector lo, hi;
        std::memcpy(&lo, row, sizeof lo);
        std::memcpy(&hi, row + kLanes, sizeof hi);
        for (int q = 0; q < Queries; ++q) {
          const float x = queries[group + q][k];
          lo_sum[q] += lo * x;
          hi_sum[q] += hi * x;
        }
      }
      Vector lo_norm, hi_norm;
      std::memcpy(&lo_norm, target_norms + t0, sizeof lo_norm);
      std::memcpy(&hi_norm, target_norms + t0 + kLanes, sizeof hi_norm);
      for (int q = 0; q < Queries; ++q) {
        // Two vectors of targets: their norm sums, screened distances, lower and upper bounds.
        const float norm = query_norms[group + q];
        const Vector sum_a = lo_norm + norm, sum_b = hi_norm + norm;
        const Vector f_a = sum_a - 2.f * lo_sum[q], f_b = sum_b - 2.f * hi_sum[q];
        const Vector lower_a = f_a - relative_error * sum_a, lower_b = f_b - relative_error * sum_b;
        const Vector upper_a = f_a + relative_error * sum_a, upper_b = f_b + relative_error * sum_b;
        minimum[q] = upper_a < minimum[q] ? upper_a : minimum[q];
        minimum[q] = upper_b < minimum[q] ? upper_b : minimum[q];
        std::memcpy(out[group + q] + t0, &lower_a, sizeof lower_a);
        std::memcpy(out[group + q] + t0 + kLanes, &lower_b, sizeof lower_b);
      }
    }
    for (int q = 0; q < Queries; ++q) {
      float m = minimum[q][0];
      for (int l = 1; l < kLanes; ++l) m = minimum[q][l] < m ? minimum[q][l] : m;
      row_upper_minima[group + q] = m;
    }
  }
}

typedef float Float32x8 __attribute__((vector_size(32)));

__attribute__((optimize("O3"))) void ScreenRowsPortable(const float* targets, const float* target_norms, int dims,
                                                        int stride, const float* const* queries,
                                                        const float* query_norms, float relative_error,
                                                        float* const* out, float* row_upper_minima) {
  ScreenTiles<Float32x8, 4>(targets, target_norms, dims, stride, queries, query_norms, relative_error, out,
                            row_upper_minima);
}

int NearBlocksPortable(const float* row, const float* column_limit, float row_limit, int padded, int* blocks) {
  int found = 0;
  for (int t0 = 0; t0 < padded; t0 += kNearBlock) {
    bool near = false;
    for (int j = 0; j < kNearBlock && !near; ++j) {
      near = row[t0 + j] <= row_limit || row[t0 + j] <= column_limit[t0 + j];
    }
    if (near) blocks[found++] = t0;
  }
  return found;
}

#if defined(ADPRO_GCC_X86_64)
// 16 YMM registers: 4 queries x 2 vectors of sums and of minima, two of targets.
__attribute__((target("avx2,fma"), optimize("O3"))) void ScreenRowsAvx2(const float* targets,
                                                                       const float* target_norms, int dims,
                                                                       int stride, const float* const* queries,
                                                                       const float* query_norms,
                                                                       float relative_error, float* const* out,
                                                                       float* row_upper_minima) {
  ScreenTiles<Float32x8, 4>(targets, target_norms, dims, stride, queries, query_norms, relative_error, out,
                            row_upper_minima);
}

__attribute__((target("avx2"))) int NearBlocksAvx2(const float* row, const float* column_limit, float row_limit,
                                                   int padded, int* blocks) {
  const __m256 limit = _mm256_set1_ps(row_limit);
  int found = 0;
  for (int t0 = 0; t0 < padded; t0 += kNearBlock) {
    const __m256 a = _mm256_loadu_ps(row + t0);
    const __m256 b = _mm256_loadu_ps(row + t0 + 8);
    const __m256 near = _mm256_or_ps(
        _mm256_or_ps(_mm256_cmp_ps(a, limit, _CMP_LE_OQ), _mm256_cmp_ps(a, _mm256_loadu_ps(column_limit + t0), _CMP_LE_OQ)),
        _mm256_or_ps(_mm256_cmp_ps(b, limit, _CMP_LE_OQ),
                     _mm256_cmp_ps(b, _mm256_loadu_ps(column_limit + t0 + 8), _CMP_LE_OQ)));
    blocks[found] = t0;
    found += _mm256_movemask_ps(near) != 0 ? 1 : 0;
  }
  return found;
}

typedef float Float32x16 __attribute__((vector_size(64)));
// 32 ZMM registers: 8 queries x 2 vectors of sums, 8 of minima, two of targets.
__attribute__((target("avx512f,fma"), optimize("O3"))) void ScreenRowsAvx512(const float* targets,
                                                                            const float* target_norms, int dims,
                                                                            int stride, const float* const* queries,
                                                                            const float* query_norms,
                                                                            float relative_error, float* const* out,
                                                                            float* row_upper_minima) {
  ScreenTiles<Float32x16, 8>(targets, target_norms, dims, stride, queries, query_norms, relative_error, out,
                             row_upper_minima);
}

__attribute__((target("avx512f"))) int NearBlocksAvx512(const float* row, const float* column_limit,
                                                        float row_limit, int padded, int* blocks) {
  static_assert(kNearBlock == 16, "one ZMM register per block");
  const __m512 limit = _mm512_set1_ps(row_limit);
  int found = 0;
  for (int t0 = 0; t0 < padded; t0 += kNearBlock) {
    const __m512 a = _mm512_loadu_ps(row + t0);
    const __mmask16 near = _mm512_cmp_ps_mask(a, limit, _CMP_LE_OQ) |
                           _mm512_cmp_ps_mask(a, _mm512_loadu_ps(column_limit + t0), _CMP_LE_OQ);
    blocks[found] = t0;
    found += near != 0 ? 1 : 0;
  }
  return found;
}
#endif

}  // namespace

ScreenKernels ChosenScreenKernels(bool allow_avx512) {
#if defined(ADPRO_GCC_X86_64)
  if (allow_avx512 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("fma")) {
    return {ScreenRowsAvx512, NearBlocksAvx512};
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return {ScreenRowsAvx2, NearBlocksAvx2};
#else
  (void)allow_avx512;
#endif
  return {ScreenRowsPortable, NearBlocksPortable};
}

}  // namespace adpro::internal
