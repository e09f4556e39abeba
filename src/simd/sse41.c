/* SPDX-License-Identifier: MIT */
/*
 * SSE4.1 sampling kernels: 4 lanes. SSE4.1 has no gather, so each lane's
 * 32-bit load is done on its own and the arithmetic runs on vectors.
 * Built with -msse4.1 only (no FMA), selected at run time from CPUID.
 */
#include "frame.h"

#if EC_HAVE_SIMD
#include "simd/vec128.h"

#define KNAME(x) sse41_##x

static inline __m128i sse41_gather(const unsigned char *b, __m128i off)
{
    int32_t x0, x1, x2, x3;
    ec_memcpy(&x0, b + (uint32_t)_mm_cvtsi128_si32(off), 4);
    ec_memcpy(&x1, b + (uint32_t)_mm_extract_epi32(off, 1), 4);
    ec_memcpy(&x2, b + (uint32_t)_mm_extract_epi32(off, 2), 4);
    ec_memcpy(&x3, b + (uint32_t)_mm_extract_epi32(off, 3), 4);
    return _mm_setr_epi32(x0, x1, x2, x3);
}
#define VGATHER sse41_gather

#include "simd/kern_impl.h"

const ec__kern *ec__kern_sse41(int32_t type)
{
    return &sse41_table[type - EC_U8];
}
#else
typedef int ec__sse41_unused;
#endif
