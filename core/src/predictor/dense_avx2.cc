// The dense kernels for x86-64-v3 (AVX2 + FMA), compiled with -march=x86-64-v3: 4 rows x
// 32 columns of accumulators (16 ymm registers; 4 x 16 columns made GCC 12 vectorize the
// block across rows with shuffles, 6x slower).
#define ADPRO_DENSE_VARIANT avx2
#define ADPRO_DENSE_BLOCK_ROWS 4
#define ADPRO_DENSE_BLOCK_COLS 32
#define ADPRO_DENSE_VECTOR_FLOATS 8
#include "dense_kernels.inc"
