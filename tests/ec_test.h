/* SPDX-License-Identifier: MIT */
/* Common includes for the cmocka test binaries. */
#ifndef EC_TEST_H
#define EC_TEST_H

#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"

/* cmocka group fixtures: a libc ctx in *state. */
static inline int setup_ctx(void **state)
{
    ec_ctx *ctx = NULL;
    if (ec_ctx_create(NULL, &ctx) != EC_OK) return -1;
    *state = ctx;
    return 0;
}

static inline int teardown_ctx(void **state)
{
    ec_ctx_destroy((ec_ctx *)*state);
    return 0;
}

/* Reference camera written from SPEC 3 alone, independent of src/camera.c. */
typedef struct rcam {
    float e[3], f[3], r[3], u[3], t, a;
    int32_t w, h;
} rcam;

static inline void normalize3(float v[3])
{
    float l = sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
}

static inline void cross3(const float a[3], const float b[3], float o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static inline void rcam_init(rcam *c, const ec_camera *cam, int32_t w, int32_t h)
{
    memcpy(c->e, cam->eye, sizeof c->e);
    memcpy(c->f, cam->forward, sizeof c->f);
    normalize3(c->f);
    cross3(c->f, cam->up, c->r);
    normalize3(c->r);
    cross3(c->r, c->f, c->u);
    c->t = (float)tan((double)cam->fov_deg * 3.14159265358979323846 / 360.0);
    c->a = (float)w / (float)h;
    c->w = w;
    c->h = h;
}

static inline void rcam_dir(const rcam *c, int32_t x, int32_t y, float d[3])
{
    float px = (2.0f * ((float)x + 0.5f) / (float)c->w - 1.0f) * c->t * c->a;
    float py = (1.0f - 2.0f * ((float)y + 0.5f) / (float)c->h) * c->t;
    int a;
    for (a = 0; a < 3; a++) d[a] = c->f[a] + px * c->r[a] + py * c->u[a];
    normalize3(d);
}

/* The floating-point control register of the calling thread, where the
 * library sets a flush-to-zero mode for its frames (src/cpu.c): x86
 * MXCSR, AArch64 FPCR, ARMv7 FPSCR (its control bits only: the condition
 * and cumulative exception flags change with any comparison). EC_TEST_FPU
 * is 1 there; elsewhere frames run in the caller's mode and the tests of
 * that mode skip. */
#if defined(__x86_64__) || defined(__SSE__)
#include <xmmintrin.h>
#define EC_TEST_FPU 1
static inline uint32_t test_fpu_ctl(void) { return _mm_getcsr(); }
#elif defined(__aarch64__) && defined(__GNUC__)
#define EC_TEST_FPU 1
static inline uint32_t test_fpu_ctl(void)
{
    uint64_t v;
    __asm__ __volatile__("mrs %0, fpcr" : "=r"(v));
    return (uint32_t)v;
}
#elif defined(__arm__) && defined(__GNUC__) && defined(__ARM_FP) && !defined(__SOFTFP__)
#define EC_TEST_FPU 1
static inline uint32_t test_fpu_ctl(void)
{
    uint32_t v;
    __asm__ __volatile__("vmrs %0, fpscr" : "=r"(v));
    return v & 0x0fffff00u;
}
#else
#define EC_TEST_FPU 0
#endif

#endif
