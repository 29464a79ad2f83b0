// The dense kernels for x86-64-v4 (AVX-512 F/BW/CD/DQ/VL), compiled with -march=x86-64-v4
// -mprefer-vector-width=512: 4 rows x 64 columns of accumulators, 16 of the 32 zmm
// registers (GCC's default 256-bit vectors spilled them).
#define ADPRO_DENSE_VARIANT avx512
#define ADPRO_DENSE_BLOCK_ROWS 4
#define ADPRO_DENSE_BLOCK_COLS 64
#define ADPRO_DENSE_VECTOR_FLOATS 16
#include "dense_kernels.inc"
