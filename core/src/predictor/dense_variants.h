// The per-ISA copies of the dense kernels (dense_kernels.inc), one namespace each.
// Declarations only: this header is included by files compiled for different instruction
// sets, so it must hold no inline code and include nothing.
#pragma once

#define ADPRO_DECLARE_DENSE_VARIANT(ns)                                                                       \
  namespace adpro::predictor_internal::ns {                                                                   \
  extern const bool kFusesMultiplyAdd;                                                                        \
  void DenseForward(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y); \
  void QueryKeys(const float* q, int dims, const float* kt, int tokens, int kt_stride, float scale,           \
                 float* logits);                                                                              \
  void WeightValues(const float* w, int tokens, const float* v, int v_stride, int dims, float* out);          \
  void Gelu(float* v, long n);                                                                                \
  void Silu(float* v, long n);                                                                                \
  void Softmax(float* v, int n);                                                                              \
  }

ADPRO_DECLARE_DENSE_VARIANT(baseline)
#if defined(__x86_64__)
ADPRO_DECLARE_DENSE_VARIANT(avx2)
ADPRO_DECLARE_DENSE_VARIANT(avx512)
#endif
