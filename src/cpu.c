/* SPDX-License-Identifier: MIT */
/*
 * CPU state for rendering threads: flush-to-zero and denormals-are-zero
 * (compositing near-zero transmittance makes denormals, which are slow on
 * x86), set on entry to a frame and restored on exit.
 */
#define _POSIX_C_SOURCE 200809L
#include "cpu.h"
#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define EC_HAVE_MXCSR 1
#endif

uint32_t ec__fpu_enter(void)
{
#ifdef EC_HAVE_MXCSR
    uint32_t old = _mm_getcsr();
    _mm_setcsr(old | 0x8040u);  /* FTZ (bit 15) | DAZ (bit 6) */
    return old;
#else
    return 0;
#endif
}

void ec__fpu_leave(uint32_t saved)
{
#ifdef EC_HAVE_MXCSR
    _mm_setcsr(saved);
#else
    (void)saved;
#endif
}

/* ------------------------------------------------------------- ISA */

static const char *const isa_names[] = {"auto", "scalar", "sse41", "avx2"};

/* EC_ISA_MAX (a build option, e.g. -DEC_ISA_MAX=2 for SSE4.1) caps the
 * instruction sets this build reports and selects: the sanitizer suite
 * runs once with the SSE4.1 kernels as the best ones. */
#ifndef EC_ISA_MAX
#define EC_ISA_MAX EC_ISA_AVX2
#endif

int32_t ec_isa_supported(int32_t isa)
{
    if (isa > EC_ISA_MAX) return 0;
    switch (isa) {
    case EC_ISA_AUTO:
    case EC_ISA_SCALAR:
        return 1;
#if EC_HAVE_SIMD
    case EC_ISA_SSE41:
        return __builtin_cpu_supports("sse4.1") ? 1 : 0;
    case EC_ISA_AVX2:
        return __builtin_cpu_supports("avx2") ? 1 : 0;
#endif
    default:
        return 0;
    }
}

int32_t ec_isa_best(void)
{
    if (ec_isa_supported(EC_ISA_AVX2)) return EC_ISA_AVX2;
    if (ec_isa_supported(EC_ISA_SSE41)) return EC_ISA_SSE41;
    return EC_ISA_SCALAR;
}

const char *ec_isa_name(int32_t isa)
{
    if (isa < EC_ISA_AUTO || isa > EC_ISA_AVX2) return NULL;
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
    i = name_index(isa_names, EC_ISA_AVX2 + 1, name);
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
