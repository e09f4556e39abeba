/* SPDX-License-Identifier: MIT */
/*
 * 4-lane AVX2 kernels: the 128-bit vectors of the SSE4.1 kernels, built
 * with -mavx2. The 8-lane AVX2 kernels hand batches of
 * at most 4 samples to these (a ray's last shaded samples before early
 * termination are often that few). Built with -mavx2 only (no FMA).
 */
#include "frame.h"

#if EC_HAVE_SIMD
#include <immintrin.h>
#include "simd/vec128.h"

#define KNAME(x) avx2x4_##x
#define VI_SRLV _mm_srlv_epi32
/* four 32-bit loads, as in the 8-lane kernels (simd/avx2.c) */
static inline __m128i avx2x4_gather(const unsigned char *b, __m128i off)
{
    uint32_t o[4];   /* offsets are >= 0: no sign extension */
    int32_t x0, x1, x2, x3;
    _mm_storeu_si128((__m128i *)(void *)o, off);
    ec_memcpy(&x0, b + o[0], 4);
    ec_memcpy(&x1, b + o[1], 4);
    ec_memcpy(&x2, b + o[2], 4);
    ec_memcpy(&x3, b + o[3], 4);
    return _mm_insert_epi32(_mm_insert_epi32(_mm_insert_epi32(
               _mm_cvtsi32_si128(x0), x1, 1), x2, 2), x3, 3);
}
#define VGATHER avx2x4_gather

#include "simd/kern_impl.h"

const ec__kern *ec__kern_avx2x4(int32_t type)
{
    return &avx2x4_table[type - EC_U8];
}
#else
typedef int ec__avx2x4_unused;
#endif
