/* SPDX-License-Identifier: MIT */
/*
 * A port's ec_deps.h, for make deps-gate: every name src/ec_deps.h
 * defines, mapped to an external port_* function, with only the
 * freestanding headers (float.h, stdarg.h, stddef.h, stdint.h) and the
 * compiler's builtins. The core compiled with
 * -DEC_DEPS_HEADER='"port_deps.h"' must then leave nothing undefined but
 * port_* and the compiler-runtime symbols docs/PORTING.md lists: the
 * proof that a port replaces that one file. Never linked.
 */
#ifndef PORT_DEPS_H
#define PORT_DEPS_H

#include <float.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

/* libc */
void *port_memcpy(void *d, const void *s, size_t n);
void *port_memset(void *d, int c, size_t n);
int port_strcmp(const char *a, const char *b);
int port_vsnprintf(char *buf, size_t n, const char *fmt, va_list ap);
#define ec_memcpy port_memcpy
#define ec_memset port_memset
#define ec_strcmp port_strcmp
#define ec_vsnprintf port_vsnprintf

/* libm */
float port_sqrtf(float x);
double port_sqrt(double x);
float port_fabsf(float x);
double port_fabs(double x);
double port_floor(double x);
double port_ceil(double x);
double port_ldexp(double x, int e);
float port_nextafterf(float x, float y);
float port_powf(float x, float y);
#define ec_sqrtf port_sqrtf
#define ec_sqrt port_sqrt
#define ec_fabsf port_fabsf
#define ec_fabs port_fabs
#define ec_floor port_floor
#define ec_ceil port_ceil
#define ec_ldexp port_ldexp
#define ec_nextafterf port_nextafterf
#define ec_powf port_powf
/* the macros of math.h the core uses */
#define INFINITY (__builtin_inff())
#define NAN (__builtin_nanf(""))
#define isnan(x) __builtin_isnan(x)
#define isinf(x) __builtin_isinf(x)
#define isfinite(x) __builtin_isfinite(x)

/* default allocator and clock */
void *port_aligned_alloc(size_t size, size_t align);
void port_aligned_free(void *p);
double port_clock_ms(void);
#define ec_aligned_alloc port_aligned_alloc
#define ec_aligned_free port_aligned_free
#ifndef EC_CLOCK
#define EC_CLOCK 1
#endif
#define ec_clock_ms port_clock_ms

/* threads */
typedef struct port_mutex { void *impl[8]; } ec_mutex;
typedef struct port_cond { void *impl[8]; } ec_cond;
typedef struct port_thread { void *impl; } ec_thread;
int port_mutex_init(ec_mutex *m);
int port_mutex_destroy(ec_mutex *m);
int port_mutex_lock(ec_mutex *m);
int port_mutex_unlock(ec_mutex *m);
int port_cond_init(ec_cond *c);
int port_cond_destroy(ec_cond *c);
int port_cond_wait(ec_cond *c, ec_mutex *m);
int port_cond_signal(ec_cond *c);
int port_cond_broadcast(ec_cond *c);
int port_thread_create(ec_thread *t, size_t stack_size, void *(*fn)(void *),
                       void *arg);
int port_thread_join(ec_thread t);
#define ec_mutex_init port_mutex_init
#define ec_mutex_destroy port_mutex_destroy
#define ec_mutex_lock port_mutex_lock
#define ec_mutex_unlock port_mutex_unlock
#define ec_cond_init port_cond_init
#define ec_cond_destroy port_cond_destroy
#define ec_cond_wait port_cond_wait
#define ec_cond_signal port_cond_signal
#define ec_cond_broadcast port_cond_broadcast
#define ec_thread_create port_thread_create
#define ec_thread_join port_thread_join

#endif /* PORT_DEPS_H */
