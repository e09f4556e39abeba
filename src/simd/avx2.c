/* SPDX-License-Identifier: MIT */
/*
 * AVX2 sampling kernels: 8 lanes, their voxel and table reads as 32-bit
 * loads assembled into vectors. Built with -mavx2 only (no FMA), selected
 * at run time from CPUID.
 */
#include "frame.h"

#if EC_HAVE_SIMD
#include <immintrin.h>

#define VF __m256
#define VI __m256i
#define W 8
#define VF_SET1 _mm256_set1_ps
#define VI_SET1 _mm256_set1_epi32
#define VF_ADD _mm256_add_ps
#define VF_SUB _mm256_sub_ps
#define VF_MUL _mm256_mul_ps
#define VF_DIV _mm256_div_ps
#define VF_SQRT _mm256_sqrt_ps
#define VF_AND _mm256_and_ps
#define VF_BLEND(a, b, m) _mm256_blendv_ps((a), (b), (m))
#define VF_CMPGT(a, b) _mm256_cmp_ps((a), (b), _CMP_GT_OQ)
#define VF_CMPLT(a, b) _mm256_cmp_ps((a), (b), _CMP_LT_OQ)
#define VF_CMPNEQ(a, b) _mm256_cmp_ps((a), (b), _CMP_NEQ_UQ)
#define VF_MASK _mm256_movemask_ps
#define VF_CVT _mm256_cvtepi32_ps
#define VI_CVTT _mm256_cvttps_epi32
#define VI_MIN _mm256_min_epi32
#define VI_MAX _mm256_max_epi32
#define VI_SUB _mm256_sub_epi32
#define VI_CMPGT _mm256_cmpgt_epi32
#define VI_BLEND(a, b, m) _mm256_blendv_epi8((a), (b), (m))
#define VI_MUL _mm256_mullo_epi32
#define VI_ADD _mm256_add_epi32
#define VI_AND _mm256_and_si256
#define VI_SRLI _mm256_srli_epi32
#define VI_SRAI _mm256_srai_epi32
#define VI_SLLI _mm256_slli_epi32
#define VI_SRLV _mm256_srlv_epi32
#define VI_CMPEQ _mm256_cmpeq_epi32
#define VI_OR _mm256_or_si256
#define VF_FROMBITS _mm256_castsi256_ps
#define VF_LOAD _mm256_loadu_ps
#define VF_STORE _mm256_storeu_ps
#define VI_LOAD(p) _mm256_loadu_si256((const __m256i *)(const void *)(p))
#define VI_STORE(p, x) _mm256_storeu_si256((__m256i *)(void *)(p), (x))
#define VIOTA _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)
#define KNAME(x) avx2_##x
#define KSMALL(type) ec__kern_avx2x4(type)
/* Eight 32-bit loads at byte offsets, assembled into a vector. On the
 * Xeons these kernels were first measured on and on a Zen 5 EPYC
 * (docs/ALGORITHM.md section 8) the hardware gather (vpgatherdd) takes
 * longer than the eight loads; both give the same bits. */
static inline __m256i avx2_gather(const unsigned char *b, __m256i off)
{
    uint32_t o[8];   /* offsets are >= 0: no sign extension */
    int32_t x0, x1, x2, x3, x4, x5, x6, x7;
    __m128i lo, hi;
    _mm256_storeu_si256((__m256i *)(void *)o, off);
    ec_memcpy(&x0, b + o[0], 4);
    ec_memcpy(&x1, b + o[1], 4);
    ec_memcpy(&x2, b + o[2], 4);
    ec_memcpy(&x3, b + o[3], 4);
    ec_memcpy(&x4, b + o[4], 4);
    ec_memcpy(&x5, b + o[5], 4);
    ec_memcpy(&x6, b + o[6], 4);
    ec_memcpy(&x7, b + o[7], 4);
    lo = _mm_insert_epi32(_mm_insert_epi32(_mm_insert_epi32(
             _mm_cvtsi32_si128(x0), x1, 1), x2, 2), x3, 3);
    hi = _mm_insert_epi32(_mm_insert_epi32(_mm_insert_epi32(
             _mm_cvtsi32_si128(x4), x5, 1), x6, 2), x7, 3);
    return _mm256_inserti128_si256(_mm256_castsi128_si256(lo), hi, 1);
}
#define VGATHER avx2_gather

#include "simd/kern_impl.h"

const ec__kern *ec__kern_avx2(int32_t type)
{
    return &avx2_table[type - EC_U8];
}
#else
typedef int ec__avx2_unused;
#endif
