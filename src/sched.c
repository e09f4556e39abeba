/* SPDX-License-Identifier: MIT */
/*
 * A small persistent worker pool: threads are created with the renderer
 * and joined when it is destroyed, never per frame. A job is a range of
 * items claimed one at a time under a mutex; the calling thread works too.
 * With EC_THREADS=0 the pool runs everything on the caller and the build
 * has no pthread symbols.
 */
#define _POSIX_C_SOURCE 200809L
#include "pool.h"
#include "ctx.h"
#include "cpu.h"

#if EC_THREADS
#include <pthread.h>

struct ec__pool {
    const ec_ctx *ctx;
    int32_t n_threads;          /* including the caller */
    pthread_t *th;
    int32_t n_started;
    pthread_mutex_t mu;
    pthread_cond_t cv_work, cv_done;
    ec__job_fn fn;
    void *arg;
    int32_t n_items, next, active;
    uint64_t gen;
    int quit;
};

typedef struct worker_arg {
    ec__pool *p;
    int32_t id;
} worker_arg;

static void drain(ec__pool *p, int32_t id)
{
    for (;;) {
        int32_t item;
        pthread_mutex_lock(&p->mu);
        item = p->next < p->n_items ? p->next++ : -1;
        pthread_mutex_unlock(&p->mu);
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
    uint32_t fpu = ec__fpu_enter();
    for (;;) {
        pthread_mutex_lock(&p->mu);
        while (!p->quit && p->gen == seen) pthread_cond_wait(&p->cv_work, &p->mu);
        if (p->quit) {
            pthread_mutex_unlock(&p->mu);
            break;
        }
        seen = p->gen;
        p->active++;
        pthread_mutex_unlock(&p->mu);
        drain(p, id);
        pthread_mutex_lock(&p->mu);
        if (--p->active == 0) pthread_cond_signal(&p->cv_done);
        pthread_mutex_unlock(&p->mu);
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
        p->th = (pthread_t *)ec__calloc(ctx, (size_t)n_threads,
                                        sizeof(pthread_t) + sizeof(worker_arg));
        if (!p->th) {
            ec__free(ctx, p);
            return EC_ENOMEM;
        }
        if (pthread_mutex_init(&p->mu, NULL) != 0) goto fail_mu;
        if (pthread_cond_init(&p->cv_work, NULL) != 0) goto fail_cv1;
        if (pthread_cond_init(&p->cv_done, NULL) != 0) goto fail_cv2;
        wa = (worker_arg *)(void *)(p->th + n_threads);
        for (i = 1; i < n_threads; i++) {
            wa[i].p = p;
            wa[i].id = i;
            if (pthread_create(&p->th[i], NULL, worker, &wa[i]) != 0) {
                ec__pool_destroy(p);
                return EC_ETHREAD;
            }
            p->n_started++;
        }
    }
    *out = p;
    return EC_OK;
fail_cv2:
    pthread_cond_destroy(&p->cv_work);
fail_cv1:
    pthread_mutex_destroy(&p->mu);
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
    pthread_mutex_lock(&p->mu);
    p->fn = fn;
    p->arg = arg;
    p->n_items = n_items;
    p->next = 0;
    p->gen++;
    pthread_cond_broadcast(&p->cv_work);
    pthread_mutex_unlock(&p->mu);
    drain(p, 0);
    pthread_mutex_lock(&p->mu);
    while (p->active > 0 || p->next < p->n_items)
        pthread_cond_wait(&p->cv_done, &p->mu);
    pthread_mutex_unlock(&p->mu);
}

void ec__pool_destroy(ec__pool *p)
{
    int32_t i;
    if (!p) return;
    if (p->n_threads > 1) {
        pthread_mutex_lock(&p->mu);
        p->quit = 1;
        pthread_cond_broadcast(&p->cv_work);
        pthread_mutex_unlock(&p->mu);
        for (i = 1; i <= p->n_started; i++) pthread_join(p->th[i], NULL);
        pthread_cond_destroy(&p->cv_done);
        pthread_cond_destroy(&p->cv_work);
        pthread_mutex_destroy(&p->mu);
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
