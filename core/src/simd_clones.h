// internal: ADPRO_SIMD_CLONES marks a plain loop kernel that GCC builds twice on x86-64,
// for AVX2 and for the baseline, and picks between at load time (function multi-versioning).
// Neither clone enables FMA, so both compute the same IEEE operations and give identical
// results; elsewhere (aarch64: NEON is the baseline) the kernel is built once.
#pragma once

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
// GCC on x86-64: where the kernels below have x86 variants.
#define ADPRO_GCC_X86_64 1
#define ADPRO_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
// For loops that only compare (no rounding, so any width gives the same result): AVX-512 too.
#define ADPRO_EXACT_SCAN_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define ADPRO_SIMD_CLONES
#define ADPRO_EXACT_SCAN_CLONES
#endif
