// The instruction set the predictor's dense kernels run with, chosen at run time.
//
// The predictor library is compiled for the build's baseline target (x86-64: SSE2; aarch64:
// NEON), so a binary runs on any CPU of its architecture. Only the dense kernels (the
// matrix products and the step's attention sums, core/src/predictor/dense_kernels.inc)
// also exist as x86-64-v3 (AVX2 + FMA) and x86-64-v4 (AVX-512) copies; the first call picks
// the best one this CPU and OS support (__builtin_cpu_supports) and every later call, of
// every batch shape, uses that one. docs/predictor.md, "Portability", says which results
// differ between variants.
#pragma once

namespace adpro {

enum class PredictorIsa {
  kBaseline = 0,  // the build's baseline target: x86-64 SSE2 (no FMA), or aarch64 NEON (FMA)
  kAvx2 = 1,      // x86-64-v3: AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE
  kAvx512 = 2,    // x86-64-v4: x86-64-v3 + AVX-512 F, BW, CD, DQ, VL
};

const char* PredictorIsaName(PredictorIsa isa);  // "baseline", "avx2", "avx512"

// Whether this binary holds the variant (the AVX ones only on x86-64) and this CPU runs it.
bool PredictorIsaSupported(PredictorIsa isa);

// The best supported variant: what the predictor uses unless overridden.
PredictorIsa BestPredictorIsa();

// The variant the predictor uses now.
PredictorIsa ActivePredictorIsa();

// Makes every predictor in this process use `isa` (tests and benchmarks compare variants
// with it). Returns false and changes nothing where `isa` is not supported. Call it while no
// Encode or Step runs.
bool OverridePredictorIsa(PredictorIsa isa);

// One variant's kernels, callable directly (tests); predictor_internal's DenseForward,
// QueryKeys, WeightValues, Gelu, Silu and Softmax forward to the active variant's.
struct DenseKernels {
  PredictorIsa isa;
  bool fuses_multiply_add;  // each term is one fused multiply-add (false: a multiply, then an add)
  // y = x W^T + b for row-major x (rows x in) and wt = W^T (in x out) row-major.
  void (*dense_forward)(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y);
  // logits[t] = scale * sum_d q[d] kt[d][t], kt (dims x tokens) with row stride kt_stride.
  void (*query_keys)(const float* q, int dims, const float* kt, int tokens, int kt_stride, float scale,
                     float* logits);
  // out[d] = sum_t w[t] v[t][d], v (tokens x dims) with row stride v_stride.
  void (*weight_values)(const float* w, int tokens, const float* v, int v_stride, int dims, float* out);
  // In place, element-wise: v = 0.5 v (1 + erf(v / sqrt 2)), v = v / (1 + exp(-v)); and the
  // softmax of v[0, n) (max-subtracted). Their exp and erf are Eigen's float
  // approximations, a few ulp from the true functions.
  void (*gelu)(float* v, long n);
  void (*silu)(float* v, long n);
  void (*softmax)(float* v, int n);
};

// The variant's kernels, or nullptr where it is not supported.
const DenseKernels* DenseKernelsFor(PredictorIsa isa);

}  // namespace adpro
