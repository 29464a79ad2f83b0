#include "adpro/predictor/gemm_reference.h"

#include <dlfcn.h>

#include <initializer_list>
#include <string>

#include "adpro/predictor/isa.h"
#include "gemm_reference_body.inc"

namespace adpro {
namespace {

using GemmFunction = double (*)(int, int, int, int);

struct Reference {
  PredictorIsa isa = PredictorIsa::kBaseline;
  GemmFunction run = EigenGemmSeconds;
};

// The best level this CPU runs whose module loads; else the baseline Eigen compiled in here.
Reference Choose() {
#ifdef ADPRO_GEMM_REFERENCE_DIR
  for (const PredictorIsa isa : {PredictorIsa::kAvx512, PredictorIsa::kAvx2}) {
    if (!PredictorIsaSupported(isa)) continue;
    const std::string path =
        std::string(ADPRO_GEMM_REFERENCE_DIR) + "/libadpro_gemm_reference_" + PredictorIsaName(isa) + ".so";
    void* module = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);  // kept loaded
    if (module == nullptr) continue;
    if (void* entry = dlsym(module, "adpro_gemm_reference_seconds")) {
      return {isa, reinterpret_cast<GemmFunction>(entry)};
    }
  }
#endif
  return {};
}

const Reference& Chosen() {
  static const Reference reference = Choose();
  return reference;
}

}  // namespace

double ReferenceGemmSeconds(int rows, int inner, int cols, int repetitions) {
  return Chosen().run(rows, inner, cols, repetitions);
}

PredictorIsa ReferenceGemmIsa() { return Chosen().isa; }

}  // namespace adpro
