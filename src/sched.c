/* SPDX-License-Identifier: MIT */
/*
 * A small persistent worker pool: threads are created with the renderer
 * and joined when it is destroyed, never per frame. A job is a range of
 * items claimed one at a time under a mutex; the calling thread works too.
 * The threads, mutex and condition variables are ec_deps.h's. Each worker
 * runs the ctx's thread_start hook first; ec__pool_create waits for every
 * hook's answer. With EC_THREADS=0 the pool runs everything on the caller
 * and the build has no thread symbols.
 */
#define _POSIX_C_SOURCE 200809L
#define EC_DEPS_THREADS
#include "pool.h"
#include "ctx.h"
#include "cpu.h"

#if EC_THREADS

struct ec__pool {
    const ec_ctx *ctx;
    int32_t n_threads;          /* including the caller */
    ec_thread *th;
    int32_t n_started;
    ec_mutex mu;
    ec_cond cv_work, cv_done;
    ec__job_fn fn;
    void *arg;
    int32_t n_items, next, active;
    uint64_t gen;
    int quit;
    int32_t n_hooked, hook_failed; /* thread_start hooks returned, failed */
};

typedef struct worker_arg {
    ec__pool *p;
    int32_t id;
} worker_arg;

static void drain(ec__pool *p, int32_t id)
{
    for (;;) {
        int32_t item;
        ec_mutex_lock(&p->mu);
        item = p->next < p->n_items ? p->next++ : -1;
        ec_mutex_unlock(&p->mu);
        if (item < 0) return;
        p->fn(p->arg, id, item);
    }
}

static void *worker(void *va)
{
    worker_arg *wa = (worker_arg *)va;
    ec__pool *p = wa->p;
    int32_t id = wa->id;
    uint64_t seen = 0;
    uint32_t fpu;
    if (p->ctx->thread_start) {
        int32_t e = p->ctx->thread_start(p->ctx->thread_user, id);
        ec_mutex_lock(&p->mu);
        if (e != 0) p->hook_failed = 1;
        p->n_hooked++;
        ec_cond_signal(&p->cv_done);
        ec_mutex_unlock(&p->mu);
    }
    fpu = ec__fpu_enter();
    for (;;) {
        ec_mutex_lock(&p->mu);
        while (!p->quit && p->gen == seen) ec_cond_wait(&p->cv_work, &p->mu);
        if (p->quit) {
            ec_mutex_unlock(&p->mu);
            break;
        }
        seen = p->gen;
        p->active++;
        ec_mutex_unlock(&p->mu);
        drain(p, id);
        ec_mutex_lock(&p->mu);
        if (--p->active == 0) ec_cond_signal(&p->cv_done);
        ec_mutex_unlock(&p->mu);
    }
    ec__fpu_leave(fpu);
    return NULL;
}

/* The worker args live right after the thread handles. */
ec_status ec__pool_create(const ec_ctx *ctx, int32_t n_threads, ec__pool **out)
{
    ec__pool *p;
    worker_arg *wa;
    int32_t i;
    *out = NULL;
    if (n_threads < 1) n_threads = 1;
    p = (ec__pool *)ec__calloc(ctx, 1, sizeof *p);
    if (!p) return EC_ENOMEM;
    p->ctx = ctx;
    p->n_threads = n_threads;
    if (n_threads > 1) {
        p->th = (ec_thread *)ec__calloc(ctx, (size_t)n_threads,
                                        sizeof(ec_thread) + sizeof(worker_arg));
        if (!p->th) {
            ec__free(ctx, p);
            return EC_ENOMEM;
        }
        if (ec_mutex_init(&p->mu) != 0) goto fail_mu;
        if (ec_cond_init(&p->cv_work) != 0) goto fail_cv1;
        if (ec_cond_init(&p->cv_done) != 0) goto fail_cv2;
        wa = (worker_arg *)(void *)(p->th + n_threads);
        for (i = 1; i < n_threads; i++) {
            wa[i].p = p;
            wa[i].id = i;
            if (ec_thread_create(&p->th[i], (size_t)ctx->thread_stack_size,
                                 worker, &wa[i]) != 0) {
                ec__pool_destroy(p);
                return EC_ETHREAD;
            }
            p->n_started++;
        }
        if (ctx->thread_start) {
            int failed;
            ec_mutex_lock(&p->mu);
            while (p->n_hooked < p->n_started)
                ec_cond_wait(&p->cv_done, &p->mu);
            failed = p->hook_failed;
            ec_mutex_unlock(&p->mu);
            if (failed) {
                ec__pool_destroy(p);
                return EC_ETHREAD;
            }
        }
    }
    *out = p;
    return EC_OK;
fail_cv2:
    ec_cond_destroy(&p->cv_work);
fail_cv1:
    ec_mutex_destroy(&p->mu);
fail_mu:
    ec__free(ctx, p->th);
    ec__free(ctx, p);
    return EC_ETHREAD;
}

void ec__pool_run(ec__pool *p, ec__job_fn fn, void *arg, int32_t n_items)
{
    int32_t i;
    if (p->n_threads <= 1) {
        for (i = 0; i < n_items; i++) fn(arg, 0, i);
        return;
    }
    ec_mutex_lock(&p->mu);
    p->fn = fn;
    p->arg = arg;
    p->n_items = n_items;
    p->next = 0;
    p->gen++;
    ec_cond_broadcast(&p->cv_work);
    ec_mutex_unlock(&p->mu);
    drain(p, 0);
    ec_mutex_lock(&p->mu);
    while (p->active > 0 || p->next < p->n_items)
        ec_cond_wait(&p->cv_done, &p->mu);
    ec_mutex_unlock(&p->mu);
}

void ec__pool_destroy(ec__pool *p)
{
    int32_t i;
    if (!p) return;
    if (p->n_threads > 1) {
        ec_mutex_lock(&p->mu);
        p->quit = 1;
        ec_cond_broadcast(&p->cv_work);
        ec_mutex_unlock(&p->mu);
        for (i = 1; i <= p->n_started; i++) ec_thread_join(p->th[i]);
        ec_cond_destroy(&p->cv_done);
        ec_cond_destroy(&p->cv_work);
        ec_mutex_destroy(&p->mu);
        ec__free(p->ctx, p->th);
    }
    ec__free(p->ctx, p);
}

#else /* no threads */

struct ec__pool {
    const ec_ctx *ctx;
};

ec_status ec__pool_create(const ec_ctx *ctx, int32_t n_threads, ec__pool **out)
{
    ec__pool *p;
    (void)n_threads;
    *out = NULL;
    p = (ec__pool *)ec__calloc(ctx, 1, sizeof *p);
    if (!p) return EC_ENOMEM;
    p->ctx = ctx;
    *out = p;
    return EC_OK;
}

void ec__pool_run(ec__pool *p, ec__job_fn fn, void *arg, int32_t n_items)
{
    int32_t i;
    (void)p;
    for (i = 0; i < n_items; i++) fn(arg, 0, i);
}

void ec__pool_destroy(ec__pool *p)
{
    if (p) ec__free(p->ctx, p);
}

#endif
