/* SPDX-License-Identifier: MIT */
/*
 * AArch64 NEON sampling kernels: 4 lanes, the SSE4.1 kernels' source
 * (simd/vec128.h over simd/kern_impl.h) compiled through SIMDe's SSE4.1
 * header (Debian's libsimde-dev, not part of this tree), which maps each
 * intrinsic to NEON. So a change to the kernels is one change for every
 * ISA.
 *
 * Bits: the kernels use SSE operations whose NEON forms round alike
 * (add, sub, mul, vdivq_f32 and vsqrtq_f32 are correctly rounded on
 * AArch64; the build has -ffp-contract=off, so nothing fuses into a
 * multiply-add), and SIMDe reproduces the SSE results where NEON differs
 * unless told not to (its SIMDE_FAST_* options, refused below): cvttps
 * gives INT32_MIN on NaN and out-of-range lanes as x86 does (NEON would
 * saturate), blendv selects on the mask's sign bit, cmpneq is true on
 * NaN, movemask takes the sign bits. Only AArch64: ARMv7 NEON has no
 * vector divide or square root (SIMDe would use estimates there) and
 * flushes denormals unconditionally, so armhf keeps the scalar path.
 * The denormal mode is the frame's (FPCR.FZ, src/cpu.c), which NEON
 * obeys on AArch64 as the scalar unit does.
 */
#include "frame.h"

#if EC_HAVE_SIMD && defined(__aarch64__)
#if defined(SIMDE_FAST_MATH) || defined(SIMDE_FAST_NANS) || \
    defined(SIMDE_FAST_CONVERSION_RANGE) || defined(SIMDE_FAST_ROUND_MODE)
#error "the NEON kernels need SIMDe's exact x86 semantics (no SIMDE_FAST_*)"
#endif
#define SIMDE_ENABLE_NATIVE_ALIASES
#include <x86/sse4.1.h>
#if !defined(SIMDE_ARM_NEON_A64V8_NATIVE)
#error "the NEON kernels need AArch64 NEON (exact vector divide and sqrt)"
#endif
#define EC_VEC128_SIMDE 1
#include "simd/vec128.h"

#define KNAME(x) neon_##x

static inline __m128i neon_gather(const unsigned char *b, __m128i off)
{
    uint32_t o[4];  /* offsets are >= 0 */
    int32_t x[4];
    _mm_storeu_si128((__m128i *)(void *)o, off);
    ec_memcpy(&x[0], b + o[0], 4);
    ec_memcpy(&x[1], b + o[1], 4);
    ec_memcpy(&x[2], b + o[2], 4);
    ec_memcpy(&x[3], b + o[3], 4);
    return _mm_loadu_si128((const __m128i *)(const void *)x);
}
#define VGATHER neon_gather

#include "simd/kern_impl.h"

const ec__kern *ec__kern_neon(int32_t type)
{
    return &neon_table[type - EC_U8];
}
#else
typedef int ec__neon_unused;
#endif
