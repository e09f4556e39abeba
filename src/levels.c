/* SPDX-License-Identifier: MIT */
/*
 * The levels of a frame: every pixel's ray set up, started and marched
 * (one level, or for the progressive methods one level per lattice), the
 * statistics, the previews and the level callback.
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
#include "ec_math.h"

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
                       const float d[3], const float ud[3], float kb,
                       ec__shadeq *sq, ec__wstats *ws)
{
    const ec__frame *fr = &job->r->fr;
    size_t i = (size_t)y * (size_t)fr->w + (size_t)x;
    float *dst = fr->rgba ? fr->rgba + (size_t)y * fr->rgba_rs + 4 * (size_t)x
                          : NULL;
    ec__ray ray;
    ec__ray_out o;
    int32_t k0 = 0;
    ec__ray_setup_dir(fr, d, ud, kb, &ray);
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
            fr->db[i] = (float)db > db ? ec_nextafterf((float)db, 0.0f)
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
        float *dirs = r->rowdirs + (size_t)worker * 7 * (size_t)r->w;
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
            cast_pixel(job, x, y, d, ud, dirs[6 * n + i], &q, &row);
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

/* ------------------------------------------------------------- levels */

/* The number of levels: one, or for a progressive method one for each
 * interval ns, ns/2, .., 1, cut after max_level (a preview). */
static int32_t level_count(const ec_settings *st, int progressive)
{
    int32_t n_levels = 1, interval;
    if (progressive)
        for (interval = st->ns; interval > 1; interval /= 2) n_levels++;
    /* max_level L: a preview, levels 0..L only */
    if (progressive && st->max_level >= 0 && st->max_level + 1 < n_levels)
        n_levels = st->max_level + 1;
    return n_levels;
}

/* The frame's statistics before any level ran. */
static void stats_init(const ec_render *r, ec_frame_stats *fs)
{
    ec_memset(fs, 0, sizeof *fs);
    fs->struct_size = sizeof *fs;
    fs->isa = r->fr.isa;
    fs->classify_ms = r->classify_ms;
    fs->distance_bytes = (uint64_t)r->dist.bytes;
}

/* Level l's counts and time added to the frame's. */
static void stats_add(ec_frame_stats *fs, const ec_level_stats *ls,
                      int32_t l)
{
    fs->rays += ls->rays;
    fs->samples += ls->samples;
    fs->skipped += ls->skipped;
    fs->ms += ls->ms;
    fs->n_levels = l + 1;
}

/* The frame's statistics into the caller's, as far as its struct_size
 * reaches. */
static void stats_out(ec_frame_stats *stats, const ec_frame_stats *fs)
{
    size_t n = stats->struct_size < sizeof *fs ? stats->struct_size
                                               : sizeof *fs;
    ec_memcpy(stats, fs, n);
    stats->struct_size = n;
}

/* What a frame builds before its levels: the distance map, the start
 * buffer (its time in *sb_ms), the rays' need of double reciprocals, and
 * ideal's pre-pass. */
static void before_levels(ec_render *r, const ec_settings *st,
                          ec_frame_stats *fs, double *sb_ms)
{
    if (st->method == EC_DISTANCE && !(r->shared && r->shared->dmap) &&
        !r->dist_valid) {
        /* lazily, at the first distance frame after a reclassification */
        double t0 = ec__now_ms(r->ctx);
        ec__dist_build(r->pyr, &ec__render_class(r)->c, &r->dist, r->pool);
        r->dist_valid = 1;
        fs->distance_ms = ec__positive_ms(ec__now_ms(r->ctx) - t0);
    }
    *sb_ms = 0.0;
    if (st->method == EC_PROGRESSIVE && ec__startbuf_margins(&r->fr)) {
        double t0 = ec__now_ms(r->ctx);
        ec__startbuf_build(&r->fr, r->pool, r->n_threads);
        *sb_ms = ec__now_ms(r->ctx) - t0;
    }
    /* the rays' double reciprocals only where jumps or corridors read
     * them */
    r->fr.ray_inv = !(st->method == EC_BRUTE || st->method == EC_IDEAL ||
                      (st->method == EC_PROGRESSIVE && r->fr.sb_valid));
    if (st->method == EC_IDEAL) {
        level_job job;
        double t0 = ec__now_ms(r->ctx);
        job.r = r;
        job.s = 1;
        job.first = 1;
        job.pass = 0;
        r->fr.last_level = 1;
        run_level(r, &job);
        collect(r, &fs->levels[0]); /* discarded: untimed pre-pass */
        fs->prepass_ms = ec__now_ms(r->ctx) - t0;
    }
}

/* The start criteria of level l > 0 at interval: the corridor caps of its
 * neighbours (progressive) or the radii r_v, r_b of eq. (4)
 * (progressive_paper). */
static void level_criteria(ec_render *r, int32_t method, int32_t l,
                           int32_t interval)
{
    if (method == EC_PROGRESSIVE && l > 0 && r->fr.corridors) {
        /* neighbours interval pixels away, or interval * sqrt(2)
         * on the diagonals (the constant rounded up) */
        r->fr.lcap[0] = ec__corridor_cap(&r->fr, (double)interval);
        r->fr.lcap[1] = ec__corridor_cap(&r->fr,
                                         1.4142135623730951 * interval);
    }
    if (method == EC_PROGRESSIVE_PAPER && l > 0) {
        double a0 = 2.0 * ec__atan(2.0 * interval * (double)r->fr.cam.t /
                               (double)r->h);
        double sh = ec__sin(0.5 * a0), tf = r->fr.t_far;
        /* alpha_0 -> 0 (tiny fov, tall image; sh = 0 when tan(fov/2)
         * flushes to 0) sends r_v and r_b to infinity: clamp them to
         * t_far, beyond every in-domain t, which leaves eq. (4)'s
         * choice for every depth a ray can have and avoids x / 0 */
        r->fr.r_v = sh * tf > r->fr.s_min ? r->fr.s_min / sh : tf;
        r->fr.r_b = 2.0 * sh * tf > r->fr.leaf * r->fr.s_min
                    ? r->fr.leaf * r->fr.s_min / (2.0 * sh) : tf;
    }
}

/* The level callback of level l, with the buffers as they are now. It
 * runs in the caller's FPU mode: *fpu is the caller's mode on entry and
 * on return, the frame's mode taken again after the callback. Returns
 * the callback's value (not 0: cancel). */
static int32_t level_callback(ec_render *r, ec_level_fn fn, void *user,
                              int32_t l, int32_t n_levels, int32_t interval,
                              const ec_level_stats *ls, uint32_t *fpu)
{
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
    ec__fpu_leave(*fpu);
    ret = fn(user, &info);
    *fpu = ec__fpu_enter();
    return ret;
}

/* The level schedule: levels 0 .. n_levels-1 in order, from interval ns
 * (progressive) or 1 down, each timed (level 0 also pays the start
 * buffer, sb_ms), counted, filled in for a preview and reported to fn;
 * stops with EC_ECANCELLED where fn returns non-zero. In the frame's FPU
 * mode, *fpu the caller's. */
static ec_status run_levels(ec_render *r, const ec_settings *st,
                            ec_level_fn fn, void *user, double sb_ms,
                            ec_frame_stats *fs, uint32_t *fpu)
{
    const int progressive = st->method == EC_PROGRESSIVE ||
                            st->method == EC_PROGRESSIVE_PAPER;
    const int32_t n_levels = level_count(st, progressive);
    level_job job;
    int32_t l, interval;
    job.r = r;
    interval = progressive ? st->ns : 1;
    for (l = 0; l < n_levels; l++, interval /= 2) {
        ec_level_stats *ls = &fs->levels[l];
        double t0 = ec__now_ms(r->ctx);
        job.s = interval;
        job.first = l == 0;
        job.pass = 1;
        r->fr.last_level = l == n_levels - 1;
        level_criteria(r, st->method, l, interval);
        run_level(r, &job);
        collect(r, ls);
        ls->level = l;
        ls->interval = interval;
        ls->ms = ec__now_ms(r->ctx) - t0;
        if (l == 0) ls->ms += sb_ms;   /* the start buffer, for every level */
        stats_add(fs, ls, l);
        /* the buffers of a preview (max_level) are those the callback
         * of its last level sees */
        if (interval > 1 && (fn || l == n_levels - 1))
            fill_preview(r, interval);
        if (fn && level_callback(r, fn, user, l, n_levels, interval, ls,
                                 fpu) != 0)
            return R_FAIL(r, EC_ECANCELLED, "run: cancelled at level %d",
                          (int)l);
    }
    return EC_OK;
}

ec_status ec__run_locked(ec_render *r, const ec_camera *cam,
                         const ec_settings *settings, ec_level_fn fn,
                         void *user, ec_frame_stats *stats)
{
    ec_settings st;
    ec_frame_stats fs;
    ec_status s;
    uint32_t fpu;
    double sb_ms;
    if (!cam) return R_FAIL(r, EC_EINVAL, "run: camera is NULL");
    if (!ec__render_class(r))
        return R_FAIL(r, EC_ENOTF, "run: no transfer function set");
    if (stats && stats->struct_size < sizeof(size_t))
        return R_FAIL(r, EC_EINVAL, "run: stats->struct_size not set");
    s = ec__copy_settings(r, settings, &st);
    if (s != EC_OK) return s;
    /* the frame runs in its FPU mode (denormals read as zero), the level
     * callback in the caller's */
    fpu = ec__fpu_enter();
    s = ec__setup_frame(r, cam, &st);
    if (s != EC_OK) {
        ec__fpu_leave(fpu);
        return s;
    }
    stats_init(r, &fs);
    before_levels(r, &st, &fs, &sb_ms);
    s = run_levels(r, &st, fn, user, sb_ms, &fs, &fpu);
    ec__fpu_leave(fpu);
    if (stats) stats_out(stats, &fs);
    return s;
}
