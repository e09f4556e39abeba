/* SPDX-License-Identifier: MIT */
/*
 * AVX2 sampling kernels: 8 lanes with hardware 32-bit gathers. Built with
 * -mavx2 only (no FMA), selected at run time from CPUID.
 */
#include "render_internal.h"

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
#define VF_FROMBITS _mm256_castsi256_ps
#define VF_LOAD _mm256_loadu_ps
#define VF_STORE _mm256_storeu_ps
#define VI_LOAD(p) _mm256_loadu_si256((const __m256i *)(const void *)(p))
#define VI_STORE(p, x) _mm256_storeu_si256((__m256i *)(void *)(p), (x))
#define VIOTA _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)
#define KNAME(x) avx2_##x
#define KSMALL(type) ec__kern_avx2x4(type)
#define VGATHER(b, off) \
    _mm256_i32gather_epi32((const int *)(const void *)(b), (off), 1)

#include "simd/kern_impl.h"

const ec__kern *ec__kern_avx2(int32_t type)
{
    return &avx2_table[type - EC_U8];
}
#else
typedef int ec__avx2_unused;
#endif
