// internal: the screening pass of MutualFeatureMatches. Squared distances written as
// |q|^2 + |t|^2 - 2 q.t cost one fused multiply-add per dimension instead of a subtract, a
// multiply and an add, so every query's candidates are found at about half of the exact
// kernel's cost. Their rounding differs from the exact kernel's, by at most
// ScreeningErrorBound; the matching then recomputes exactly only the pairs within that bound
// of a row's or a column's minimum, so its matches are the exhaustive search's, bit for bit.
#pragma once

namespace adpro::internal {

// Queries per ScreenRows call (it reads exactly this many query pointers).
constexpr int kScreenQueries = 8;
// NearBlocks' block of targets.
constexpr int kNearBlock = 16;

// For each of kScreenQueries queries q (`dims` floats, squared norm query_norms[q]) and each
// t < stride (a multiple of 32), with the screened distance f = query_norms[q] +
// target_norms[t] - 2 q.t and its error bound e = relative_error (query_norms[q] +
// target_norms[t]): out[q][t] = f - e, a lower bound of the exact distance, and
// row_upper_minima[q] = min_t (f + e), an upper bound of the row's exact minimum. The
// targets are dimension-major (targets[k * stride + t]); padding targets get target_norms =
// +inf, so they screen as +inf and never set a minimum.
struct ScreenKernels {
  void (*screen_rows)(const float* targets, const float* target_norms, int dims, int stride,
                      const float* const* queries, const float* query_norms, float relative_error, float* const* out,
                      float* row_upper_minima);
  // Writes the first target of every block of kNearBlock targets that holds a t with
  // row[t] <= row_limit or row[t] <= column_limit[t] into `blocks`; returns their count.
  // `padded`: a multiple of kNearBlock.
  int (*near_blocks)(const float* row, const float* column_limit, float row_limit, int padded, int* blocks);
};

// The widest kernels this CPU runs (AVX-512 + FMA unless `allow_avx512` is false, AVX2 +
// FMA, or portable loops).
ScreenKernels ChosenScreenKernels(bool allow_avx512);

// c with |screened - exact| <= c (|q|^2 + |t|^2) for one pair. The screened value's rounding
// error is at most (dims + 4) u (|q|^2 + |t|^2) and the exact kernel's at most (dims + 2) u
// |q - t|^2 <= 2 (dims + 2) u (|q|^2 + |t|^2) (u = 2^-24; the dot product's error is at most
// dims u sum |q_k t_k| <= dims u (|q|^2 + |t|^2) / 2); this is twice their sum, which also
// covers the few roundings of forming the bounds themselves.
constexpr float ScreeningRelativeError(int dims) { return static_cast<float>(6 * dims + 16) * 0x1p-24f; }

}  // namespace adpro::internal
