// Run-time choice of the dense kernels' instruction set (adpro/predictor/isa.h). This file
// is compiled for the baseline target like the rest of the predictor; the variants live in
// dense_baseline.cc, dense_avx2.cc and dense_avx512.cc.
#include "dense.h"

#include <atomic>
#include <initializer_list>

#include "adpro/predictor/isa.h"
#include "dense_variants.h"

namespace adpro {
namespace {

namespace pi = predictor_internal;

#define ADPRO_DENSE_KERNELS(isa, ns) \
  DenseKernels {                                                                                             \
    isa, pi::ns::kFusesMultiplyAdd, pi::ns::DenseForward, pi::ns::QueryKeys, pi::ns::WeightValues, pi::ns::Gelu, \
        pi::ns::Silu, pi::ns::Softmax                                                                        \
  }

// Function-local statics: the tables are initialized at run time (kFusesMultiplyAdd lives in
// another file), and a predictor may be used from another file's static initializer.
const DenseKernels& Baseline() {
  static const DenseKernels kernels = ADPRO_DENSE_KERNELS(PredictorIsa::kBaseline, baseline);
  return kernels;
}
#if defined(__x86_64__)
const DenseKernels& Avx2() {
  static const DenseKernels kernels = ADPRO_DENSE_KERNELS(PredictorIsa::kAvx2, avx2);
  return kernels;
}
const DenseKernels& Avx512() {
  static const DenseKernels kernels = ADPRO_DENSE_KERNELS(PredictorIsa::kAvx512, avx512);
  return kernels;
}
#endif

bool CpuRuns(PredictorIsa isa) {
  switch (isa) {
    case PredictorIsa::kBaseline:
      return true;
#if defined(__x86_64__)
    // The variants are compiled with -march=x86-64-v3 / -v4, so the compiler may use any of
    // those levels' instructions: check the levels, not single flags. libgcc also checks
    // that the OS saves the AVX / AVX-512 registers (XGETBV).
    case PredictorIsa::kAvx2:
      __builtin_cpu_init();
      return __builtin_cpu_supports("x86-64-v3");
    case PredictorIsa::kAvx512:
      __builtin_cpu_init();
      return __builtin_cpu_supports("x86-64-v4");
#endif
    default:
      return false;
  }
}

std::atomic<const DenseKernels*>& Active() {
  static std::atomic<const DenseKernels*> active{DenseKernelsFor(BestPredictorIsa())};
  return active;
}

const DenseKernels& Kernels() { return *Active().load(std::memory_order_acquire); }

}  // namespace

const char* PredictorIsaName(PredictorIsa isa) {
  switch (isa) {
    case PredictorIsa::kBaseline:
      return "baseline";
    case PredictorIsa::kAvx2:
      return "avx2";
    case PredictorIsa::kAvx512:
      return "avx512";
  }
  return "unknown";
}

const DenseKernels* DenseKernelsFor(PredictorIsa isa) {
  if (!CpuRuns(isa)) return nullptr;
  switch (isa) {
    case PredictorIsa::kBaseline:
      return &Baseline();
#if defined(__x86_64__)
    case PredictorIsa::kAvx2:
      return &Avx2();
    case PredictorIsa::kAvx512:
      return &Avx512();
#endif
    default:
      return nullptr;
  }
}

bool PredictorIsaSupported(PredictorIsa isa) { return DenseKernelsFor(isa) != nullptr; }

PredictorIsa BestPredictorIsa() {
  for (const PredictorIsa isa : {PredictorIsa::kAvx512, PredictorIsa::kAvx2}) {
    if (PredictorIsaSupported(isa)) return isa;
  }
  return PredictorIsa::kBaseline;
}

PredictorIsa ActivePredictorIsa() { return Kernels().isa; }

bool OverridePredictorIsa(PredictorIsa isa) {
  const DenseKernels* kernels = DenseKernelsFor(isa);
  if (kernels == nullptr) return false;
  Active().store(kernels, std::memory_order_release);
  return true;
}

namespace predictor_internal {

void DenseForward(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y) {
  Kernels().dense_forward(x, rows, in, wt, bias, out, y);
}

void QueryKeys(const float* q, int dims, const float* kt, int tokens, int kt_stride, float scale, float* logits) {
  Kernels().query_keys(q, dims, kt, tokens, kt_stride, scale, logits);
}

void WeightValues(const float* w, int tokens, const float* v, int v_stride, int dims, float* out) {
  Kernels().weight_values(w, tokens, v, v_stride, dims, out);
}

void Gelu(float* v, long n) { Kernels().gelu(v, n); }
void Silu(float* v, long n) { Kernels().silu(v, n); }
void Softmax(float* v, int n) { Kernels().softmax(v, n); }

}  // namespace predictor_internal
}  // namespace adpro
