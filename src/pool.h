/* SPDX-License-Identifier: MIT */
/*
 * Worker pool (sched.c).
 */
#ifndef EC_POOL_H
#define EC_POOL_H

#include "internal.h"

/* sched.c */
typedef struct ec__pool ec__pool;
typedef void (*ec__job_fn)(void *arg, int32_t worker, int32_t item);
ec_status ec__pool_create(const ec_ctx *ctx, int32_t n_threads,
                          ec__pool **out);
/* Runs fn(arg, worker, item) for item in [0, n_items) on the caller and the
 * pool's workers; returns when all are done. worker is in [0, n_threads). */
void ec__pool_run(ec__pool *p, ec__job_fn fn, void *arg, int32_t n_items);
void ec__pool_destroy(ec__pool *p);

#endif /* EC_POOL_H */
