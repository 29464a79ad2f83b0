// The GEMM reference for one x86-64 level (-march=x86-64-v3 or -v4), as a shared module
// with hidden visibility: only the entry point below is exported, and its Eigen code binds
// to its own copies. gemm_reference.cc loads it (dlopen) only on a CPU that runs that level.
#include "gemm_reference_body.inc"

extern "C" __attribute__((visibility("default"))) double adpro_gemm_reference_seconds(int rows, int inner, int cols,
                                                                                     int repetitions) {
  return EigenGemmSeconds(rows, inner, cols, repetitions);
}
