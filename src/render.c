/* SPDX-License-Identifier: MIT */
/*
 * The renderer: its creation within the ctx's memory budget, its
 * per-image buffers and outputs, its TF tables, and the public ec_render_*
 * entry points (the settings' defaults, create, destroy, set_output,
 * set_tf, check and run), each holding the renderer's in-use flag while
 * it runs. A frame is set up in frame_setup.c and rendered level by level
 * in levels.c.
 */
#include "render_internal.h"

/* A call refused because another one is running on the renderer: the
 * running call owns r->msg, so only the ctx hook hears of it. */
static ec_status busy_fail(const ec_render *r, const char *what)
{
    static const char *const msg[] = {
        "run: renderer in use (a render is running on it: from another "
        "thread, or this is its own level callback)",
        "set_tf: renderer in use (a render is running on it: from another "
        "thread, or this is its own level callback)",
        "destroy: renderer in use (a render is running on it: from another "
        "thread, or this is its own level callback)",
        "set_output: renderer in use (a render is running on it: from "
        "another thread, or this is its own level callback)",
        "set_class: renderer in use (a render is running on it: from "
        "another thread, or this is its own level callback)"};
    int i = what[0] == 'r' ? 0 : what[0] == 'd' ? 2 : what[0] == 'o' ? 3
            : what[4] == 'c' ? 4 : 1;
    if (r->ctx->error_fn)
        r->ctx->error_fn(r->ctx->error_user, EC_EBADSTATE, msg[i]);
    return EC_EBADSTATE;
}

/* The allocator of ec_render_create: the ctx's, refusing any allocation
 * that would take the renderer past the ctx's max_render_bytes. */
typedef struct budget {
    ec_allocator real;
    uint64_t limit;        /* 0: none */
    uint64_t used;
    int over;
} budget;

static void *budget_alloc(void *user, size_t size, size_t align)
{
    budget *b = (budget *)user;
    void *p;
    if (b->limit && ((uint64_t)size > b->limit ||
                     b->used > b->limit - (uint64_t)size)) {
        b->over = 1;
        return NULL;
    }
    p = b->real.alloc(b->real.user, size, align);
    if (p) b->used += size;
    return p;
}

static void budget_free(void *user, void *p)
{
    budget *b = (budget *)user;
    b->real.free(b->real.user, p);
}

void ec_render_desc_init_size(ec_render_desc *desc, size_t size)
{
    ec_render_desc dd, *d = &dd;
    ec_memset(d, 0, sizeof *d);
    d->struct_size = sizeof *d;
    d->width = 256;
    d->height = 256;
    d->outputs = EC_OUT_RGBA;
    ec__init_copy(desc, size, d, sizeof *d);
}

void ec_settings_init_size(ec_settings *out, size_t size)
{
    ec_settings ss, *s = &ss;
    ec_memset(s, 0, sizeof *s);
    s->struct_size = sizeof *s;
    s->method = EC_PROGRESSIVE;
    s->ns = 4;
    s->step = 0.0f;
    s->ert_eps = 1.0f / 256.0f;
    s->t_max = 0.0f;
    s->shade = 1;
    s->ka = 0.2f;
    s->kd = 0.8f;
    s->ks = 0.2f;
    s->shininess = 20.0f;
    s->k1 = 0.0f;
    s->k2 = 0.0f;
    s->isa = EC_ISA_AUTO;
    s->interp = EC_INTERP_TRILINEAR;
    s->precision = EC_PRECISION_FLOAT;
    s->max_level = -1;
    s->gradient = EC_GRADIENT_VOXEL;
    ec__init_copy(out, size, s, sizeof *s);
}

static void free_buffers(ec_render *r)
{
    const ec_ctx *c = r->ctx;
    int k;
    for (k = 0; k < 4; k++) ec__free(c, r->own[k]);
    ec__free(c, r->scratch);
    ec__free(c, r->sbtile);
    ec__free(c, r->sbdirty);
    ec__free(c, r->ws);
    ec__free(c, r->rowdirs);
    ec__tfc_free(r->tfc);
    r->tfc = NULL;
    if (r->shared)
        ec__count_add(&((ec_class *)(void *)r->shared)->users, -1);
    r->shared = NULL;
    ec__dist_free(c, &r->dist);
}

ec_status ec_render_create(ec_ctx *ctx, const ec_pyramid *pyr,
                           const ec_render_desc *desc, ec_render **out)
{
    ec_render_desc d;
    ec_render *r;
    size_t npix, n;
    ec_status st;
    int need_prog, need_paper, need_aux, need_cells, need_dist, need_ideal;
    size_t planes;
    const uint32_t all_methods = EC_METHODS_ALL;
    budget b;
    ec_ctx tc;             /* ctx whose allocations count against b */
    if (out) *out = NULL;
    if (!ctx) return EC_EINVAL;
    if (!pyr || !desc || !out)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "render: NULL argument");
    if (desc->struct_size < sizeof(size_t))
        return EC_CTX_FAIL(ctx, EC_EINVAL, "render: struct_size not set");
    ec_render_desc_init(&d);
    n = desc->struct_size < sizeof d ? desc->struct_size : sizeof d;
    ec_memcpy(&d, desc, n);
    if (d.width < 1 || d.height < 1 || d.width > EC_IMAGE_DIM_MAX ||
        d.height > EC_IMAGE_DIM_MAX)
        return EC_CTX_FAIL(ctx, EC_EINVAL,
                           "render: image %dx%d, each side must be 1..%d",
                           (int)d.width, (int)d.height, EC_IMAGE_DIM_MAX);
    if (d.outputs == 0) d.outputs = EC_OUT_RGBA;
    if (d.outputs & ~(uint32_t)(EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP |
                                EC_OUT_ALPHA))
        return EC_CTX_FAIL(ctx, EC_EINVAL, "render: unknown output bits 0x%x",
                           (unsigned)d.outputs);
    if (d.methods == 0) d.methods = EC_METHODS_DEFAULT;
    if (d.methods & ~all_methods)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "render: unknown method bits 0x%x",
                           (unsigned)d.methods);
    if (d.n_threads < 0 || d.n_threads > EC_THREADS_MAX)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "render: n_threads %d not in 0..256",
                           (int)d.n_threads);
    b.real = ctx->alloc;
    b.limit = ctx->max_render_bytes;
    b.used = 0;
    b.over = 0;
    tc = *ctx;
    tc.alloc.alloc = budget_alloc;
    tc.alloc.free = budget_free;
    tc.alloc.user = &b;
    tc.error_fn = NULL;
    r = (ec_render *)ec__calloc(&tc, 1, sizeof *r);
    if (!r) {
        if (b.over)
            return EC_CTX_FAIL(ctx, EC_EOVERFLOW,
                               "render: more than the ctx's max_render_bytes "
                               "%llu", (unsigned long long)b.limit);
        return EC_CTX_FAIL(ctx, EC_ENOMEM, "render: out of memory");
    }
    r->ctx = ctx;
    r->pyr = pyr;
    r->vol = pyr->vol;
    r->w = d.width;
    r->h = d.height;
    r->outputs = d.outputs;
    r->methods = d.methods;
    r->n_threads = d.n_threads < 1 ? 1 : d.n_threads;
    npix = (size_t)r->w * (size_t)r->h;
    need_prog = (d.methods & EC_METHOD_BIT(EC_PROGRESSIVE)) != 0;
    need_paper = (d.methods & EC_METHOD_BIT(EC_PROGRESSIVE_PAPER)) != 0;
    need_aux = need_prog || need_paper;
    need_dist = (d.methods & EC_METHOD_BIT(EC_DISTANCE)) != 0;
    need_ideal = (d.methods & EC_METHOD_BIT(EC_IDEAL)) != 0;
    /* progressive and distance: cell transparency bits */
    need_cells = (d.methods & EC_METHOD_BIT(EC_PROGRESSIVE)) || need_dist;
    /* every buffer counts against the budget; each one is checked before
     * it is allocated, so a renderer over the limit fails at the first
     * allocation that would pass it */
    if (d.outputs & EC_OUT_RGBA) r->rgba = (float *)ec__calloc(&tc, npix, 16);
    if ((d.outputs & EC_OUT_DEPTH) && !b.over)
        r->z = (float *)ec__calloc(&tc, npix, 4);
    if ((d.outputs & EC_OUT_SKIP) && !b.over)
        r->s = (float *)ec__calloc(&tc, npix, 4);
    if ((d.outputs & EC_OUT_ALPHA) && !b.over)
        r->a = (float *)ec__calloc(&tc, npix, 4);
    /* one frame runs one method: their per-pixel buffers share one
     * block of the largest need (floats a pixel) */
    planes = need_prog ? 5 : need_paper ? 2 : need_ideal ? 1 : 0;
    if (planes && !b.over)
        r->scratch = (float *)ec__calloc(&tc, npix, planes * sizeof(float));
    if (r->scratch) {
        if (need_prog) {
            r->sb = r->scratch;
            r->sbdir = r->scratch + npix;
        }
        if (need_aux) r->db = r->scratch;
        if (need_paper) r->dv = r->scratch + npix;
        if (need_ideal) r->kfirst = (int32_t *)(void *)r->scratch;
    }
    if (need_prog && !b.over)
        r->sbtile = (float *)ec__calloc(&tc, ec__startbuf_tiles(r->w, r->h), 4);
    if (need_prog && !b.over)
        r->sbdirty = (uint8_t *)ec__calloc(&tc, ec__startbuf_tiles(r->w, r->h), 1);
    if (!b.over)
        r->ws = (ec__wstats *)ec__calloc(&tc, (size_t)r->n_threads,
                                         sizeof(ec__wstats));
    if (!b.over)
        r->rowdirs = (float *)ec__calloc(&tc, (size_t)r->n_threads * 7,
                                         (size_t)r->w * sizeof(float));
    if (((d.outputs & EC_OUT_RGBA) && !r->rgba) ||
        ((d.outputs & EC_OUT_DEPTH) && !r->z) ||
        ((d.outputs & EC_OUT_SKIP) && !r->s) ||
        ((d.outputs & EC_OUT_ALPHA) && !r->a) ||
        (planes && !r->scratch) ||
        (need_prog && (!r->sbtile || !r->sbdirty)) || !r->ws ||
        !r->rowdirs)
        goto oom;
    r->cells = need_cells;
    if (need_dist &&
        ec__dist_alloc(&tc, pyr, r->n_threads, &r->dist) != EC_OK)
        goto oom;
    r->bytes = (size_t)b.used;
    r->own[0] = r->rgba;
    r->own[1] = r->z;
    r->own[2] = r->s;
    r->own[3] = r->a;
    r->rs[0] = 4 * (size_t)r->w;
    r->rs[1] = r->rs[2] = r->rs[3] = (size_t)r->w;
    st = ec__pool_create(ctx, r->n_threads, &r->pool);
    if (st != EC_OK) {
        int32_t nt = r->n_threads;
        free_buffers(r);
        ec__free(ctx, r);
        if (st == EC_ENOMEM)
            return EC_CTX_FAIL(ctx, st, "render: out of memory for the pool");
        return EC_CTX_FAIL(ctx, st, "render: could not start %d threads%s",
                           (int)nt, ctx->thread_start
                                        ? " (or a thread_start hook failed)"
                                        : "");
    }
    r->msg[0] = '\0';
    ec__count_add(&((ec_pyramid *)(void *)pyr)->users, 1);
    *out = r;
    return EC_OK;
oom:
    r->own[0] = r->rgba;
    r->own[1] = r->z;
    r->own[2] = r->s;
    r->own[3] = r->a;
    free_buffers(r);
    ec__free(ctx, r);
    if (b.over)
        return EC_CTX_FAIL(ctx, EC_EOVERFLOW,
                           "render: %dx%d with these methods needs more than "
                           "the ctx's max_render_bytes %llu",
                           (int)d.width, (int)d.height,
                           (unsigned long long)b.limit);
    return EC_CTX_FAIL(ctx, EC_ENOMEM, "render: out of memory for %dx%d buffers",
                       (int)d.width, (int)d.height);
}

const ec__frame *ec__render_frame(const ec_render *r) { return &r->fr; }

ec_status ec_render_destroy(ec_render *r)
{
    if (!r) return EC_OK;
    if (!ec__flag_try(&r->busy)) return busy_fail(r, "destroy");
    ec__count_add(&((ec_pyramid *)(void *)r->pyr)->users, -1);
    ec__pool_destroy(r->pool);
    free_buffers(r);
    ec__free(r->ctx, r);
    return EC_OK;
}

const char *ec_render_last_error(const ec_render *r)
{
    return r ? r->msg : "";
}

ec_status ec_render_set_output(ec_render *r, uint32_t which, float *buf,
                               size_t row_bytes)
{
    static const uint32_t bits[4] = {EC_OUT_RGBA, EC_OUT_DEPTH, EC_OUT_SKIP,
                                     EC_OUT_ALPHA};
    float **cur[4];
    size_t ch, packed;
    int k;
    ec_status s = EC_OK;
    if (!r) return EC_EINVAL;
    if (!ec__flag_try(&r->busy)) return busy_fail(r, "output");
    cur[0] = &r->rgba;
    cur[1] = &r->z;
    cur[2] = &r->s;
    cur[3] = &r->a;
    for (k = 0; k < 4 && bits[k] != which; k++) {}
    if (k == 4) {
        s = R_FAIL(r, EC_EINVAL, "set_output: which must be one EC_OUT_* bit");
    } else if (!(r->outputs & which)) {
        s = R_FAIL(r, EC_EINVAL,
                   "set_output: output 0x%x not requested at create time",
                   (unsigned)which);
    } else {
        ch = k == 0 ? 4 : 1;
        packed = ch * (size_t)r->w * sizeof(float);
        if (!buf) {
            *cur[k] = r->own[k];
            r->rs[k] = ch * (size_t)r->w;
        } else if (((uintptr_t)buf % sizeof(float)) != 0 ||
                   (row_bytes != 0 &&
                    (row_bytes < packed || row_bytes % sizeof(float) != 0))) {
            s = R_FAIL(r, EC_EINVAL,
                       "set_output: buffer not float-aligned, or row stride "
                       "%zu not a multiple of 4 of at least %zu bytes",
                       row_bytes, packed);
        } else {
            *cur[k] = buf;
            r->rs[k] = (row_bytes ? row_bytes : packed) / sizeof(float);
        }
    }
    ec__flag_clear(&r->busy);
    return s;
}

const float *ec_render_output(const ec_render *r, uint32_t which)
{
    if (!r) return NULL;
    switch (which) {
    case EC_OUT_RGBA: return r->rgba;
    case EC_OUT_DEPTH: return r->z;
    case EC_OUT_SKIP: return r->s;
    case EC_OUT_ALPHA: return r->a;
    default: return NULL;
    }
}

/* The budget allocator for what the renderer adds to its r->bytes: the
 * ctx's max_render_bytes less what it holds already. */
static void budget_for(const ec_ctx *ctx, size_t held, budget *b, ec_ctx *tc)
{
    b->real = ctx->alloc;
    b->limit = 0;
    if (ctx->max_render_bytes)
        /* 1: nothing fits (0 would mean no limit) */
        b->limit = (uint64_t)held < ctx->max_render_bytes
                   ? ctx->max_render_bytes - (uint64_t)held : 1;
    b->used = 0;
    b->over = 0;
    *tc = *ctx;
    tc->alloc.alloc = budget_alloc;
    tc->alloc.free = budget_free;
    tc->alloc.user = b;
    tc->error_fn = NULL;
}

static ec_status set_tf_locked(ec_render *r, const ec_tf *tf)
{
    ec__tfc_tables t;
    ec_class *fresh = NULL;
    budget b;
    ec_ctx tc;
    if (!tf) return R_FAIL(r, EC_EINVAL, "set_tf: tf is NULL");
    /* the classification arrays are kept across TFs; the tables are new
     * (the previous ones are freed once these are in) */
    budget_for(r->ctx, r->bytes + (r->tfc ? r->tfc->bits_bytes : 0), &b, &tc);
    if (!r->tfc) {
        if (ec__tfc_alloc(&tc, r->pyr, r->cells, r->n_threads, &fresh) !=
            EC_OK)
            goto fail;
        fresh->bits_bytes = (size_t)b.used;
    }
    if (ec__tfc_tables_alloc(&tc, tf->m, 1, &t) != EC_OK) {
        ec__tfc_free(fresh);
        goto fail;
    }
    if ((r->methods & EC_METHOD_BIT(EC_DISTANCE)) && !r->dist.d &&
        ec__dist_alloc(&tc, r->pyr, r->n_threads, &r->dist) != EC_OK) {
        /* after a shared map: the renderer's own again */
        ec__tfc_tables_free(&tc, &t);
        ec__tfc_free(fresh);
        goto fail;
    }
    if (fresh) {
        fresh->ctx = r->ctx;   /* freed through the ctx, as every buffer */
        r->tfc = fresh;
    }
    ec__tfc_set_tables(r->tfc, &t, tf);
    if (r->shared)
        ec__count_add(&((ec_class *)(void *)r->shared)->users, -1);
    r->shared = NULL;
    r->dist_valid = 0;
    return EC_OK;
fail:
    if (b.over)
        return R_FAIL(r, EC_EOVERFLOW,
                      "set_tf: its tables and classification would take the "
                      "renderer past the ctx's max_render_bytes %llu",
                      (unsigned long long)r->ctx->max_render_bytes);
    return R_FAIL(r, EC_ENOMEM, "set_tf: out of memory");
}

ec_status ec_render_set_tf(ec_render *r, const ec_tf *tf)
{
    ec_status s;
    if (!r) return EC_EINVAL;
    if (!ec__flag_try(&r->busy)) return busy_fail(r, "set_tf");
    s = set_tf_locked(r, tf);
    ec__flag_clear(&r->busy);
    return s;
}

/* ------------------------------------------------ shared classification */

ec_status ec_class_create(ec_ctx *ctx, const ec_pyramid *pyr, const ec_tf *tf,
                          float step, uint32_t methods, ec_class **out)
{
    const ec_volume *v;
    ec_class *c = NULL;
    ec__tfc_tables t;
    ec__pool *pool = NULL;
    budget b;
    ec_ctx tc;
    float s_min, dt_f;
    double lref;
    uint32_t fpu;
    int cells;
    if (out) *out = NULL;
    if (!ctx) return EC_EINVAL;
    if (!pyr || !tf || !out)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "class: NULL argument");
    if (!(step == step && step - step == 0.0f))
        return EC_CTX_FAIL(ctx, EC_ENONFINITE, "class: step not finite");
    if (step < 0.0f)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "class: step %g < 0", (double)step);
    if (methods & ~(uint32_t)EC_METHODS_ALL)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "class: unknown method bits 0x%x",
                           (unsigned)methods);
    if (methods == 0) methods = EC_METHODS_DEFAULT;
    cells = (methods & (EC_METHOD_BIT(EC_PROGRESSIVE) |
                        EC_METHOD_BIT(EC_DISTANCE))) != 0;
    /* the step and reference length as a frame derives them */
    v = pyr->vol;
    s_min = v->s[0];
    if (v->s[1] < s_min) s_min = v->s[1];
    if (v->s[2] < s_min) s_min = v->s[2];
    dt_f = step > 0.0f ? step : 0.5f * s_min;
    lref = tf->l_ref > 0.0f ? (double)tf->l_ref : (double)s_min;
    budget_for(ctx, 0, &b, &tc);
    if (ec__tfc_alloc(&tc, pyr, cells, 1, &c) != EC_OK) goto fail;
    c->bits_bytes = (size_t)b.used;
    if (ec__tfc_tables_alloc(&tc, tf->m, 0, &t) != EC_OK) goto fail;
    c->ctx = ctx;
    ec__tfc_set_tables(c, &t, tf);
    if (ec__pool_create(ctx, 1, &pool) != EC_OK) goto fail;
    /* in a frame's FPU mode, as a renderer's own classification */
    fpu = ec__fpu_enter();
    ec__tfc_prepare(c, tf->rgba, (double)dt_f, lref, pool);
    ec__fpu_leave(fpu);
    if (methods & EC_METHOD_BIT(EC_DISTANCE)) {
        /* the map too, so that distance renderers need none of their own */
        ec__dist d;
        if (ec__dist_alloc(&tc, pyr, 1, &d) != EC_OK) {
            ec__pool_destroy(pool);
            goto fail;
        }
        fpu = ec__fpu_enter();
        ec__dist_build(pyr, &c->c, &d, pool);
        ec__fpu_leave(fpu);
        c->dmap = d.d;
        c->dmap_bytes = d.bytes - (size_t)(d.line * 5 * sizeof(int32_t));
        ec__free(ctx, d.scratch);
    }
    ec__pool_destroy(pool);
    c->dt_f = dt_f;
    c->shared = 1;
    /* immutable from here: the per-worker scratch of classifying goes */
    ec__free(ctx, c->c.scratch_id);
    ec__free(ctx, c->c.scratch_line);
    c->c.scratch_id = NULL;
    c->c.scratch_line = NULL;
    ec__count_add(&((ec_pyramid *)(void *)pyr)->users, 1);
    *out = c;
    return EC_OK;
fail:
    if (c) c->ctx = ctx;
    ec__tfc_free(c);
    if (b.over)
        return EC_CTX_FAIL(ctx, EC_EOVERFLOW,
                           "class: more than the ctx's max_render_bytes %llu",
                           (unsigned long long)b.limit);
    return EC_CTX_FAIL(ctx, EC_ENOMEM, "class: out of memory");
}

ec_status ec_class_destroy(ec_class *c)
{
    int32_t n;
    const ec_pyramid *pyr;
    if (!c) return EC_OK;
    n = ec__count_get(&c->users);
    if (n != 0)
        return EC_CTX_FAIL((ec_ctx *)(void *)c->ctx, EC_EBADSTATE,
                           "class_destroy: %d renderer%s still use%s it",
                           (int)n, n == 1 ? "" : "s", n == 1 ? "s" : "");
    pyr = c->pyr;
    ec__tfc_free(c);
    ec__count_add(&((ec_pyramid *)(void *)pyr)->users, -1);
    return EC_OK;
}

static ec_status set_class_locked(ec_render *r, const ec_class *c)
{
    if (!c) return R_FAIL(r, EC_EINVAL, "set_class: class is NULL");
    if (c->pyr != r->pyr)
        return R_FAIL(r, EC_EINVAL,
                      "set_class: the classification is of another pyramid");
    if (r->cells && !c->c.cell_t)
        return R_FAIL(r, EC_EINVAL,
                      "set_class: the renderer's methods need cell bits "
                      "(progressive, distance): create the classification "
                      "with those methods");
    if ((r->methods & EC_METHOD_BIT(EC_DISTANCE)) && !c->dmap)
        return R_FAIL(r, EC_EINVAL,
                      "set_class: the renderer's methods include distance, "
                      "whose map the classification does not hold: create "
                      "it with EC_DISTANCE in its methods");
    if (c == r->shared) return EC_OK;
    ec__count_add(&((ec_class *)(void *)c)->users, 1);
    if (r->shared)
        ec__count_add(&((ec_class *)(void *)r->shared)->users, -1);
    r->shared = c;
    ec__tfc_free(r->tfc);
    r->tfc = NULL;
    /* the shared map replaces the renderer's own */
    ec__dist_free(r->ctx, &r->dist);
    r->dist_valid = 0;
    return EC_OK;
}

ec_status ec_render_set_class(ec_render *r, const ec_class *c)
{
    ec_status s;
    if (!r) return EC_EINVAL;
    if (!ec__flag_try(&r->busy)) return busy_fail(r, "set_class");
    s = set_class_locked(r, c);
    ec__flag_clear(&r->busy);
    return s;
}

ec_status ec_render_check(ec_render *r, const ec_camera *cam,
                          const ec_settings *settings)
{
    ec_settings st;
    ec__camera c;
    const char *why;
    ec_status s;
    uint32_t fpu;
    if (!r) return EC_EINVAL;
    if (!ec__flag_try(&r->busy)) return busy_fail(r, "run");
    if (!cam) s = R_FAIL(r, EC_EINVAL, "run: camera is NULL");
    else s = ec__copy_settings(r, settings, &st);
    /* in the FPU mode of a frame (denormals read as zero), as run does */
    fpu = ec__fpu_enter();
    if (s == EC_OK) {
        s = ec__camera_setup(&c, cam, r->w, r->h, &why);
        if (s != EC_OK) s = R_FAIL(r, s, "%s", why);
    }
    if (s == EC_OK) s = ec__validate_settings(r, &st, &c);
    ec__fpu_leave(fpu);
    ec__flag_clear(&r->busy);
    return s;
}

ec_status ec_render_run(ec_render *r, const ec_camera *cam,
                        const ec_settings *settings, ec_level_fn fn, void *user,
                        ec_frame_stats *stats)
{
    ec_status s;
    if (!r) return EC_EINVAL;
    if (!ec__flag_try(&r->busy)) return busy_fail(r, "run");
    s = ec__run_locked(r, cam, settings, fn, user, stats);
    ec__flag_clear(&r->busy);
    return s;
}
