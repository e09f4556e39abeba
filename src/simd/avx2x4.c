/* SPDX-License-Identifier: MIT */
/*
 * 4-lane AVX2 kernels: the 128-bit vectors of the SSE4.1 kernels with
 * AVX2's 128-bit hardware gathers. The 8-lane AVX2 kernels hand batches of
 * at most 4 samples to these (a ray's last shaded samples before early
 * termination are often that few). Built with -mavx2 only (no FMA).
 */
#include "render_internal.h"

#if EC_HAVE_SIMD
#include <immintrin.h>
#include "simd/vec128.h"

#define KNAME(x) avx2x4_##x
#define VGATHER(b, off) \
    _mm_i32gather_epi32((const int *)(const void *)(b), (off), 1)

#include "simd/kern_impl.h"

const ec__kern *ec__kern_avx2x4(int32_t type)
{
    return &avx2x4_table[type - EC_U8];
}
#else
typedef int ec__avx2x4_unused;
#endif
