/* SPDX-License-Identifier: MIT */
/*
 * CPU state for rendering threads: flush-to-zero and denormals-are-zero
 * (compositing near-zero transmittance makes denormals, which are slow on
 * x86), set on entry to a frame and restored on exit; and a monotonic
 * clock for the level statistics.
 */
#define _POSIX_C_SOURCE 200809L
#include "render_internal.h"
#include <time.h>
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

double ec__now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}
