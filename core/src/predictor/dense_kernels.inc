// The dense kernels' one source (the matrix products, the step's attention sums, and the
// element-wise GELU, SiLU and softmax, which at the baseline's 4-wide Eigen packets cost
// ~10% of a step), compiled once per instruction set: dense_baseline.cc, dense_avx2.cc and
// dense_avx512.cc define ADPRO_DENSE_VARIANT and the block shape and are compiled with that
// ISA's -march, -O3, -ffp-contract=fast and -fno-trapping-math; dense.cc chooses one at run
// time. Nothing here may come from a header with inline or template code: the same inline
// function compiled for AVX-512 in one file and for SSE2 in another is one symbol to the
// linker, which keeps either copy (FASTDDS.md, "Eigen, PCL and SIMD"). So no std headers
// and no Eigen; Block and TailBlock have internal linkage.
//
// Every output element is bias + sum_k x[r][k] * wt[k][j] in increasing k, each term one
// multiply-add, wherever row r sits in the batch (dense.h says why). The block shape only
// chooses which elements are computed together, never their arithmetic, so every variant
// and every batch shape gives the same bits per element on a given ISA; the variants with
// FMA (AVX2, AVX-512, aarch64) round once per term, the x86-64 baseline (SSE2, no FMA)
// twice.
#include "dense_variants.h"

#ifndef ADPRO_DENSE_VARIANT
#error "define ADPRO_DENSE_VARIANT (the variant's namespace) before including dense_kernels.inc"
#endif

namespace adpro::predictor_internal::ADPRO_DENSE_VARIANT {
namespace {

constexpr int kBlockRows = ADPRO_DENSE_BLOCK_ROWS;
constexpr int kBlockCols = ADPRO_DENSE_BLOCK_COLS;

// One SIMD register of floats, as GCC's generic vectors (no intrinsics header). The blocks
// name their accumulators as vectors so that they stay in registers across k: as float
// arrays, GCC 12 kept the one-row block's on the stack, reloading, multiply-adding and
// storing them for every k, and a batch-1 step (one row per product at horizon 1) ran at
// the speed of store-to-load forwarding.
constexpr int kVectorFloats = ADPRO_DENSE_VECTOR_FLOATS;
typedef float Vec __attribute__((vector_size(kVectorFloats * sizeof(float))));
// The same for loads and stores at any float's alignment: Eigen aligns a matrix to 16 bytes
// and its rows start wherever their width puts them.
typedef float UnalignedVec
    __attribute__((vector_size(kVectorFloats * sizeof(float)), aligned(alignof(float)), may_alias));
static_assert(kBlockCols % kVectorFloats == 0, "a block is whole vectors wide");

inline Vec Load(const float* p) { return *reinterpret_cast<const UnalignedVec*>(p); }
inline void Store(float* p, Vec v) { *reinterpret_cast<UnalignedVec*>(p) = v; }

// Rows [r0, r0 + R) x columns [j0, j0 + C): R x C / kVectorFloats accumulator registers.
// Each lane is its own element's chain (bias, then acc + x * w per k), the arithmetic of
// the scalar statement it replaces.
template <int R, int C>
inline void Block(const float* __restrict x, int in, const float* __restrict wt, const float* __restrict bias,
                  int out, float* __restrict y, int r0, int j0) {
  constexpr int kVectors = C / kVectorFloats;
  Vec acc[R][kVectors];
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int v = 0; v < kVectors; ++v) acc[r][v] = Load(bias + j0 + v * kVectorFloats);
  }
  for (int k = 0; k < in; ++k) {
    const float* w = wt + static_cast<long>(k) * out + j0;
#pragma GCC unroll 16
    for (int r = 0; r < R; ++r) {
      const float xv = x[static_cast<long>(r0 + r) * in + k];
#pragma GCC unroll 16
      for (int v = 0; v < kVectors; ++v) acc[r][v] += xv * Load(w + v * kVectorFloats);  // one FMA where the ISA has it
    }
  }
#pragma GCC unroll 16
  for (int r = 0; r < R; ++r) {
#pragma GCC unroll 16
    for (int v = 0; v < kVectors; ++v) Store(y + static_cast<long>(r0 + r) * out + j0 + v * kVectorFloats, acc[r][v]);
  }
}

// The columns [j0, out) that do not fill a block (the small heads), same order per element.
// Written like Block, so that every element is its own chain of multiply-adds: a loop that
// summed one element over k would be vectorized as an in-order reduction, whose products
// are rounded before the adds (no FMA).
template <int R>
inline void TailBlock(const float* __restrict x, int in, const float* __restrict wt, const float* __restrict bias,
                      int out, float* __restrict y, int r0, int j0) {
  const int width = out - j0;  // < kBlockCols
  float acc[R][kBlockCols];
  for (int r = 0; r < R; ++r) {
    for (int j = 0; j < width; ++j) acc[r][j] = bias[j0 + j];
  }
  for (int k = 0; k < in; ++k) {
    const float* w = wt + static_cast<long>(k) * out + j0;
    for (int r = 0; r < R; ++r) {
      const float xv = x[static_cast<long>(r0 + r) * in + k];
      for (int j = 0; j < width; ++j) acc[r][j] += xv * w[j];
    }
  }
  for (int r = 0; r < R; ++r) {
    for (int j = 0; j < width; ++j) y[static_cast<long>(r0 + r) * out + j0 + j] = acc[r][j];
  }
}

// exp(x) for finite x: Cephes' polynomial, evaluated as Eigen's pexp_float does (clamped to
// +-88.723, m = floor(x log2(e) + 1/2), r = x - m ln 2 in two parts, 2^m applied in two
// exact factors), in plain arithmetic so that each variant vectorizes it.
inline float Exp(float x) {
  x = x < 88.723f ? x : 88.723f;
  x = x > -88.723f ? x : -88.723f;
  const float t = x * 1.44269504088896341f + 0.5f;
  // floor(t): t rounded to an integer by adding and removing 1.5 * 2^23 (|t| < 129), then
  // one less where that rounded up (floorf would not vectorize at the baseline).
  float m = (t + 12582912.0f) - 12582912.0f;
  m -= m > t ? 1.0f : 0.0f;
  float r = m * -0.693359375f + x;
  r = m * 2.12194440e-4f + r;
  const float r2 = r * r;
  const float r3 = r2 * r;
  float y = 1.9875691500e-4f * r + 1.3981999507e-3f;
  float y1 = 4.1665795894e-2f * r + 1.6666665459e-1f;
  const float y2 = r + 1.0f;
  y = y * r + 8.3334519073e-3f;
  y1 = y1 * r + 5.0000001201e-1f;
  y = y * r3 + y1;
  y = y * r2 + y2;
  const int e = static_cast<int>(m);  // in [-128, 128]
  const int half = e >> 1;
  return y * __builtin_bit_cast(float, (half + 127) << 23) * __builtin_bit_cast(float, (e - half + 127) << 23);
}

// erf(x): the rational approximation of Eigen's generic_fast_erf_float (clamped to +-4).
inline float Erf(float a) {
  float x = a < 4.0f ? a : 4.0f;
  x = x > -4.0f ? x : -4.0f;
  const float x2 = x * x;
  float p = x2 * -2.72614225801306e-10f + 2.77068142495902e-08f;
  p = x2 * p + -2.10102402082508e-06f;
  p = x2 * p + -5.69250639462346e-05f;
  p = x2 * p + -7.34990630326855e-04f;
  p = x2 * p + -2.95459980854025e-03f;
  p = x2 * p + -1.60960333262415e-02f;
  p = x * p;
  float q = x2 * -1.45660718464996e-05f + -2.13374055278905e-04f;
  q = x2 * q + -1.68282697438203e-03f;
  q = x2 * q + -7.37332916720468e-03f;
  q = x2 * q + -1.42647390514189e-02f;
  return p / q;
}

// Sums and maxima over 16 fixed lanes (element i goes to lane i % 16), then the lanes
// pairwise: one order on every variant, and vectorizable without reassociation.
constexpr int kLanes = 16;
inline float LaneTree(float* part) {
  for (int w = kLanes / 2; w >= 1; w /= 2) {
    for (int l = 0; l < w; ++l) part[l] = part[l] + part[l + w];
  }
  return part[0];
}

}  // namespace

#ifdef __FP_FAST_FMAF
const bool kFusesMultiplyAdd = true;
#else
const bool kFusesMultiplyAdd = false;
#endif

void DenseForward(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y) {
  const int full_cols = out - out % kBlockCols;
  for (int j0 = 0; j0 < full_cols; j0 += kBlockCols) {
    int r0 = 0;
    for (; r0 + kBlockRows <= rows; r0 += kBlockRows) Block<kBlockRows, kBlockCols>(x, in, wt, bias, out, y, r0, j0);
    // Two rows share each pass over the weights (a batch of 2, or the rest of a batch of 4n+2
    // and 4n+3): the weights, not the arithmetic, bound a small batch.
    for (; r0 + 2 <= rows; r0 += 2) Block<2, kBlockCols>(x, in, wt, bias, out, y, r0, j0);
    for (; r0 < rows; ++r0) Block<1, kBlockCols>(x, in, wt, bias, out, y, r0, j0);
  }
  if (full_cols < out) {
    int r0 = 0;
    for (; r0 + kBlockRows <= rows; r0 += kBlockRows) TailBlock<kBlockRows>(x, in, wt, bias, out, y, r0, full_cols);
    for (; r0 + 2 <= rows; r0 += 2) TailBlock<2>(x, in, wt, bias, out, y, r0, full_cols);
    for (; r0 < rows; ++r0) TailBlock<1>(x, in, wt, bias, out, y, r0, full_cols);
  }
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

void Gelu(float* __restrict v, long n) {
  for (long i = 0; i < n; ++i) v[i] = 0.5f * v[i] * (1.0f + Erf(v[i] * 0.70710678118654752f));
}

void Silu(float* __restrict v, long n) {
  for (long i = 0; i < n; ++i) v[i] = v[i] / (1.0f + Exp(-v[i]));
}

void Softmax(float* __restrict v, int n) {
  float part[kLanes];
  for (int l = 0; l < kLanes; ++l) part[l] = v[0];
  int i = 0;
  for (; i + kLanes <= n; i += kLanes) {
    for (int l = 0; l < kLanes; ++l) part[l] = v[i + l] > part[l] ? v[i + l] : part[l];
  }
  for (int l = 0; i + l < n; ++l) part[l] = v[i + l] > part[l] ? v[i + l] : part[l];
  float max = part[0];
  for (int l = 1; l < kLanes; ++l) max = part[l] > max ? part[l] : max;
  for (int j = 0; j < n; ++j) v[j] = Exp(v[j] - max);
  for (int l = 0; l < kLanes; ++l) part[l] = 0.0f;
  for (i = 0; i + kLanes <= n; i += kLanes) {
    for (int l = 0; l < kLanes; ++l) part[l] += v[i + l];
  }
  for (int l = 0; i + l < n; ++l) part[l] += v[i + l];
  const float sum = LaneTree(part);
  for (int j = 0; j < n; ++j) v[j] /= sum;
}

}  // namespace adpro::predictor_internal::ADPRO_DENSE_VARIANT
