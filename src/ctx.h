/* SPDX-License-Identifier: MIT */
/*
 * The library context (ctx.c): struct ec_ctx, the allocation helpers,
 * failure reporting (ec__fail, EC_CTX_FAIL) and the copy at the end of
 * every *_init_size.
 */
#ifndef EC_CTX_H
#define EC_CTX_H

#include "internal.h"

struct ec_ctx {
    ec_allocator alloc;
    ec_error_fn error_fn;
    void *error_user;
    uint64_t max_volume_bytes;
    uint64_t max_render_bytes;
    int32_t max_dim;
    ec_thread_fn thread_start;
    void *thread_user;
    uint64_t thread_stack_size;
    ec_clock_fn clock_fn;
    void *clock_user;
    char msg[EC_MSG_SIZE];
};

/* The end of every *_init_size: copies the defaults in full (full_size
 * bytes) into the caller's struct of size bytes, zeroing what the caller
 * has beyond full_size, and sets its struct_size (the first field) to
 * size. Nothing is written when size < sizeof(size_t). */
void ec__init_copy(void *dst, size_t size, const void *full, size_t full_size);

/* Milliseconds of the ctx's clock (its clock_fn, else ec_deps.h's
 * ec_clock_ms; 0 in an EC_CLOCK=0 build without a clock_fn). */
double ec__now_ms(const ec_ctx *ctx);

/* The default allocator: ec_deps.h's ec_aligned_alloc and
 * ec_aligned_free. */
void ec__libc_allocator(ec_allocator *a);
/* For the I/O part: the ctx's allocator, and a failure reported to the
 * ctx (last error and hook). */
void ec__ctx_allocator(const ec_ctx *ctx, ec_allocator *a);
void ec__ctx_report(ec_ctx *ctx, ec_status s, const char *msg);

void *ec__alloc(const ec_ctx *ctx, size_t size);
void *ec__calloc(const ec_ctx *ctx, size_t n, size_t size);
void ec__free(const ec_ctx *ctx, void *p);
/* Checked size_t multiply: 0 on overflow, else 1 and *out = a*b. */
int ec__mul_ok(size_t a, size_t b, size_t *out);

/* Records msg (printf-style) in buf and calls the ctx hook; returns s. */
ec_status ec__fail(const ec_ctx *ctx, char *buf, ec_status s, const char *fmt,
                   ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define EC_CTX_FAIL(ctx, s, ...) ec__fail((ctx), (ctx)->msg, (s), __VA_ARGS__)

#endif /* EC_CTX_H */
