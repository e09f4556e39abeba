/* SPDX-License-Identifier: MIT */
/*
 * The base of the internal headers (shared by the core modules, and by the
 * tests and benchmarks, which link the static library): the public header,
 * the libc functions, the message size, whether the SIMD kernels are
 * built, EC_INLINE and the atomics. Every module header includes it; the
 * modules' declarations are in their own headers (ctx.h, volume.h,
 * pyramid.h, tf.h, camera.h, shade.h, cpu.h, pool.h, classify.h,
 * distance.h, gradient.h, frame.h). Non-static internal symbols use the
 * ec__ prefix; the shared object exports only ec_*.
 */
#ifndef EC_INTERNAL_H
#define EC_INTERNAL_H

#include "endocast.h"
#include "ec_deps.h"

#define EC_MSG_SIZE 256

/* SIMD kernels of the sampling loop (src/simd/): x86 (SSE4.1, AVX2) and
 * AArch64 (NEON) with GCC or Clang, unless built with -DEC_NO_SIMD (make
 * SIMD=0). */
#if !defined(EC_NO_SIMD) && (defined(__x86_64__) || defined(__i386__)) && \
    defined(__GNUC__)
#define EC_HAVE_SIMD 1
#define EC_SIMD_X86 1
#elif !defined(EC_NO_SIMD) && defined(__aarch64__) && defined(__GNUC__)
#define EC_HAVE_SIMD 1
#define EC_SIMD_NEON 1
#else
#define EC_HAVE_SIMD 0
#endif

#if defined(__GNUC__)
#define EC_INLINE static inline __attribute__((always_inline))
#else
#define EC_INLINE static inline
#endif

/* ------------------------------------------------------------ atomics */

/* The in-use flag of a renderer and the user counts of volumes and
 * pyramids are touched from the threads that call the API. With GCC and
 * Clang they are atomic; another C99 compiler gets plain loads and stores
 * (misuse across threads is then not detected, misuse from a callback
 * still is). */
#if defined(__GNUC__) || defined(__clang__)
static inline int ec__flag_try(int32_t *f)
{
    return __atomic_exchange_n(f, 1, __ATOMIC_ACQUIRE) == 0;
}
static inline void ec__flag_clear(int32_t *f)
{
    __atomic_store_n(f, 0, __ATOMIC_RELEASE);
}
static inline void ec__count_add(int32_t *c, int32_t d)
{
    (void)__atomic_add_fetch(c, d, __ATOMIC_ACQ_REL);
}
static inline int32_t ec__count_get(const int32_t *c)
{
    return __atomic_load_n(c, __ATOMIC_ACQUIRE);
}
#else
static inline int ec__flag_try(int32_t *f)
{
    if (*f) return 0;
    *f = 1;
    return 1;
}
static inline void ec__flag_clear(int32_t *f) { *f = 0; }
static inline void ec__count_add(int32_t *c, int32_t d) { *c += d; }
static inline int32_t ec__count_get(const int32_t *c) { return *c; }
#endif

#endif /* EC_INTERNAL_H */
