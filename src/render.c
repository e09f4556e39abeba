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
        "another thread, or this is its own level callback)"};
    int i = what[0] == 'r' ? 0 : what[0] == 's' ? 1 : what[0] == 'd' ? 2 : 3;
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
    ec__free(c, r->tf_raw);
    ec__free(c, r->tf_table);
    ec__free(c, r->tf_tmp);
    ec__free(c, r->tf_alpha2);
    ec__free(c, r->ws);
    ec__free(c, r->rowdirs);
    ec__class_free(c, &r->cls);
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
    if (ec__class_alloc(&tc, pyr, need_cells, r->n_threads, &r->cls) != EC_OK)
        goto oom;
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
        return EC_CTX_FAIL(ctx, st, "render: could not start %d threads",
                           (int)nt);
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

static ec_status set_tf_locked(ec_render *r, const ec_tf *tf)
{
    float *raw, *tab, *tmp, *a2;
    int32_t *nzc, *zrun;
    size_t n, need;
    if (!tf) return R_FAIL(r, EC_EINVAL, "set_tf: tf is NULL");
    n = 4 * (size_t)tf->m;
    /* 3 tables of n floats, the prefix counts, the zero runs, the pairs */
    need = (3 * n + 2 * (size_t)tf->m) * sizeof(float) +
           (2 * (size_t)tf->m + 2) * sizeof(int32_t);
    if (r->ctx->max_render_bytes &&
        (uint64_t)r->bytes + (uint64_t)need > r->ctx->max_render_bytes)
        return R_FAIL(r, EC_EOVERFLOW,
                      "set_tf: %zu bytes of tables would take the renderer "
                      "past the ctx's max_render_bytes %llu",
                      need, (unsigned long long)r->ctx->max_render_bytes);
    raw = (float *)ec__calloc(r->ctx, n, sizeof(float));
    tab = (float *)ec__calloc(r->ctx, n, sizeof(float));
    tmp = (float *)ec__calloc(r->ctx, n, sizeof(float));
    nzc = (int32_t *)ec__calloc(r->ctx, (size_t)tf->m + 2, sizeof(int32_t));
    zrun = (int32_t *)ec__calloc(r->ctx, (size_t)tf->m, sizeof(int32_t));
    a2 = (float *)ec__calloc(r->ctx, 2 * (size_t)tf->m, sizeof(float));
    if (!raw || !tab || !tmp || !nzc || !zrun || !a2) {
        ec__free(r->ctx, a2);
        ec__free(r->ctx, zrun);
        ec__free(r->ctx, raw);
        ec__free(r->ctx, tab);
        ec__free(r->ctx, tmp);
        ec__free(r->ctx, nzc);
        return R_FAIL(r, EC_ENOMEM, "set_tf: out of memory");
    }
    ec_memcpy(raw, tf->rgba, n * sizeof(float));
    ec__free(r->ctx, r->tf_raw);
    ec__free(r->ctx, r->tf_table);
    ec__free(r->ctx, r->tf_tmp);
    ec__free(r->ctx, r->tf_alpha2);
    ec__free(r->ctx, r->cls.nzc);
    ec__free(r->ctx, r->cls.zrun);
    r->cls.zrun = zrun;
    r->tf_raw = raw;
    r->tf_table = tab;
    r->tf_tmp = tmp;
    r->tf_alpha2 = a2;
    r->cls.nzc = nzc;
    r->tf_m = tf->m;
    r->tf_lo = tf->lo;
    r->tf_hi = tf->hi;
    r->tf_lref = tf->l_ref;
    r->tf_dt = 0.0;
    r->class_valid = 0;
    r->dist_valid = 0;
    r->tf_bytes = need;
    return EC_OK;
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
