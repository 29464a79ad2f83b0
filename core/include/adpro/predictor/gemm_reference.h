// The compute ceiling benchmark B2 compares the predictor with: a plain Eigen float GEMM,
// compiled with exactly the predictor's flags (it lives in the same library).
#pragma once

namespace adpro {

// Median wall time in seconds of Y = X W^T for X (rows x inner) and W (cols x inner), both
// row-major as the predictor stores them, over `repetitions` timed runs after a warm-up.
double ReferenceGemmSeconds(int rows, int inner, int cols, int repetitions);

}  // namespace adpro
