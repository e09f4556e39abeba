/* SPDX-License-Identifier: MIT */
/*
 * CPU state for rendering threads: denormals flushed to zero (compositing
 * near-zero transmittance makes denormals, which are slow on x86 and on
 * many ARM cores), set on entry to a frame and restored on exit.
 *
 * x86: MXCSR.FTZ (results) and MXCSR.DAZ (inputs). AArch64: FPCR.FZ;
 * ARMv7 with a VFP unit: FPSCR.FZ. ARM's one FZ bit flushes both the
 * inputs and the results of float and double instructions, as FTZ + DAZ
 * do, with one difference at the boundary: ARM decides that a result is
 * tiny before rounding, x86 after, so a result whose exact value lies in
 * (FLT_MIN (1 - 2^-25), FLT_MIN) becomes FLT_MIN on x86 and 0 on ARM (and
 * the same for doubles at DBL_MIN); docs/ARM.md says where the renderer
 * meets that (test_extremes pins one such scene). Only the flush bit is
 * changed; the rounding mode and the other bits stay the caller's.
 */
#define _POSIX_C_SOURCE 200809L
#include "cpu.h"
#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define EC_FPU_MXCSR 1
#elif defined(__aarch64__) && defined(__GNUC__)
#define EC_FPU_FPCR 1
#elif defined(__arm__) && defined(__GNUC__) && defined(__ARM_FP) && \
    !defined(__SOFTFP__)
#define EC_FPU_FPSCR 1
#endif

/* FPCR.FZ and FPSCR.FZ: bit 24 */
#define EC_ARM_FZ (1u << 24)

uint32_t ec__fpu_enter(void)
{
#if defined(EC_FPU_MXCSR)
    uint32_t old = _mm_getcsr();
    _mm_setcsr(old | 0x8040u);  /* FTZ (bit 15) | DAZ (bit 6) */
    return old;
#elif defined(EC_FPU_FPCR)
    uint64_t old;
    __asm__ __volatile__("mrs %0, fpcr" : "=r"(old));
    __asm__ __volatile__("msr fpcr, %0" : : "r"(old | EC_ARM_FZ) : "memory");
    return (uint32_t)old;  /* bits 63:32 are reserved (zero) */
#elif defined(EC_FPU_FPSCR)
    uint32_t old;
    __asm__ __volatile__("vmrs %0, fpscr" : "=r"(old));
    __asm__ __volatile__("vmsr fpscr, %0" : : "r"(old | EC_ARM_FZ) : "memory");
    return old;
#else
    return 0;
#endif
}

void ec__fpu_leave(uint32_t saved)
{
#if defined(EC_FPU_MXCSR)
    _mm_setcsr(saved);
#elif defined(EC_FPU_FPCR)
    uint64_t v = saved;
    __asm__ __volatile__("msr fpcr, %0" : : "r"(v) : "memory");
#elif defined(EC_FPU_FPSCR)
    __asm__ __volatile__("vmsr fpscr, %0" : : "r"(saved) : "memory");
#else
    (void)saved;
#endif
}

/* ------------------------------------------------------------- ISA */

static const char *const isa_names[] = {"auto", "scalar", "sse41", "avx2",
                                         "neon"};

/* EC_ISA_MAX (a build option, e.g. -DEC_ISA_MAX=2 for SSE4.1) caps the
 * instruction sets this build reports and selects: the sanitizer suite
 * runs once with the SSE4.1 kernels as the best ones. */
#ifndef EC_ISA_MAX
#define EC_ISA_MAX EC_ISA_NEON
#endif

int32_t ec_isa_supported(int32_t isa)
{
    if (isa > EC_ISA_MAX) return 0;
    switch (isa) {
    case EC_ISA_AUTO:
    case EC_ISA_SCALAR:
        return 1;
#if EC_HAVE_SIMD && defined(EC_SIMD_X86)
    case EC_ISA_SSE41:
        return __builtin_cpu_supports("sse4.1") ? 1 : 0;
    case EC_ISA_AVX2:
        return __builtin_cpu_supports("avx2") ? 1 : 0;
#endif
#if EC_HAVE_SIMD && defined(EC_SIMD_NEON)
    case EC_ISA_NEON:  /* Advanced SIMD is mandatory in AArch64 */
        return 1;
#endif
    default:
        return 0;
    }
}

int32_t ec_isa_best(void)
{
    if (ec_isa_supported(EC_ISA_NEON)) return EC_ISA_NEON;
    if (ec_isa_supported(EC_ISA_AVX2)) return EC_ISA_AVX2;
    if (ec_isa_supported(EC_ISA_SSE41)) return EC_ISA_SSE41;
    return EC_ISA_SCALAR;
}

const char *ec_isa_name(int32_t isa)
{
    if (isa < EC_ISA_AUTO || isa > EC_ISA_NEON) return NULL;
    return isa_names[isa];
}

/* Index of name among the n names, or -1. */
static int32_t name_index(const char *const *names, int32_t n, const char *name)
{
    int32_t i;
    for (i = 0; i < n; i++) {
        const char *a = names[i], *b = name;
        while (*a && *a == *b) a++, b++;
        if (*a == *b) return i;
    }
    return -1;
}

ec_status ec_isa_from_name(const char *name, int32_t *isa)
{
    int32_t i;
    if (!name || !isa) return EC_EINVAL;
    i = name_index(isa_names, EC_ISA_NEON + 1, name);
    if (i < EC_ISA_AUTO) return EC_EINVAL;
    *isa = i;
    return EC_OK;
}

static const char *const gradient_names[EC_N_GRADIENTS] = {"field", "voxel",
                                                           "cell"};

const char *ec_gradient_name(int32_t gradient)
{
    if (gradient < 0 || gradient >= EC_N_GRADIENTS) return NULL;
    return gradient_names[gradient];
}

ec_status ec_gradient_from_name(const char *name, int32_t *gradient)
{
    int32_t i;
    if (!name || !gradient) return EC_EINVAL;
    i = name_index(gradient_names, EC_N_GRADIENTS, name);
    if (i < 0) return EC_EINVAL;
    *gradient = i;
    return EC_OK;
}
