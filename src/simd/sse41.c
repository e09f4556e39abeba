/* SPDX-License-Identifier: MIT */
/*
 * SSE4.1 sampling kernels: 4 lanes. SSE4.1 has no gather, so each lane's
 * 32-bit load is done on its own and the arithmetic runs on vectors.
 * Built with -msse4.1 only (no FMA), selected at run time from CPUID.
 */
#include "render_internal.h"

#if EC_HAVE_SIMD
#include <smmintrin.h>

#define VF __m128
#define VI __m128i
#define W 4
#define VF_SET1 _mm_set1_ps
#define VI_SET1 _mm_set1_epi32
#define VF_ADD _mm_add_ps
#define VF_SUB _mm_sub_ps
#define VF_MUL _mm_mul_ps
#define VF_DIV _mm_div_ps
#define VF_SQRT _mm_sqrt_ps
#define VF_AND _mm_and_ps
#define VF_BLEND(a, b, m) _mm_blendv_ps((a), (b), (m))
#define VF_CMPGT _mm_cmpgt_ps
#define VF_CMPLT _mm_cmplt_ps
#define VF_CVT _mm_cvtepi32_ps
#define VI_CVTT _mm_cvttps_epi32
#define VI_MIN _mm_min_epi32
#define VI_MUL _mm_mullo_epi32
#define VI_ADD _mm_add_epi32
#define VI_AND _mm_and_si128
#define VI_SRLI _mm_srli_epi32
#define VI_SRAI _mm_srai_epi32
#define VI_SLLI _mm_slli_epi32
#define VF_FROMBITS _mm_castsi128_ps
#define VF_LOAD _mm_loadu_ps
#define VF_STORE _mm_storeu_ps
#define VI_LOAD(p) _mm_loadu_si128((const __m128i *)(const void *)(p))
#define VIOTA _mm_setr_epi32(0, 1, 2, 3)
#define KNAME(x) sse41_##x

static inline __m128i sse41_gather(const unsigned char *b, __m128i off)
{
    int32_t x0, x1, x2, x3;
    ec_memcpy(&x0, b + _mm_cvtsi128_si32(off), 4);
    ec_memcpy(&x1, b + _mm_extract_epi32(off, 1), 4);
    ec_memcpy(&x2, b + _mm_extract_epi32(off, 2), 4);
    ec_memcpy(&x3, b + _mm_extract_epi32(off, 3), 4);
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
