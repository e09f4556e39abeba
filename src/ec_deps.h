/* SPDX-License-Identifier: MIT */
/*
 * Everything the core takes from the C library, libm, the threads library
 * and the clock, in one place, so that a port replaces this file alone
 * (docs/PORTING.md). A port may also keep the tree as it is and build with
 * -DEC_DEPS_HEADER='"my_deps.h"': that header is then included instead of
 * the rest of this one and must define every name below.
 *
 * What the core calls is named ec_<function>; no other file of the core
 * (the files of src/ and src/simd/; the optional I/O part in src/io/ is
 * not the core)
 * names a libc function (make deps-gate checks it on the objects).
 * The wrappers are macros or static inline functions: they add no call.
 *
 * Three sections are only read by the module that needs them, so that the
 * POSIX headers are included with _POSIX_C_SOURCE set:
 *   EC_DEPS_ALLOC   (ctx.c)    the default allocator
 *   EC_DEPS_CLOCK   (ctx.c)    the default monotonic clock
 *   EC_DEPS_THREADS (sched.c)  mutex, condition variable, thread
 *
 * Math: the functions below are exact (IEEE 754 defines one result:
 * sqrt, sqrtf, fabs, fabsf, floor, ceil, ldexp, nextafterf) or, for powf,
 * a dependence stated in docs/PORTING.md and tested on glibc and musl
 * (make musl-gate). tan, pow, atan and sin, whose results differ between
 * C libraries, are the library's own (ec_math.c: ec__tan, ec__pow,
 * ec__atan, ec__sin), not taken from libm.
 */
#ifndef EC_DEPS_H
#define EC_DEPS_H

/* EC_CLOCK=0 (make EC_CLOCK=0) builds have no clock: the timings of
 * ec_frame_stats come from ec_ctx_desc.clock_fn, or read 0. */
#ifndef EC_CLOCK
#define EC_CLOCK 1
#endif

#ifdef EC_DEPS_HEADER
#include EC_DEPS_HEADER
#else

#include <string.h>
#include <math.h>
#include <float.h>
#include <stdarg.h>
#include <stdio.h>   /* vsnprintf only: the library never prints */

/* ------------------------------------------------------------ libc */
#define ec_memcpy memcpy
#define ec_memset memset
#define ec_strcmp strcmp
#define ec_vsnprintf vsnprintf

/* ------------------------------------------------------------ libm */
/* exact functions: one result on every IEEE 754 implementation */
#define ec_sqrtf sqrtf
#define ec_sqrt sqrt
#define ec_fabsf fabsf
#define ec_fabs fabs
#define ec_floor floor
#define ec_ceil ceil
#define ec_ldexp ldexp
#define ec_nextafterf nextafterf
/* rounded: the shading's c^e for a non-integer exponent e (in the frame
 * loop, so the C library's; docs/PORTING.md says which ones give the same
 * bits) */
#define ec_powf powf

#endif /* !EC_DEPS_HEADER */
#endif /* EC_DEPS_H */

/* The sections below are outside the include guard: a module defines
 * EC_DEPS_ALLOC, EC_DEPS_CLOCK or EC_DEPS_THREADS and includes this file
 * (again), each section being read once. */
#ifndef EC_DEPS_HEADER

/* ------------------------------------------------- default allocator */
#if defined(EC_DEPS_ALLOC) && !defined(EC_DEPS_ALLOC_DONE)
#define EC_DEPS_ALLOC_DONE
#include <stdlib.h>
/* size bytes aligned to align (a power of two >= sizeof(void *)), or
 * NULL; the default of ec_ctx_desc.allocator */
static inline void *ec_aligned_alloc(size_t size, size_t align)
{
    void *p = NULL;
    if (posix_memalign(&p, align, size) != 0) return NULL;
    return p;
}
static inline void ec_aligned_free(void *p) { free(p); }
#endif

/* ------------------------------------------------------ default clock */
#if defined(EC_DEPS_CLOCK) && !defined(EC_DEPS_CLOCK_DONE)
#define EC_DEPS_CLOCK_DONE
#if EC_CLOCK
#include <time.h>
/* milliseconds of a monotonic clock */
static inline double ec_clock_ms(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) return 0.0;
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec * 1e-6;
}
#endif
#endif

/* ------------------------------------------------------------ threads */
/* EC_THREADS=0 builds use none of this. Every function returns 0 on
 * success. ec_thread_create starts fn(arg) on a new thread with a stack
 * of stack_size bytes (0: the platform's default). */
#if defined(EC_DEPS_THREADS) && !defined(EC_DEPS_THREADS_DONE) && EC_THREADS
#define EC_DEPS_THREADS_DONE
#include <pthread.h>
#include <limits.h>
typedef pthread_mutex_t ec_mutex;
typedef pthread_cond_t ec_cond;
typedef pthread_t ec_thread;
#define ec_mutex_init(m) pthread_mutex_init((m), NULL)
#define ec_mutex_destroy(m) pthread_mutex_destroy(m)
#define ec_mutex_lock(m) pthread_mutex_lock(m)
#define ec_mutex_unlock(m) pthread_mutex_unlock(m)
#define ec_cond_init(c) pthread_cond_init((c), NULL)
#define ec_cond_destroy(c) pthread_cond_destroy(c)
#define ec_cond_wait(c, m) pthread_cond_wait((c), (m))
#define ec_cond_signal(c) pthread_cond_signal(c)
#define ec_cond_broadcast(c) pthread_cond_broadcast(c)
static inline int ec_thread_create(ec_thread *t, size_t stack_size,
                                   void *(*fn)(void *), void *arg)
{
    pthread_attr_t at;
    int e;
    if (stack_size == 0) return pthread_create(t, NULL, fn, arg);
    if (stack_size < (size_t)PTHREAD_STACK_MIN)
        stack_size = (size_t)PTHREAD_STACK_MIN;
    stack_size = (stack_size + 65535u) & ~(size_t)65535u; /* whole pages */
    if (pthread_attr_init(&at) != 0) return -1;
    e = pthread_attr_setstacksize(&at, stack_size);
    if (e == 0) e = pthread_create(t, &at, fn, arg);
    pthread_attr_destroy(&at);
    return e;
}
#define ec_thread_join(t) pthread_join((t), NULL)
#endif

#endif /* !EC_DEPS_HEADER */
