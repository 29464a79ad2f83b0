// The compute ceiling benchmark B2 compares the predictor with: a plain Eigen float GEMM
// for the best x86-64 level this CPU runs (AVX-512, AVX2, else the baseline build). The
// predictor's Eigen code is compiled for the baseline target, so the AVX2 and AVX-512
// copies are shared modules in the build tree (libadpro_gemm_reference_<isa>.so), loaded
// on demand; where none loads, the baseline copy in the predictor library runs.
#pragma once

#include "adpro/predictor/isa.h"

namespace adpro {

// Median wall time in seconds of Y = X W^T for X (rows x inner) and W (cols x inner), both
// row-major as the predictor stores them, over `repetitions` timed runs after a warm-up.
double ReferenceGemmSeconds(int rows, int inner, int cols, int repetitions);

// The instruction set ReferenceGemmSeconds runs with.
PredictorIsa ReferenceGemmIsa();

}  // namespace adpro
