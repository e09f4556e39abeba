/* SPDX-License-Identifier: MIT */
/*
 * The renderer: per-image buffers, the TF state and its classification,
 * frame validation, and the level loop of the progressive methods.
 *
 * Level structure (SPEC 7): level 0 casts the pixels on the lattice of
 * interval Ns, each further level halves the interval and casts the pixels
 * new to its lattice. A new pixel's neighbours are the pixels of the
 * previous lattice nearest to it: left/right for a pixel on an even row,
 * above/below for one on an even column, the four diagonals otherwise.
 * Rays of one level read only rays of earlier levels, so a level can be
 * split over threads in any way and give the same image and statistics.
 *
 * Start distances:
 *   progressive        max over the neighbours of their corridor lengths
 *                      (docs/ALGORITHM.md), then a walk over transparent
 *                      cells and blocks, then sampling.
 *   progressive_paper  min over the neighbours of the paper's eq. (4)
 *                      depth d, from voxel-wise d_v and block-wise d_b.
 */
#include "render_internal.h"

struct ec_render {
    ec_ctx *ctx;
    const ec_pyramid *pyr;
    const ec_volume *vol;
    int32_t w, h;
    uint32_t outputs, methods;
    int32_t n_threads;
    float *rgba, *z, *s, *a;   /* the outputs written: own or the caller's */
    float *own[4];         /* the renderer's own rgba, z, s, a buffers */
    size_t rs[4];          /* row strides of rgba, z, s, a in floats */
    float *dv, *db;
    float *sb, *sbdir, *sbtile; /* progressive: the start buffer, its
                              per-pixel slab inputs and its tile bounds */
    uint8_t *sbdirty;
    int32_t *kfirst;
    ec__class cls;
    ec__dist dist;         /* distance map, allocated for EC_DISTANCE */
    int dist_valid;        /* the map matches the current classification */
    double classify_ms;    /* classification time of the current frame */
    /* TF */
    float *tf_raw, *tf_table, *tf_tmp;
    float *tf_alpha2;      /* opacity pairs of the corrected table */
    int32_t tf_m;
    float tf_lo, tf_hi, tf_lref;
    double tf_dt;          /* step the table is corrected for; 0 none */
    int class_valid;
    ec__pool *pool;
    ec__wstats *ws;
    float *rowdirs;        /* per worker: 6 planes of a row's directions */
    ec__frame fr;
    int32_t busy;          /* in use: a call is running on it (atomic) */
    size_t bytes;          /* held, without the TF tables */
    size_t tf_bytes;       /* held by the TF tables */
    char msg[EC_MSG_SIZE];
};

#define R_FAIL(r, st, ...) ec__fail((r)->ctx, (r)->msg, (st), __VA_ARGS__)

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
    ec__free(c, r->dv);
    ec__free(c, r->db);
    ec__free(c, r->sb);
    ec__free(c, r->sbdir);
    ec__free(c, r->sbtile);
    ec__free(c, r->sbdirty);
    ec__free(c, r->kfirst);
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
    int need_prog, need_paper, need_aux, need_cells, need_dist;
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
    if (need_paper && !b.over) r->dv = (float *)ec__calloc(&tc, npix, 4);
    if (need_aux && !b.over) r->db = (float *)ec__calloc(&tc, npix, 4);
    if (need_prog && !b.over) r->sb = (float *)ec__calloc(&tc, npix, 4);
    if (need_prog && !b.over) r->sbdir = (float *)ec__calloc(&tc, npix, 16);
    if (need_prog && !b.over)
        r->sbtile = (float *)ec__calloc(&tc, ec__startbuf_tiles(r->w, r->h), 4);
    if (need_prog && !b.over)
        r->sbdirty = (uint8_t *)ec__calloc(&tc, ec__startbuf_tiles(r->w, r->h), 1);
    if ((d.methods & EC_METHOD_BIT(EC_IDEAL)) && !b.over)
        r->kfirst = (int32_t *)ec__calloc(&tc, npix, 4);
    if (!b.over)
        r->ws = (ec__wstats *)ec__calloc(&tc, (size_t)r->n_threads,
                                         sizeof(ec__wstats));
    if (!b.over)
        r->rowdirs = (float *)ec__calloc(&tc, (size_t)r->n_threads * 6,
                                         (size_t)r->w * sizeof(float));
    if (((d.outputs & EC_OUT_RGBA) && !r->rgba) ||
        ((d.outputs & EC_OUT_DEPTH) && !r->z) ||
        ((d.outputs & EC_OUT_SKIP) && !r->s) ||
        ((d.outputs & EC_OUT_ALPHA) && !r->a) ||
        (need_paper && !r->dv) || (need_aux && !r->db) ||
        (need_prog && (!r->sb || !r->sbdir || !r->sbtile || !r->sbdirty)) ||
        ((d.methods & EC_METHOD_BIT(EC_IDEAL)) && !r->kfirst) || !r->ws ||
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

/* A one-time cost, reported as > 0 even below the clock's resolution so
 * that the stats say which frame paid it. */
static double positive_ms(double ms) { return ms > 1e-6 ? ms : 1e-6; }

/* Corrects the table for dt; reclassifies when the set of zero-opacity
 * entries changed (or was never classified), which also invalidates the
 * distance map, and records the time in r->classify_ms (0 otherwise). */
static void prepare_tf(ec_render *r, double dt, double lref)
{
    int32_t i;
    int same = r->class_valid;
    r->classify_ms = 0.0;
    if (r->tf_dt == dt && r->class_valid) return;
    ec__tf_correct(r->tf_raw, r->tf_m, dt, lref, r->tf_tmp);
    for (i = 0; i < r->tf_m && same; i++)
        same = (r->tf_tmp[4 * i + 3] == 0.0f) ==
               (r->tf_table[4 * i + 3] == 0.0f);
    {
        float *x = r->tf_table;
        r->tf_table = r->tf_tmp;
        r->tf_tmp = x;
    }
    r->tf_dt = dt;
    ec__tf_alpha_pairs(r->tf_table, r->tf_m, r->tf_alpha2);
    r->fr.tf.table = r->tf_table;
    r->fr.tf.alpha2 = r->tf_alpha2;
    r->fr.tf.m = r->tf_m;
    r->fr.tf.lo = r->tf_lo;
    r->fr.tf.scale = (float)((double)(r->tf_m - 1) /
                             ((double)r->tf_hi - (double)r->tf_lo));
    r->fr.tf.xmax = (float)(r->tf_m - 1);
    r->fr.tf_scale_d = (double)(r->tf_m - 1) /
                       ((double)r->tf_hi - (double)r->tf_lo);
    if (!same) {
        double t0 = ec__now_ms();
        ec__classify(r->pyr, &r->fr.tf, &r->cls, r->pool);
        r->class_valid = 1;
        r->dist_valid = 0;
        r->classify_ms = positive_ms(ec__now_ms() - t0);
    }
}

static int finite_f(float x) { return x == x && x - x == 0.0f; }

/* ------------------------------------------------------------ pixels */

typedef struct level_job {
    ec_render *r;
    int32_t s;             /* interval of this level */
    int32_t first;         /* 1: level 0 (or a single-level method) */
    int32_t pass;          /* 0 ideal pre-pass, 1 render */
} level_job;

static void put(const ec__frame *fr, int32_t x, int32_t y,
                const ec__ray_out *o)
{
    size_t xs = (size_t)x, ys = (size_t)y;
    /* the colour channels are ec__march's dst */
    if (fr->rgba) fr->rgba[ys * fr->rgba_rs + 4 * xs + 3] = o->alpha;
    if (fr->z) fr->z[ys * fr->z_rs + xs] = o->z;
    if (fr->s) fr->s[ys * fr->s_rs + xs] = o->s;
    if (fr->alpha) fr->alpha[ys * fr->alpha_rs + xs] = o->alpha;
}

/* Previous-lattice neighbours of a new pixel at interval s. */
static int neighbours(const ec__frame *fr, int32_t x, int32_t y, int32_t s,
                      int32_t nx[4], int32_t ny[4])
{
    int32_t s2 = 2 * s, cand[4][2], nc = 0, n = 0, i;
    int xo = (x % s2) != 0, yo = (y % s2) != 0;
    if (xo && !yo) {
        cand[0][0] = x - s; cand[0][1] = y;
        cand[1][0] = x + s; cand[1][1] = y;
        nc = 2;
    } else if (!xo && yo) {
        cand[0][0] = x; cand[0][1] = y - s;
        cand[1][0] = x; cand[1][1] = y + s;
        nc = 2;
    } else {
        cand[0][0] = x - s; cand[0][1] = y - s;
        cand[1][0] = x + s; cand[1][1] = y - s;
        cand[2][0] = x - s; cand[2][1] = y + s;
        cand[3][0] = x + s; cand[3][1] = y + s;
        nc = 4;
    }
    for (i = 0; i < nc; i++)
        if (cand[i][0] >= 0 && cand[i][0] < fr->w && cand[i][1] >= 0 &&
            cand[i][1] < fr->h) {
            nx[n] = cand[i][0];
            ny[n] = cand[i][1];
            n++;
        }
    return n;
}

/* The start that the previous lattice certifies for the ray of pixel
 * (x, y), new at interval s (Lemma 2; one certificate is enough): the
 * longest corridor of its neighbours (those of neighbours(): x - s and
 * y - s are always in the image), cut at the cap of their offset. */
static double neighbour_start(const ec__frame *fr, int32_t x, int32_t y,
                              int32_t s)
{
    const float *db = fr->db;
    const size_t w = (size_t)fr->w, i = (size_t)y * w + (size_t)x;
    const size_t ss = (size_t)s, sw = ss * w;
    const int xo = (x % (2 * s)) != 0, yo = (y % (2 * s)) != 0;
    const int xp = x + s < fr->w, yp = y + s < fr->h;
    float m;
    double cap;
    if (xo && !yo) {
        m = db[i - ss];
        if (xp && db[i + ss] > m) m = db[i + ss];
        cap = fr->lcap[0];
    } else if (!xo && yo) {
        m = db[i - sw];
        if (yp && db[i + sw] > m) m = db[i + sw];
        cap = fr->lcap[0];
    } else {
        m = db[i - sw - ss];
        if (xp && db[i - sw + ss] > m) m = db[i - sw + ss];
        if (yp && db[i + sw - ss] > m) m = db[i + sw - ss];
        if (xp && yp && db[i + sw + ss] > m) m = db[i + sw + ss];
        cap = fr->lcap[1];
    }
    return (double)m < cap ? (double)m : cap;
}

static double paper_depth(const ec__frame *fr, size_t i)
{
    double dv = fr->dv[i], db = fr->db[i];
    if (dv <= fr->r_v) return dv;
    if (db <= fr->r_b) return db;
    return fr->r_b;
}

static void cast_pixel(const level_job *job, int32_t x, int32_t y,
                       const float d[3], const float ud[3], ec__shadeq *sq,
                       ec__wstats *ws)
{
    const ec__frame *fr = &job->r->fr;
    size_t i = (size_t)y * (size_t)fr->w + (size_t)x;
    float *dst = fr->rgba ? fr->rgba + (size_t)y * fr->rgba_rs + 4 * (size_t)x
                          : NULL;
    ec__ray ray;
    ec__ray_out o;
    int32_t k0 = 0;
    ec__ray_setup_dir(fr, d, ud, &ray);
    switch (fr->method) {
    case EC_BRUTE:
        ec__march(fr, &ray, 0, 0, dst, sq, &o);
        break;
    case EC_BLOCK:
        ec__march(fr, &ray, 0, EC__M_BLOCKS, dst, sq, &o);
        break;
    case EC_DISTANCE:
        ec__march(fr, &ray, 0, EC__M_DIST, dst, sq, &o);
        break;
    case EC_IDEAL:
        if (job->pass == 0) {
            ec__march(fr, &ray, 0, EC__M_FIRST, NULL, sq, &o);
            fr->kfirst[i] = o.k_first;
            return;
        }
        if (fr->kfirst[i] < 0) {
            /* nothing non-empty: no sample to take */
            ec__march(fr, &ray, EC__K_NONE, 0, dst, sq, &o);
        } else {
            ec__march(fr, &ray, fr->kfirst[i], 0, dst, sq, &o);
        }
        break;
    case EC_PROGRESSIVE_PAPER: {
        if (!job->first) {
            int32_t nx[4], ny[4], n = neighbours(fr, x, y, job->s, nx, ny), q;
            double de = INFINITY;
            for (q = 0; q < n; q++) {
                double dq = paper_depth(fr, (size_t)ny[q] * fr->w + nx[q]);
                if (dq < de) de = dq;
            }
            if (n > 0) k0 = ec__first_k_at_or_after(fr, de);
        }
        ec__march(fr, &ray, k0, EC__M_BLOCKS | EC__M_DBLOCK, dst, sq, &o);
        fr->dv[i] = o.k_first < 0 ? INFINITY
                    : ec__sample_t(fr, o.k_first > 0 ? o.k_first - 1 : 0);
        fr->db[i] = o.k_dblock < 0 ? INFINITY
                    : ec__sample_t(fr, o.k_dblock > 0 ? o.k_dblock - 1 : 0);
        break;
    }
    default: { /* EC_PROGRESSIVE */
        double L = 0.0;
        if (fr->sb_valid) {
            /* the start buffer certifies every sample before sb (no
             * sample at all where it is +inf); the cell test passes the
             * rest up to the first cell that is not transparent */
            float t = fr->sb[i];
            k0 = t < INFINITY ? ec__first_k_at_or_after(fr, (double)t)
                              : EC__K_NONE;
            ec__march(fr, &ray, k0, EC__M_TCELLS, dst, sq, &o);
            break;
        }
        if (!job->first && fr->corridors)
            L = neighbour_start(fr, x, y, job->s);
        if (!fr->last_level && fr->corridors) {
            /* this ray's corridor, for the next levels; it also certifies
             * its own samples before db (Lemma 2 with the ray as its own
             * neighbour: rho = 0) */
            double db = ec__corridor(fr, &ray, 0.0, fr->t_cap);
            /* stored as float rounded down, so never longer than proven */
            fr->db[i] = (float)db > db ? nextafterf((float)db, 0.0f)
                                       : (float)db;
            if (db > L) L = db;
        }
        if (L > 0.0) k0 = ec__first_k_at_or_after(fr, L);
        ec__march(fr, &ray, k0,
                  EC__M_TCELLS | ((job->first || !fr->corridors) ? EC__M_BLOCKS : 0),
                  dst, sq, &o);
        break;
    }
    }
    put(fr, x, y, &o);
    ws->rays++;
    ws->samples += o.samples;
    if (o.k_stop > ray.k_in)
        ws->skipped += (uint64_t)(o.k_stop - ray.k_in) - o.samples;
}

static void row_job(void *arg, int32_t worker, int32_t item)
{
    const level_job *job = (const level_job *)arg;
    ec_render *r = job->r;
    int32_t s = job->s, y = item * s, x;
    int skip_even = !job->first && (y % (2 * s)) == 0;
    ec__wstats *ws = &r->ws[worker], row;
    ec__shadeq q;
    q.n = q.n_slots = 0;
    q.last = NULL;
    /* the row's counts are kept on the stack and added once: the workers'
     * counters then take one write a row, not three a ray */
    row.rays = row.samples = row.skipped = 0;
    {
        /* the row's pixels: every s-th, or the odd multiples of s on a row
         * whose even ones an earlier level cast; their directions first,
         * all in one loop */
        const int32_t x0 = skip_even ? s : 0, step = skip_even ? 2 * s : s;
        const int32_t n = x0 < r->w ? (r->w - 1 - x0) / step + 1 : 0;
        float *dirs = r->rowdirs + (size_t)worker * 6 * (size_t)r->w;
        int32_t i;
        ec__row_dirs(&r->fr, y, x0, step, n, dirs);
        for (i = 0, x = x0; i < n; i++, x += step) {
            float d[3], ud[3];
            d[0] = dirs[i];
            d[1] = dirs[n + i];
            d[2] = dirs[2 * n + i];
            ud[0] = dirs[3 * n + i];
            ud[1] = dirs[4 * n + i];
            ud[2] = dirs[5 * n + i];
            cast_pixel(job, x, y, d, ud, &q, &row);
        }
    }
    ec__shadeq_flush(&r->fr, &q);
    ws->rays += row.rays;
    ws->samples += row.samples;
    ws->skipped += row.skipped;
}

static void run_level(ec_render *r, level_job *job)
{
    int32_t n_rows = (r->h - 1) / job->s + 1;
    ec__pool_run(r->pool, row_job, job, n_rows);
}

/* Fill pixels not cast yet with the cast pixel at (x - x%s, y - y%s). */
static void fill_preview(ec_render *r, int32_t s)
{
    int32_t x, y;
    for (y = 0; y < r->h; y++)
        for (x = 0; x < r->w; x++) {
            size_t xs = (size_t)x, ys = (size_t)y;
            size_t xj = (size_t)(x - x % s), yj = (size_t)(y - y % s);
            if (x % s == 0 && y % s == 0) continue;
            if (r->rgba)
                ec_memcpy(r->rgba + ys * r->rs[0] + 4 * xs,
                          r->rgba + yj * r->rs[0] + 4 * xj, 16);
            if (r->z) r->z[ys * r->rs[1] + xs] = r->z[yj * r->rs[1] + xj];
            if (r->s) r->s[ys * r->rs[2] + xs] = r->s[yj * r->rs[2] + xj];
            if (r->a) r->a[ys * r->rs[3] + xs] = r->a[yj * r->rs[3] + xj];
        }
}

/* -------------------------------------------------------------- frame */

/* The smallest spacing *s_min, the step *dt_f, the distance *tfar_out
 * from the eye at cam->e to the farthest domain corner and the ray length
 * *tlen_out that must fit in 2^24 samples. Shared by validate_settings
 * and derive_step_and_limits, so that both compute the same bits. */
static void ray_lengths(const ec_volume *v, const ec__camera *cam,
                        const ec_settings *st, float *s_min, float *dt_f,
                        double *tfar_out, double *tlen_out)
{
    double tfar = 0.0, tlen;
    int a, c;
    *s_min = v->s[0];
    if (v->s[1] < *s_min) *s_min = v->s[1];
    if (v->s[2] < *s_min) *s_min = v->s[2];
    *dt_f = st->step > 0.0f ? st->step : 0.5f * *s_min;
    /* farthest domain corner from the eye bounds every in-domain t */
    for (c = 0; c < 8; c++) {
        double d2 = 0.0;
        for (a = 0; a < 3; a++) {
            double corner = (double)v->o[a] +
                            ((c >> a) & 1 ? (double)(v->n[a] - 1) * v->s[a] : 0.0);
            double dd = corner - (double)cam->e[a];
            d2 += dd * dd;
        }
        if (d2 > tfar) tfar = d2;
    }
    tfar = sqrt(tfar);
    /* no sample past t_max is taken, so the ray length that must fit in
     * 2^24 samples is the nearer of t_max and the farthest domain point */
    tlen = tfar * 1.001;
    if (st->t_max > 0.0f && (double)st->t_max < tlen) tlen = st->t_max;
    *tfar_out = tfar;
    *tlen_out = tlen;
}

/* Checks the settings against the renderer and the camera *cam (already
 * set up). Writes nothing but the error message: r->fr is not touched. */
static ec_status validate_settings(ec_render *r, const ec_settings *st,
                                   const ec__camera *cam)
{
    float s_min, dt_f;
    double dt, tfar, tlen;
    if (st->method < EC_BRUTE || st->method >= EC_N_METHODS)
        return R_FAIL(r, EC_EINVAL, "settings: unknown method %d",
                      (int)st->method);
    if (!(r->methods & EC_METHOD_BIT(st->method)))
        return R_FAIL(r, EC_EINVAL,
                      "settings: method %s not in the renderer's method mask",
                      ec_method_name(st->method));
    if (st->ns < 1 || st->ns > EC_NS_MAX || (st->ns & (st->ns - 1)) != 0)
        return R_FAIL(r, EC_EINVAL,
                      "settings: ns %d must be a power of two in 1..%d",
                      (int)st->ns, EC_NS_MAX);
    if (!finite_f(st->step) || !finite_f(st->ert_eps) || !finite_f(st->t_max) ||
        !finite_f(st->ka) || !finite_f(st->kd) || !finite_f(st->ks) ||
        !finite_f(st->shininess) || !finite_f(st->k1) || !finite_f(st->k2))
        return R_FAIL(r, EC_ENONFINITE, "settings: non-finite value");
    if (st->step < 0.0f)
        return R_FAIL(r, EC_EINVAL, "settings: step %g < 0", (double)st->step);
    if (!(st->ert_eps >= 0.0f && st->ert_eps < 1.0f))
        return R_FAIL(r, EC_EINVAL, "settings: ert_eps %g not in [0, 1)",
                      (double)st->ert_eps);
    if (st->t_max < 0.0f)
        return R_FAIL(r, EC_EINVAL, "settings: t_max %g < 0", (double)st->t_max);
    if (st->ka < 0.0f || st->kd < 0.0f || st->ks < 0.0f ||
        st->shininess < 0.0f || st->k1 < 0.0f || st->k2 < 0.0f)
        return R_FAIL(r, EC_EINVAL, "settings: shading terms must be >= 0");
    if (st->isa < EC_ISA_AUTO || st->isa > EC_ISA_AVX2)
        return R_FAIL(r, EC_EINVAL, "settings: unknown isa %d", (int)st->isa);
    if (!ec_isa_supported(st->isa))
        return R_FAIL(r, EC_EUNSUPPORTED,
                      "settings: isa %s not supported by this build or CPU",
                      ec_isa_name(st->isa));
    if (st->interp != EC_INTERP_TRILINEAR && st->interp != EC_INTERP_NEAREST)
        return R_FAIL(r, EC_EINVAL, "settings: unknown interp %d",
                      (int)st->interp);
    if (st->precision != EC_PRECISION_FLOAT &&
        st->precision != EC_PRECISION_DOUBLE)
        return R_FAIL(r, EC_EINVAL, "settings: unknown precision %d",
                      (int)st->precision);
    if (st->gradient < 0 || st->gradient >= EC_N_GRADIENTS)
        return R_FAIL(r, EC_EINVAL, "settings: unknown gradient %d",
                      (int)st->gradient);
    if (st->gradient == EC_GRADIENT_CELL && st->shade) {
        /* the cell gradient divides a difference by s, not 2 s: at the
         * volume limits (docs/LIMITS.md) its squared length could pass
         * FLT_MAX; refuse rather than shade with infinities */
        const ec_volume *v = r->vol;
        double sm = v->s[0] < v->s[1] ? v->s[0] : v->s[1];
        double g = ((double)v->vmax - (double)v->vmin) / (sm < v->s[2] ? sm : v->s[2]);
        if (3.0 * g * g * 1.0001 > (double)FLT_MAX)
            return R_FAIL(r, EC_EINVAL,
                          "settings: gradient cell: differences up to %g over "
                          "a spacing of %g mm overflow float; use voxel or field",
                          (double)v->vmax - (double)v->vmin,
                          (double)(sm < v->s[2] ? sm : v->s[2]));
    }
    if (st->max_level < -1)
        return R_FAIL(r, EC_EINVAL, "settings: max_level %d < -1",
                      (int)st->max_level);
    ray_lengths(r->vol, cam, st, &s_min, &dt_f, &tfar, &tlen);
    dt = dt_f;
    if (tlen / dt + 8.0 > 16777216.0 - 8.0)
        return R_FAIL(r, EC_EINVAL,
                      "settings: step %g mm too small for rays of %g mm "
                      "(more than 2^24 samples)", dt, tlen);
    return EC_OK;
}

/* ISA, interpolation, precision, gradient and the sampling kernels. */
static void derive_kernels(ec_render *r, const ec_settings *st)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    fr->isa = st->isa == EC_ISA_AUTO ? ec_isa_best() : st->isa;
    fr->interp = st->interp;
    fr->precision = st->precision;
    fr->gradient = st->gradient;
    /* the SIMD kernels serve trilinear float; nearest and double run the
     * scalar reference kernels (march.c) */
    if (st->interp == EC_INTERP_NEAREST) {
        fr->kern = ec__kern_nearest(v->type);
        fr->isa = EC_ISA_SCALAR;
    } else if (st->precision == EC_PRECISION_DOUBLE) {
        fr->kern = ec__kern_scalar(v->type);
        fr->isa = EC_ISA_SCALAR;
    } else {
        fr->kern = ec__kern_select(fr->isa, v);
        /* volumes beyond the kernels' 32-bit offsets run the scalar ones:
         * report what runs */
        if (fr->kern == ec__kern_scalar(v->type)) fr->isa = EC_ISA_SCALAR;
    }
}

/* March flags added to every ray from the requested outputs. */
static void derive_march_flags(ec_render *r)
{
    ec__frame *fr = &r->fr;
    /* render only what is asked: colour work only for RGBA, and rays that
     * stop at their first non-empty sample when no opacity is wanted */
    fr->mflags = (r->outputs & EC_OUT_RGBA) ? 0u : EC__M_ALPHA;
    if (!(r->outputs & (EC_OUT_RGBA | EC_OUT_ALPHA)))
        fr->mflags |= EC__M_FIRST;
}

/* Voxel-space eye, step, sample index limits and the opacity at which
 * rays stop; *dt_out the step in double, *tfar_out the distance to the
 * farthest domain corner. */
static void derive_step_and_limits(ec_render *r, const ec_settings *st,
                                   double *dt_out, double *tfar_out)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    double dt, tfar, tlen;
    int a;
    for (a = 0; a < 3; a++) {
        double m;
        fr->ue[a] = (fr->cam.e[a] - v->o[a]) / v->s[a];
        /* near a face, |u| and |t_k ud| are at most m: three roundings
         * to nearest (t_k, t_k ud, ue + t_k ud) within 2^-24 of values up
         * to m, taken as 4 m 2^-24, plus what flush-to-zero can take;
         * 1e-9 m for the relative rounding of the double estimate
         * (m - ue) / (ud dt), added in units of ud dt */
        m = fabs((double)fr->ue[a]) + (double)(v->n[a] - 1);
        fr->u_err[a] = 4.0 * 5.9604644775390625e-08 * m + 1e-37 + 1e-9 * m;
    }
    ray_lengths(v, &fr->cam, st, &fr->s_min, &fr->dt, &tfar, &tlen);
    dt = fr->dt;
    fr->t_far = tfar * 1.001 + 4.0 * dt;
    fr->k_max = (int32_t)(tlen / dt) + 8;
    if (st->t_max > 0.0f) {
        double q = (double)st->t_max / dt;  /* may exceed INT32_MAX */
        int32_t k = q < (double)fr->k_max ? (int32_t)q : fr->k_max;
        while (k > 0 && ec__sample_t(fr, k) > st->t_max) k--;
        while (k < fr->k_max && ec__sample_t(fr, k + 1) <= st->t_max) k++;
        fr->k_tmax = k;
    } else {
        fr->k_tmax = fr->k_max;
    }
    fr->a_stop = 1.0f - st->ert_eps;
    fr->a_stop_d = 1.0 - (double)st->ert_eps;
    *dt_out = dt;
    *tfar_out = tfar;
}

/* Shading terms. */
static void derive_shading(ec__frame *fr, const ec_settings *st)
{
    fr->shade.on = st->shade != 0;
    fr->shade.ka = st->ka;
    fr->shade.kd = st->kd;
    fr->shade.ks = st->ks;
    fr->shade.shininess = st->shininess;
    fr->shade.k1 = st->k1;
    fr->shade.k2 = st->k2;
    ec__shade_derive(&fr->shade);
}

/* Volume, pyramid, classification, method and the output buffers. */
static void bind_frame_data(ec_render *r, const ec_settings *st)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    int a;
    fr->vol = v;
    fr->pyr = r->pyr;
    fr->cls = &r->cls;
    fr->leaf = r->pyr->leaf;
    for (a = 0; a < 3; a++) {
        fr->n[a] = v->n[a];
        fr->nc[a] = v->n[a] - 1;
    }
    fr->method = st->method;
    fr->w = r->w;
    fr->h = r->h;
    fr->rgba = r->rgba;
    fr->z = r->z;
    fr->s = r->s;
    fr->alpha = r->a;
    fr->rgba_rs = r->rs[0];
    fr->z_rs = r->rs[1];
    fr->s_rs = r->rs[2];
    fr->alpha_rs = r->rs[3];
    fr->dv = r->dv;
    fr->db = r->db;
    fr->sb = r->sb;
    fr->sbdir = r->sbdir;
    fr->sbtile = r->sbtile;
    fr->sbrow = r->sbtile + (size_t)((r->w + 7) / 8) * (size_t)((r->h + 7) / 8);
    fr->sbdirty = r->sbdirty;
    fr->sb_valid = 0;
    fr->kfirst = r->kfirst;
    fr->dist = r->dist.d;
    fr->leaf_shift = -1;
    for (a = 1; a <= 5; a++)
        if (fr->leaf == (1 << a)) fr->leaf_shift = a;
}

/* Corridors need the float rounding of sample positions, at most
 * 4 m 2^-24 cells with m the largest |u| involved, far below the slack
 * eta (docs/ALGORITHM.md): eta = max(1/16, 64 * that), and no corridors
 * when that exceeds 1/4 (eyes very far from the volume). */
static void derive_corridor_slack(ec_render *r)
{
    ec__frame *fr = &r->fr;
    const ec_volume *v = r->vol;
    int a;
    double m = 0.0, eps;
    for (a = 0; a < 3; a++) {
        double ue = fabs(((double)fr->cam.e[a] - v->o[a]) / v->s[a]);
        if (ue > m) m = ue;
        if ((double)v->n[a] > m) m = v->n[a];
    }
    eps = 4.0 * m * ldexp(1.0, -24);
    fr->eta = 64.0 * eps > 1.0 / 16.0 ? 64.0 * eps : 1.0 / 16.0;
    fr->corridors = fr->eta <= 0.25;
}

/* Corridor caps (docs/ALGORITHM.md, Lemma 2). The unit directions of two
 * pixels o pixels apart (along a row or a column) differ by at most o
 * times the pitch of the image plane at distance 1, plus the rounding of
 * their computation (the relative and absolute margins); a separation
 * rate of that over s_min cells per mm keeps a neighbour's corridor valid
 * up to (1 - eta) * shell * s_min / that. */
static double corridor_cap(const ec__frame *fr, double o)
{
    return (1.0 - fr->eta) * (double)fr->cls->shell * (double)fr->s_min /
           (o * fr->pitch * (1.0 + 1.0 / 64.0) + 4e-6);
}

/* The image-plane pitch and the DDA cap: no reader uses a corridor beyond
 * the cap of the nearest neighbours (one pixel). */
static void derive_dda_caps(ec_render *r, double tfar)
{
    ec__frame *fr = &r->fr;
    double px = 2.0 * (double)fr->cam.t * (double)fr->cam.a / (double)r->w;
    double py = 2.0 * (double)fr->cam.t / (double)r->h;
    fr->pitch = px > py ? px : py;
    fr->t_cap = corridor_cap(fr, 1.0);
    if (fr->t_cap > tfar) fr->t_cap = tfar;
}

/* Sets up r->fr for a frame: the camera, then the settings are checked
 * and the frame's values derived in a fixed order. */
static ec_status setup_frame(ec_render *r, const ec_camera *cam,
                             const ec_settings *st)
{
    ec__frame *fr = &r->fr;
    const char *why;
    ec_status s;
    double dt, tfar, lref;
    s = ec__camera_setup(&fr->cam, cam, r->w, r->h, &why);
    if (s != EC_OK) return R_FAIL(r, s, "%s", why);
    s = validate_settings(r, st, &fr->cam);
    if (s != EC_OK) return s;
    derive_kernels(r, st);
    derive_march_flags(r);
    derive_step_and_limits(r, st, &dt, &tfar);
    derive_shading(fr, st);
    bind_frame_data(r, st);
    lref = r->tf_lref > 0.0f ? (double)r->tf_lref : (double)fr->s_min;
    prepare_tf(r, dt, lref);
    derive_corridor_slack(r);
    derive_dda_caps(r, tfar);
    return EC_OK;
}

static void collect(ec_render *r, ec_level_stats *ls)
{
    int32_t i;
    ls->rays = ls->samples = ls->skipped = 0;
    for (i = 0; i < r->n_threads; i++) {
        ls->rays += r->ws[i].rays;
        ls->samples += r->ws[i].samples;
        ls->skipped += r->ws[i].skipped;
        r->ws[i].rays = r->ws[i].samples = r->ws[i].skipped = 0;
    }
}

/* The settings as ec_render_run reads them (NULL: defaults). */
static ec_status copy_settings(ec_render *r, const ec_settings *settings,
                               ec_settings *st)
{
    ec_settings_init(st);
    if (settings) {
        size_t n = settings->struct_size;
        if (n < sizeof(size_t))
            return R_FAIL(r, EC_EINVAL, "run: settings->struct_size not set");
        ec_memcpy(st, settings, n < sizeof *st ? n : sizeof *st);
        st->struct_size = sizeof *st;
    }
    return EC_OK;
}

static ec_status run_locked(ec_render *r, const ec_camera *cam,
                            const ec_settings *settings, ec_level_fn fn,
                            void *user, ec_frame_stats *stats)
{
    ec_settings st;
    ec_frame_stats fs;
    ec_status s;
    level_job job;
    int32_t n_levels, l, interval;
    uint32_t fpu;
    int progressive;
    double sb_ms;
    if (!cam) return R_FAIL(r, EC_EINVAL, "run: camera is NULL");
    if (!r->tf_raw) return R_FAIL(r, EC_ENOTF, "run: no transfer function set");
    if (stats && stats->struct_size < sizeof(size_t))
        return R_FAIL(r, EC_EINVAL, "run: stats->struct_size not set");
    s = copy_settings(r, settings, &st);
    if (s != EC_OK) return s;
    fpu = ec__fpu_enter();
    s = setup_frame(r, cam, &st);
    if (s != EC_OK) {
        ec__fpu_leave(fpu);
        return s;
    }
    ec_memset(&fs, 0, sizeof fs);
    fs.struct_size = sizeof fs;
    fs.isa = r->fr.isa;
    fs.classify_ms = r->classify_ms;
    fs.distance_bytes = (uint64_t)r->dist.bytes;
    if (st.method == EC_DISTANCE && !r->dist_valid) {
        /* lazily, at the first distance frame after a reclassification */
        double t0 = ec__now_ms();
        ec__dist_build(r->pyr, &r->cls, &r->dist, r->pool);
        r->dist_valid = 1;
        fs.distance_ms = positive_ms(ec__now_ms() - t0);
    }
    progressive = st.method == EC_PROGRESSIVE ||
                  st.method == EC_PROGRESSIVE_PAPER;
    n_levels = 1;
    if (progressive)
        for (interval = st.ns; interval > 1; interval /= 2) n_levels++;
    /* max_level L: a preview, levels 0..L only */
    if (progressive && st.max_level >= 0 && st.max_level + 1 < n_levels)
        n_levels = st.max_level + 1;
    job.r = r;
    sb_ms = 0.0;
    if (st.method == EC_PROGRESSIVE && ec__startbuf_margins(&r->fr)) {
        double t0 = ec__now_ms();
        ec__startbuf_build(&r->fr, r->pool, r->n_threads);
        sb_ms = ec__now_ms() - t0;
    }
    /* the rays' double reciprocals only where jumps or corridors read
     * them */
    r->fr.ray_inv = !(st.method == EC_BRUTE || st.method == EC_IDEAL ||
                      (st.method == EC_PROGRESSIVE && r->fr.sb_valid));
    if (st.method == EC_IDEAL) {
        double t0 = ec__now_ms();
        job.s = 1;
        job.first = 1;
        job.pass = 0;
        r->fr.last_level = 1;
        run_level(r, &job);
        collect(r, &fs.levels[0]); /* discarded: untimed pre-pass */
        fs.prepass_ms = ec__now_ms() - t0;
    }
    s = EC_OK;
    interval = progressive ? st.ns : 1;
    for (l = 0; l < n_levels; l++, interval /= 2) {
        ec_level_stats *ls = &fs.levels[l];
        double t0 = ec__now_ms();
        job.s = interval;
        job.first = l == 0;
        job.pass = 1;
        r->fr.last_level = l == n_levels - 1;
        if (st.method == EC_PROGRESSIVE && l > 0 && r->fr.corridors) {
            /* neighbours interval pixels away, or interval * sqrt(2)
             * on the diagonals (the constant rounded up) */
            r->fr.lcap[0] = corridor_cap(&r->fr, (double)interval);
            r->fr.lcap[1] = corridor_cap(&r->fr,
                                         1.4142135623730951 * interval);
        }
        if (st.method == EC_PROGRESSIVE_PAPER && l > 0) {
            double a0 = 2.0 * atan(2.0 * interval * (double)r->fr.cam.t /
                                   (double)r->h);
            double sh = sin(0.5 * a0), tf = r->fr.t_far;
            /* alpha_0 -> 0 (tiny fov, tall image; sh = 0 when tan(fov/2)
             * flushes to 0) sends r_v and r_b to infinity: clamp them to
             * t_far, beyond every in-domain t, which leaves eq. (4)'s
             * choice for every depth a ray can have and avoids x / 0 */
            r->fr.r_v = sh * tf > r->fr.s_min ? r->fr.s_min / sh : tf;
            r->fr.r_b = 2.0 * sh * tf > r->fr.leaf * r->fr.s_min
                        ? r->fr.leaf * r->fr.s_min / (2.0 * sh) : tf;
        }
        run_level(r, &job);
        collect(r, ls);
        ls->level = l;
        ls->interval = interval;
        ls->ms = ec__now_ms() - t0;
        if (l == 0) ls->ms += sb_ms;   /* the start buffer, for every level */
        fs.rays += ls->rays;
        fs.samples += ls->samples;
        fs.skipped += ls->skipped;
        fs.ms += ls->ms;
        fs.n_levels = l + 1;
        /* the buffers of a preview (max_level) are those the callback
         * of its last level sees */
        if (interval > 1 && (fn || l == n_levels - 1))
            fill_preview(r, interval);
        if (fn) {
            ec_level_info info;
            int32_t ret;
            ec_memset(&info, 0, sizeof info);
            info.struct_size = sizeof info;
            info.level = l;
            info.n_levels = n_levels;
            info.interval = interval;
            info.width = r->w;
            info.height = r->h;
            info.rgba = r->rgba;
            info.depth = r->z;
            info.skip = r->s;
            info.alpha = r->a;
            info.rgba_stride = r->rs[0] * sizeof(float);
            info.depth_stride = r->rs[1] * sizeof(float);
            info.skip_stride = r->rs[2] * sizeof(float);
            info.alpha_stride = r->rs[3] * sizeof(float);
            info.stats = *ls;
            ec__fpu_leave(fpu);
            ret = fn(user, &info);
            fpu = ec__fpu_enter();
            if (ret != 0) {
                s = R_FAIL(r, EC_ECANCELLED, "run: cancelled at level %d",
                           (int)l);
                break;
            }
        }
    }
    ec__fpu_leave(fpu);
    if (stats) {
        size_t n = stats->struct_size < sizeof fs ? stats->struct_size
                                                  : sizeof fs;
        ec_memcpy(stats, &fs, n);
        stats->struct_size = n;
    }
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
    else s = copy_settings(r, settings, &st);
    /* in the FPU mode of a frame (denormals read as zero), as run does */
    fpu = ec__fpu_enter();
    if (s == EC_OK) {
        s = ec__camera_setup(&c, cam, r->w, r->h, &why);
        if (s != EC_OK) s = R_FAIL(r, s, "%s", why);
    }
    if (s == EC_OK) s = validate_settings(r, &st, &c);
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
    s = run_locked(r, cam, settings, fn, user, stats);
    ec__flag_clear(&r->busy);
    return s;
}
