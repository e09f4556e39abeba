/* SPDX-License-Identifier: MIT */
/*
 * The 4-lane (128-bit) vector macros of simd/kern_impl.h, shared by the
 * SSE4.1 kernels, the 4-lane AVX2 kernels and the NEON kernels (through
 * SIMDe); the includer defines
 * VGATHER and KNAME.
 */
#ifndef EC_SIMD_VEC128_H
#define EC_SIMD_VEC128_H
/* (the NEON kernels, simd/neon.c, include SIMDe's SSE4.1 header instead) */
#ifndef EC_VEC128_SIMDE
#include <smmintrin.h>
#endif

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
#define VF_CMPNEQ _mm_cmpneq_ps
#define VF_MASK _mm_movemask_ps
#define VF_CVT _mm_cvtepi32_ps
#define VI_CVTT _mm_cvttps_epi32
#define VI_MIN _mm_min_epi32
#define VI_MAX _mm_max_epi32
#define VI_SUB _mm_sub_epi32
#define VI_CMPGT _mm_cmpgt_epi32
#define VI_BLEND(a, b, m) _mm_blendv_epi8((a), (b), (m))
#define VI_MUL _mm_mullo_epi32
#define VI_ADD _mm_add_epi32
#define VI_AND _mm_and_si128
#define VI_SRLI _mm_srli_epi32
#define VI_SRAI _mm_srai_epi32
#define VI_SLLI _mm_slli_epi32
#define VI_CMPEQ _mm_cmpeq_epi32
#define VI_OR _mm_or_si128
#define VF_FROMBITS _mm_castsi128_ps
#define VF_LOAD _mm_loadu_ps
#define VF_STORE _mm_storeu_ps
#define VI_LOAD(p) _mm_loadu_si128((const __m128i *)(const void *)(p))
#define VI_STORE(p, x) _mm_storeu_si128((__m128i *)(void *)(p), (x))
#define VIOTA _mm_setr_epi32(0, 1, 2, 3)

#endif /* EC_SIMD_VEC128_H */
