#include "dense.h"

#include <algorithm>

namespace adpro::predictor_internal {
namespace {

constexpr int kBlockRows = 4;
constexpr int kBlockCols = 64;  // 4 AVX-512 registers of 16 floats per row

// Rows [r0, r0 + R) x columns [j0, j0 + C): accumulators stay in registers across k.
template <int R, int C>
inline void Block(const float* __restrict x, int in, const float* __restrict wt, const float* __restrict bias,
                  int out, float* __restrict y, int r0, int j0) {
  float acc[R][C];
  for (int r = 0; r < R; ++r) {
    for (int j = 0; j < C; ++j) acc[r][j] = bias[j0 + j];
  }
  for (int k = 0; k < in; ++k) {
    const float* w = wt + static_cast<long>(k) * out + j0;
    for (int r = 0; r < R; ++r) {
      const float xv = x[static_cast<long>(r0 + r) * in + k];
      for (int j = 0; j < C; ++j) acc[r][j] += xv * w[j];  // contracted to FMA (-ffp-contract=fast)
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int j = 0; j < C; ++j) y[static_cast<long>(r0 + r) * out + j0 + j] = acc[r][j];
  }
}

// Columns that do not fill a block (the small heads): one column at a time, same order.
inline void Column(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y, int j) {
  for (int r = 0; r < rows; ++r) {
    float acc = bias[j];
    for (int k = 0; k < in; ++k) acc += x[static_cast<long>(r) * in + k] * wt[static_cast<long>(k) * out + j];
    y[static_cast<long>(r) * out + j] = acc;
  }
}

}  // namespace

void DenseForward(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y) {
  const int full_cols = out - out % kBlockCols;
  for (int j0 = 0; j0 < full_cols; j0 += kBlockCols) {
    int r0 = 0;
    for (; r0 + kBlockRows <= rows; r0 += kBlockRows) Block<kBlockRows, kBlockCols>(x, in, wt, bias, out, y, r0, j0);
    for (; r0 < rows; ++r0) Block<1, kBlockCols>(x, in, wt, bias, out, y, r0, j0);
  }
  for (int j = full_cols; j < out; ++j) Column(x, rows, in, wt, bias, out, y, j);
}

void QueryKeys(const float* __restrict q, int dims, const float* __restrict kt, int tokens, int kt_stride, float scale,
               float* __restrict logits) {
  for (int t = 0; t < tokens; ++t) logits[t] = 0.0f;
  for (int d = 0; d < dims; ++d) {
    const float qd = q[d];
    const float* row = kt + static_cast<long>(d) * kt_stride;
    for (int t = 0; t < tokens; ++t) logits[t] += qd * row[t];
  }
  for (int t = 0; t < tokens; ++t) logits[t] *= scale;
}

void WeightValues(const float* __restrict w, int tokens, const float* __restrict v, int v_stride, int dims,
                  float* __restrict out) {
  for (int d = 0; d < dims; ++d) out[d] = 0.0f;
  for (int t = 0; t < tokens; ++t) {
    const float wt = w[t];
    const float* row = v + static_cast<long>(t) * v_stride;
    for (int d = 0; d < dims; ++d) out[d] += wt * row[d];
  }
}

}  // namespace adpro::predictor_internal
