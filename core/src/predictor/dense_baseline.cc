// The dense kernels at the build's baseline target (x86-64: SSE2, no FMA; aarch64: NEON with
// FMA): what runs where neither wider variant does, and the only variant on other CPUs.
// 4 rows x 32 columns, as for AVX2 (4 x 16 vectorized badly there).
#define ADPRO_DENSE_VARIANT baseline
#define ADPRO_DENSE_BLOCK_ROWS 4
#define ADPRO_DENSE_BLOCK_COLS 32
#define ADPRO_DENSE_VECTOR_FLOATS 4
#include "dense_kernels.inc"
