/* SPDX-License-Identifier: MIT */
/*
 * The sampling loop: the one place where samples are placed, interpolated,
 * classified, shaded and composited, for every method. Methods differ only
 * in where a ray starts and which samples it is allowed to jump over; a
 * jump is taken only over samples proven empty, so every method composites
 * the same non-empty samples in the same order with the same arithmetic.
 *
 * Sample k sits at t_k = (float)k * dt and voxel coordinate
 * u = ue + t_k * ud (ue = (eye - origin) / spacing, ud = d / spacing, both
 * rounded to float once per ray). Along a ray every coordinate is a
 * monotone function of k, so "inside the domain", "inside a box of cells"
 * and "t_k >= L" each hold on an interval of k. Jumps use that: a float
 * estimate of the box exit is checked by evaluating the cell of the last
 * skipped sample, and corrected by bisection if it is outside the box.
 *
 * Nearest interpolation has its own scalar kernels; double precision uses
 * the scalar float kernels to decide emptiness and composites in double.
 * Without an RGBA output only opacity is composited (EC__M_ALPHA); without
 * any opacity output (EC__M_FIRST) a ray stops at its first non-empty
 * sample.
 */
#include "frame.h"
#include "gradient.h"
#include "volume.h"
#include "pyramid.h"
#include "tf.h"
#include "camera.h"
#include "shade.h"
#include "classify.h"

/* ------------------------------------------------------------ shading */

/* c^e for e >= 0: by squaring when e is the small integer n >= 0
 * (ec__shade.ipow: exact same operations for every method and thread),
 * else powf. */
static inline float spec_pow(float c, int32_t n, float e)
{
    if (n >= 0) {
        float r = 1.0f, b = c;
        while (n) {
            if (n & 1) r *= b;
            n >>= 1;
            if (n) b *= b;
        }
        return r;
    }
    return ec_powf(c, e);
}

/* SPEC 4 lighting from a gradient g (world units). */
EC_INLINE void light_f(const ec__shade *sh, const float g[3], const float d[3],
                       float t, const float rgb[3], float out[3])
{
    float gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2], c, f;
    int a;
    if (gg > 0.0f) {
        float gl = ec_sqrtf(gg), spec;
        c = fabsf(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / gl;
        f = sh->ka + sh->kd * c;
        spec = sh->ks * spec_pow(c, sh->ipow, sh->shininess);
        for (a = 0; a < 3; a++) out[a] = rgb[a] * f + spec;
    } else {
        f = sh->ka + sh->kd;
        for (a = 0; a < 3; a++) out[a] = rgb[a] * f;
    }
    if (sh->att) {
        float att = 1.0f / (1.0f + sh->k1 * t + sh->k2 * t * t);
        for (a = 0; a < 3; a++) out[a] *= att;
    }
}

EC_INLINE void shade_ty(const ec_volume *v, int32_t type, int32_t mode,
                        const ec__shade *sh, const float u[3], const float d[3],
                        float t, const float rgb[3], float out[3])
{
    float g[3];
    if (!sh->on) {
        out[0] = rgb[0];
        out[1] = rgb[1];
        out[2] = rgb[2];
        return;
    }
    ec__grad_ty(v, type, mode, u, g);
    light_f(sh, g, d, t, rgb, out);
}

void ec__shade_sample(const ec_volume *v, const ec__shade *sh, const float u[3],
                      const float d[3], float t, const float rgb[3],
                      float out[3])
{
    ec__shade s = *sh;
    ec__shade_derive(&s);
    shade_ty(v, v->type, EC_GRADIENT_FIELD, &s, u, d, t, rgb, out);
}

/* -------------------------------------------------------------- rays */

float ec__sample_t(const ec__frame *fr, int32_t k) { return (float)k * fr->dt; }

static inline float coord(const ec__ray *r, int a, float t)
{
    return r->ue[a] + t * r->ud[a];
}

/* Axis condition at sample k: kind 0 is u >= 0, kind 1 is u <= n-1. */
static int axis_ok(const ec__frame *fr, const ec__ray *r, int a, int kind,
                   int32_t k)
{
    float u = coord(r, a, ec__sample_t(fr, k));
    return kind ? u <= (float)(fr->n[a] - 1) : u >= 0.0f;
}

/* First k in [lo, hi] where the monotone predicate p(k) (axis a, kind,
 * wanted value want) becomes true; hi + 1 if never. guess speeds it up. */
static int32_t first_true(const ec__frame *fr, const ec__ray *r, int a,
                          int kind, int want, int32_t lo, int32_t hi,
                          double guess)
{
    int32_t g, good, bad, step;
#define P(k) (axis_ok(fr, r, a, kind, (k)) == want)
    if (lo > hi) return hi + 1;
    if (!(guess >= (double)lo)) g = lo;       /* also NaN */
    else if (guess > (double)hi) g = hi;
    else g = (int32_t)guess;
    if (P(g)) {
        good = g;
        step = 1;
        for (;;) {
            int32_t c = good - step;
            if (c <= lo) {
                if (P(lo)) return lo;
                bad = lo;
                break;
            }
            if (!P(c)) { bad = c; break; }
            good = c;
            step *= 2;
        }
    } else {
        bad = g;
        step = 1;
        for (;;) {
            int32_t c = bad + step;
            if (c >= hi) {
                if (!P(hi)) return hi + 1;
                good = hi;
                break;
            }
            if (P(c)) { good = c; break; }
            bad = c;
            step *= 2;
        }
    }
    while (good - bad > 1) {
        int32_t mid = bad + (good - bad) / 2;
        if (P(mid)) good = mid;
        else bad = mid;
    }
    return good;
#undef P
}

/* Per axis a (ud != 0): where the exact line leaves the domain, gx, in
 * samples, and how far the float positions' exit can be from it, dx
 * (fr->u_err, ALGORITHM.md section 0). iu is 1 / (ud dt): the ray's
 * double reciprocal, or a float one whose relative error (two roundings,
 * 2^-23) is added to dx. */
static void exit_estimate(const ec__frame *fr, const ec__ray *ray, int a,
                          double *gx, double *dx)
{
    double ue = ray->ue[a], top = (double)(fr->n[a] - 1), iu, g;
    if (fr->ray_inv) {
        iu = ray->inv_ud[a];
        g = (ray->ud[a] > 0.0f ? top - ue : 0.0 - ue) * iu;
        *dx = fr->u_err[a] * fabs(iu) + 2.0;
    } else {
        /* the float product is kept only far from underflow (and its
         * reciprocal far from overflow) */
        float p = ray->ud[a] * fr->dt;
        iu = p > 1e-30f || p < -1e-30f
             ? (double)(1.0f / p)
             : 1.0 / ((double)ray->ud[a] * (double)fr->dt);
        g = (ray->ud[a] > 0.0f ? top - ue : 0.0 - ue) * iu;
        *dx = fr->u_err[a] * fabs(iu) * (1.0 + 1.0 / 1048576.0) + 2.0 +
              fabs(g) * (1.0 / 2097152.0);
    }
    *gx = g;
}

/* The exact exit: the smallest exit of the axes whose estimate can be the
 * first (an axis whose exit is surely after another axis's cannot end the
 * ray), each found by the exact search. */
static int32_t exit_exact(const ec__frame *fr, const ec__ray *ray)
{
    double gx[3], dx[3], hmin = INFINITY;
    int32_t kout = fr->k_tmax + 1;
    int a;
    for (a = 0; a < 3; a++) {
        double h;
        gx[a] = dx[a] = 0.0;
        if (ray->ud[a] == 0.0f) continue;
        exit_estimate(fr, ray, a, &gx[a], &dx[a]);
        h = gx[a] + dx[a] > 0.0 ? gx[a] + dx[a] : 0.0;
        if (h < hmin) hmin = h;
    }
    for (a = 0; a < 3; a++) {
        int32_t hi;
        if (ray->ud[a] == 0.0f || gx[a] - dx[a] > hmin) continue;
        /* the estimate is only where the exact search starts */
        hi = ray->ud[a] > 0.0f
             ? first_true(fr, ray, a, 1, 0, 0, fr->k_max, gx[a])
             : first_true(fr, ray, a, 0, 0, 0, fr->k_max, gx[a]);
        if (hi < kout) kout = hi;
    }
    return kout;
}

/* 1 / (ud dt) of axis a (ud != 0), for the guess of an entry search. */
static double entry_iu(const ec__frame *fr, const ec__ray *ray, int a)
{
    return fr->ray_inv ? ray->inv_ud[a]
                       : 1.0 / ((double)ray->ud[a] * (double)fr->dt);
}

int32_t ec__ray_exit(const ec__frame *fr, ec__ray *ray)
{
    if (!ray->k_exact) {
        int32_t kout = exit_exact(fr, ray);
        ray->k_exact = 1;
        if (ray->k_in >= kout) ray->k_in = kout = 0;
        ray->k_out = kout;
    }
    return ray->k_out;
}

void ec__row_dirs(const ec__frame *fr, int32_t y, int32_t x0, int32_t step,
                  int32_t n, float *out)
{
    const ec__camera *c = &fr->cam;
    const float s0 = fr->vol->s[0], s1 = fr->vol->s[1], s2 = fr->vol->s[2];
    const float f0 = c->f[0], f1 = c->f[1], f2 = c->f[2];
    const float r0 = c->r[0], r1 = c->r[1], r2 = c->r[2];
    const float u0 = c->u[0], u1 = c->u[1], u2 = c->u[2];
    const float w = (float)c->w, t = c->t, ta = c->a;
    /* ec__camera_dir's operations in its order, then ud = d / s */
    const float py = (1.0f - 2.0f * ((float)y + 0.5f) / (float)c->h) * t;
    const size_t m = (size_t)n;
    float *restrict d0 = out, *restrict d1 = out + m, *restrict d2 = out + 2 * m;
    float *restrict e0 = out + 3 * m, *restrict e1 = out + 4 * m;
    float *restrict e2 = out + 5 * m;
    int32_t i;
    /* loops that the compiler takes several lanes at a time (gcc 12
     * vectorises none where one loop stores both d and ud, or all three
     * ud) */
    for (i = 0; i < n; i++) {
        float px = (2.0f * ((float)(x0 + i * step) + 0.5f) / w - 1.0f) * t * ta;
        float v0 = f0 + px * r0 + py * u0;
        float v1 = f1 + px * r1 + py * u1;
        float v2 = f2 + px * r2 + py * u2;
        float l = ec_sqrtf(v0 * v0 + v1 * v1 + v2 * v2);
        d0[i] = v0 / l;
        d1[i] = v1 / l;
        d2[i] = v2 / l;
    }
    for (i = 0; i < n; i++) e0[i] = d0[i] / s0;
    for (i = 0; i < n; i++) e1[i] = d1[i] / s1;
    for (i = 0; i < n; i++) e2[i] = d2[i] / s2;
}

void ec__ray_setup(const ec__frame *fr, int32_t x, int32_t y, ec__ray *ray)
{
    float d[3], ud[3];
    int a;
    ec__camera_dir(&fr->cam, x, y, d);
    for (a = 0; a < 3; a++) ud[a] = d[a] / fr->vol->s[a];
    ec__ray_setup_dir(fr, d, ud, ray);
}

void ec__ray_setup_dir(const ec__frame *fr, const float d[3],
                       const float ud[3], ec__ray *ray)
{
    int32_t kin = 0, ksafe = fr->k_tmax + 1;
    int a;
    for (a = 0; a < 3; a++) {
        ray->d[a] = d[a];
        ray->ue[a] = fr->ue[a];
        ray->ud[a] = ud[a];
        /* the double reciprocals only for the methods that jump or walk
         * corridors */
        ray->inv_ud[a] = fr->ray_inv && ray->ud[a] != 0.0f
                         ? 1.0 / ((double)ray->ud[a] * (double)fr->dt) : 0.0;
    }
    for (a = 0; a < 3; a++) {
        double ue = ray->ue[a], top = (double)(fr->n[a] - 1), gx, dx;
        if (ray->ud[a] == 0.0f) {
            if (!(ue >= 0.0 && ue <= top)) {
                /* parallel to this axis's faces, outside them: no sample */
                ray->k_in = ray->k_out = 0;
                ray->k_exact = 1;
                return;
            }
            continue;
        }
        exit_estimate(fr, ray, a, &gx, &dx);
        /* every sample before gx - dx is inside on this axis */
        if (gx - dx < (double)ksafe)
            ksafe = gx - dx > 0.0 ? (int32_t)(gx - dx) : 0;
        /* an eye inside the domain (every endoscopic camera) has sample 0
         * inside on each axis, and no search for where the ray enters;
         * the guess (where the exact search starts) only where there is
         * one: an eye outside the domain on this axis */
        if (ray->ud[a] > 0.0f) {
            /* u >= 0 becomes true, then u <= n-1 becomes false */
            if (!axis_ok(fr, ray, a, 0, 0)) {
                int32_t lo = first_true(fr, ray, a, 0, 1, 0, fr->k_max,
                                        (0.0 - ue) * entry_iu(fr, ray, a));
                if (lo > kin) kin = lo;
            }
        } else if (!axis_ok(fr, ray, a, 1, 0)) {
            int32_t lo = first_true(fr, ray, a, 1, 1, 0, fr->k_max,
                                    (top - ue) * entry_iu(fr, ray, a));
            if (lo > kin) kin = lo;
        }
    }
    ray->k_in = kin;
    ray->k_out = ksafe;
    ray->k_exact = 0;
    /* the exact exit now only where the samples known inside end at once;
     * otherwise where the march reaches them (most rays stop first) */
    if (kin >= ksafe) ec__ray_exit(fr, ray);
}

int32_t ec__first_k_at_or_after(const ec__frame *fr, double t)
{
    double g;
    int32_t k;
    if (!(t > 0.0)) return 0;
    g = t / (double)fr->dt;
    if (g > (double)fr->k_max) return fr->k_max + 1;
    k = (int32_t)g;
    while (k > 0 && (double)ec__sample_t(fr, k - 1) >= t) k--;
    while (k <= fr->k_max && (double)ec__sample_t(fr, k) < t) k++;
    return k;
}

/* ------------------------------------------------------------- jumps */

static inline int in_box(const ec__frame *fr, const ec__ray *r, int32_t k,
                         const int32_t b0[3], const int32_t b1[3])
{
    float t = ec__sample_t(fr, k);
    int a;
    for (a = 0; a < 3; a++) {
        int32_t c = ec__cell(coord(r, a, t), fr->n[a]);
        if (c < b0[a] || c > b1[a]) return 0;
    }
    return 1;
}

/* Sample k (in the domain) lies in the box of cells [b0, b1]; returns the
 * first sample after it that may lie outside the box: every sample in
 * between has been checked to lie inside (by monotonicity, checking the
 * last one suffices). */
static int32_t jump_box(const ec__frame *fr, const ec__ray *r, int32_t k,
                        const int32_t b0[3], const int32_t b1[3])
{
    double te = 1e300;
    int32_t kc, lo, hi;
    int a;
    for (a = 0; a < 3; a++) {
        double tt;
        if (r->ud[a] > 0.0f)
            tt = ((double)b1[a] + 1.0 - r->ue[a]) * r->inv_ud[a];
        else if (r->ud[a] < 0.0f)
            tt = ((double)b0[a] - r->ue[a]) * r->inv_ud[a];
        else continue;
        if (tt < te) te = tt;
    }
    if (!(te < (double)r->k_out)) kc = r->k_out;
    else if (te < (double)k) kc = k + 1;
    else kc = (int32_t)te + 1;
    if (kc <= k) kc = k + 1;
    if (kc - 1 <= k || in_box(fr, r, kc - 1, b0, b1)) return kc;
    lo = k;          /* inside */
    hi = kc - 1;     /* outside */
    while (hi - lo > 1) {
        int32_t mid = lo + (hi - lo) / 2;
        if (in_box(fr, r, mid, b0, b1)) lo = mid;
        else hi = mid;
    }
    return lo + 1;
}

static inline size_t blk_index(const ec_pyramid *p, int l, int32_t i, int32_t j,
                               int32_t k)
{
    return p->off[l] + (size_t)i +
           (size_t)p->nb[l][0] * ((size_t)j + (size_t)p->nb[l][1] * k);
}

/* Sample k lies in the transparent leaf block b: jump past the largest
 * transparent block of the pyramid that contains it, if that block is at
 * level min_level or above; else return k (no jump). */
static int32_t jump_blocks(const ec__frame *fr, const ec__ray *r, int32_t k,
                           const int32_t b[3], int min_level)
{
    const ec_pyramid *p = fr->pyr;
    const uint8_t *bt = fr->cls->blk_t;
    int32_t b0[3], b1[3];
    int l = 0, a;
    while (l + 1 < p->n_levels &&
           bt[blk_index(p, l + 1, b[0] >> (l + 1), b[1] >> (l + 1),
                        b[2] >> (l + 1))])
        l++;
    if (l < min_level) return k;
    for (a = 0; a < 3; a++) {
        int32_t q = b[a] >> l;
        int64_t lo = ((int64_t)q << l) * p->leaf;
        int64_t hi = (((int64_t)q + 1) << l) * p->leaf - 1;
        if (hi > fr->nc[a] - 1) hi = fr->nc[a] - 1;
        b0[a] = (int32_t)lo;
        b1[a] = (int32_t)hi;
    }
    return jump_box(fr, r, k, b0, b1);
}

/* --------------------------------------------- scalar reference path */

/* Helpers of the settings the SIMD kernels do not cover: nearest
 * interpolation (its own scalar kernels) and double precision (the double
 * branch of ec__march). Positions, cells, jumps and the emptiness test are
 * the float ones, so classification and skipping stay exact
 * (docs/SPEC-NOTES.md). */

EC_INLINE float voxel_ty(const ec_volume *v, int32_t type, int32_t i,
                         int32_t j, int32_t k)
{
    return ec__vox_ty(v->data + (size_t)i * v->elem + (size_t)j * v->row +
                      (size_t)k * v->slice, type);
}

/* Nearest voxel along one axis, 0 <= u <= n-1: floor(u) + 1 when the
 * fraction u - floor(u) (exact in float) is >= 1/2, else floor(u); ties
 * go up. The index is a corner of the sample's cell on that axis. */
static inline int32_t nearest_index(float u, int32_t n)
{
    int32_t i = (int32_t)u;       /* u >= 0: truncation is floor */
    if (u - (float)i >= 0.5f) i++;
    return i > n - 1 ? n - 1 : i;
}

static inline void nearest_voxel(const ec_volume *v, const float u[3],
                                 int32_t q[3])
{
    q[0] = nearest_index(u[0], v->n[0]);
    q[1] = nearest_index(u[1], v->n[1]);
    q[2] = nearest_index(u[2], v->n[2]);
}

EC_INLINE float nearest_ty(const ec_volume *v, int32_t type, const float u[3])
{
    int32_t q[3];
    nearest_voxel(v, u, q);
    return voxel_ty(v, type, q[0], q[1], q[2]);
}

/* Gradient of the nearest-neighbour field: central differences on the
 * voxel grid at the nearest voxel, neighbours clamped into the volume,
 * over 2 * spacing (SPEC 4's formula on the voxel lattice). lo[a], hi[a]
 * get the two voxel values of axis a. */
EC_INLINE void nearest_pairs(const ec_volume *v, int32_t type,
                             const float u[3], float lo[3], float hi[3])
{
    int32_t q[3];
    int a;
    nearest_voxel(v, u, q);
    for (a = 0; a < 3; a++) {
        int32_t p1[3], p0[3];
        p1[0] = p0[0] = q[0];
        p1[1] = p0[1] = q[1];
        p1[2] = p0[2] = q[2];
        if (p1[a] < v->n[a] - 1) p1[a]++;
        if (p0[a] > 0) p0[a]--;
        hi[a] = voxel_ty(v, type, p1[0], p1[1], p1[2]);
        lo[a] = voxel_ty(v, type, p0[0], p0[1], p0[2]);
    }
}

EC_INLINE void grad_nearest_f(const ec_volume *v, int32_t type,
                              const float u[3], float g[3])
{
    float lo[3], hi[3];
    int a;
    nearest_pairs(v, type, u, lo, hi);
    for (a = 0; a < 3; a++) g[a] = (hi[a] - lo[a]) / (2.0f * v->s[a]);
}

EC_INLINE void grad_nearest_d(const ec_volume *v, int32_t type,
                              const float u[3], double g[3])
{
    float lo[3], hi[3];
    int a;
    nearest_pairs(v, type, u, lo, hi);
    for (a = 0; a < 3; a++)
        g[a] = ((double)hi[a] - (double)lo[a]) / (2.0 * (double)v->s[a]);
}

/* Trilinear value in double at a domain point (the corners are floats and
 * the fractions u - i0 exact, so only the lerps differ from float). */
EC_INLINE double trilinear_d(const ec_volume *v, int32_t type,
                             const double u[3])
{
    int32_t i[3];
    double f[3], x00, x10, x01, x11, y0, y1;
    float c[8];
    int a;
    for (a = 0; a < 3; a++) {
        int32_t ii = (int32_t)u[a];
        if (ii > v->n[a] - 2) ii = v->n[a] - 2;
        i[a] = ii;
        f[a] = u[a] - (double)ii;
    }
    ec__corners_ty(v, type, i[0], i[1], i[2], c);
    x00 = EC__LERP((double)c[0], (double)c[1], f[0]);
    x10 = EC__LERP((double)c[2], (double)c[3], f[0]);
    x01 = EC__LERP((double)c[4], (double)c[5], f[0]);
    x11 = EC__LERP((double)c[6], (double)c[7], f[0]);
    y0 = EC__LERP(x00, x10, f[1]);
    y1 = EC__LERP(x01, x11, f[1]);
    return EC__LERP(y0, y1, f[2]);
}

/* SPEC 4 central differences of the trilinear field, in double. */
EC_INLINE void grad_trilinear_d(const ec_volume *v, int32_t type,
                                const float u[3], double g[3])
{
    int a;
    for (a = 0; a < 3; a++) {
        double p[3], q[3], hi = (double)(v->n[a] - 1);
        p[0] = q[0] = u[0];
        p[1] = q[1] = u[1];
        p[2] = q[2] = u[2];
        p[a] = (double)u[a] + 1.0;
        q[a] = (double)u[a] - 1.0;
        if (p[a] > hi) p[a] = hi;
        if (q[a] < 0.0) q[a] = 0.0;
        g[a] = (trilinear_d(v, type, p) - trilinear_d(v, type, q)) /
               (2.0 * (double)v->s[a]);
    }
}

/* Trilinear interpolation in double of 8 corner values. */
static double lerp8_d(const double c[8], const double f[3])
{
    double x00 = EC__LERP(c[0], c[1], f[0]), x10 = EC__LERP(c[2], c[3], f[0]);
    double x01 = EC__LERP(c[4], c[5], f[0]), x11 = EC__LERP(c[6], c[7], f[0]);
    double y0 = EC__LERP(x00, x10, f[1]), y1 = EC__LERP(x01, x11, f[1]);
    return EC__LERP(y0, y1, f[2]);
}

/* Cell index and fraction per axis of a domain point, in double. */
static void cell_frac_d(const ec_volume *v, const float u[3], int32_t i[3],
                        double f[3])
{
    int a;
    for (a = 0; a < 3; a++) {
        i[a] = ec__cell(u[a], v->n[a]);
        f[a] = (double)u[a] - (double)i[a];
    }
}

/* SPEC 4 voxel gradient in double: the corner differences (exact for the
 * integer types, in double for f32) interpolated in double. */
static void grad_voxel_d(const ec_volume *v, int32_t type, const float u[3],
                         double g[3])
{
    int32_t i[3], q;
    double f[3], d[3][8];
    int a;
    cell_frac_d(v, u, i, f);
    for (q = 0; q < 8; q++) {
        int32_t p[3];
        p[0] = i[0] + (q & 1);
        p[1] = i[1] + ((q >> 1) & 1);
        p[2] = i[2] + ((q >> 2) & 1);
        for (a = 0; a < 3; a++) {
            int32_t hi[3], lo[3];
            hi[0] = lo[0] = p[0];
            hi[1] = lo[1] = p[1];
            hi[2] = lo[2] = p[2];
            if (hi[a] < v->n[a] - 1) hi[a]++;
            if (lo[a] > 0) lo[a]--;
            d[a][q] = (double)voxel_ty(v, type, hi[0], hi[1], hi[2]) -
                      (double)voxel_ty(v, type, lo[0], lo[1], lo[2]);
        }
    }
    for (a = 0; a < 3; a++) g[a] = lerp8_d(d[a], f) / (2.0 * (double)v->s[a]);
}

/* SPEC 4 cell gradient in double. */
static void grad_cell_d(const ec_volume *v, int32_t type, const float u[3],
                        double g[3])
{
    int32_t i[3];
    double f[3], c[8];
    float cf[8];
    int q;
    cell_frac_d(v, u, i, f);
    ec__corners_ty(v, type, i[0], i[1], i[2], cf);
    for (q = 0; q < 8; q++) c[q] = cf[q];
    g[0] = EC__LERP(EC__LERP(c[1] - c[0], c[3] - c[2], f[1]),
                    EC__LERP(c[5] - c[4], c[7] - c[6], f[1]), f[2]) /
           (double)v->s[0];
    g[1] = EC__LERP(EC__LERP(c[2] - c[0], c[3] - c[1], f[0]),
                    EC__LERP(c[6] - c[4], c[7] - c[5], f[0]), f[2]) /
           (double)v->s[1];
    g[2] = EC__LERP(EC__LERP(c[4] - c[0], c[5] - c[1], f[0]),
                    EC__LERP(c[6] - c[2], c[7] - c[3], f[0]), f[1]) /
           (double)v->s[2];
}

/* SPEC 2 lookup in double: x = (v - lo) * (M-1)/(hi-lo), weights and
 * interpolation in double over the float corrected table. */
static inline void tf_eval_d(const ec__frame *fr, double val, double out[4])
{
    const ec__tfmap *t = &fr->tf;
    double x = (val - (double)t->lo) * fr->tf_scale_d, w;
    int32_t mi;
    const float *e0, *e1;
    int c;
    if (!(x > 0.0)) x = 0.0;
    if (x > (double)t->xmax) x = (double)t->xmax;
    mi = (int32_t)x;
    if (mi > t->m - 2) mi = t->m - 2;
    w = x - (double)mi;
    e0 = t->table + 4 * (size_t)mi;
    e1 = e0 + 4;
    for (c = 0; c < 4; c++)
        out[c] = (1.0 - w) * (double)e0[c] + w * (double)e1[c];
}

static inline double spec_pow_d(double c, int32_t n, float e)
{
    if (n >= 0) {
        double r = 1.0, b = c;
        while (n) {
            if (n & 1) r *= b;
            n >>= 1;
            if (n) b *= b;
        }
        return r;
    }
    return pow(c, (double)e);
}

/* SPEC 4 lighting in double. */
static void light_d(const ec__shade *sh, const double g[3], const float d[3],
                    double t, const double rgb[3], double out[3])
{
    double gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2], f;
    int a;
    if (gg > 0.0) {
        double c = fabs(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / sqrt(gg);
        double spec = (double)sh->ks * spec_pow_d(c, sh->ipow, sh->shininess);
        f = (double)sh->ka + (double)sh->kd * c;
        for (a = 0; a < 3; a++) out[a] = rgb[a] * f + spec;
    } else {
        f = (double)sh->ka + (double)sh->kd;
        for (a = 0; a < 3; a++) out[a] = rgb[a] * f;
    }
    if (sh->att) {
        double att = 1.0 / (1.0 + (double)sh->k1 * t + (double)sh->k2 * t * t);
        for (a = 0; a < 3; a++) out[a] *= att;
    }
}

/* Sample k lies in cell c with distance-map value D >= 1: every cell of
 * the cube of chessboard radius D - 1 around c is transparent (distance.c).
 * Jump past that cube, clipped to the cell grid (samples lie in the grid).
 * D = 1 gives the box of the cell itself: one verified jump instead of
 * interpolating the two or three (empty) samples a ray has in a cell
 * (docs/ALGORITHM.md section 7). */
static int32_t jump_dist(const ec__frame *fr, const ec__ray *r, int32_t k,
                         const int32_t c[3], int32_t D)
{
    int32_t b0[3], b1[3];
    int a;
    for (a = 0; a < 3; a++) {
        b0[a] = c[a] - (D - 1) > 0 ? c[a] - (D - 1) : 0;
        b1[a] = c[a] + (D - 1) < fr->nc[a] - 1 ? c[a] + (D - 1) : fr->nc[a] - 1;
    }
    return jump_box(fr, r, k, b0, b1);
}

/* ----------------------------------------------------- scalar kernels */

EC_INLINE uint32_t sample_scalar_ty(const ec__frame *fr, const ec__ray *r,
                                    int32_t k0, int32_t n, float *val,
                                    float *alpha, const int32_t type)
{
    /* locals: the stores to val and alpha could otherwise alias the ray,
     * the frame and the TF map, which would be reloaded every sample */
    const ec_volume *v = fr->vol;
    const ec__tfmap tf = fr->tf;
    const float dt = fr->dt, ex = r->ue[0], ey = r->ue[1], ez = r->ue[2];
    const float dx = r->ud[0], dy = r->ud[1], dz = r->ud[2];
    int32_t i;
    uint32_t mask = 0;
    for (i = 0; i < n; i++) {
        float t = (float)(k0 + i) * dt, a;     /* ec__sample_t */
        float x = ex + t * dx, y = ey + t * dy, z = ez + t * dz;
        float val_i = ec__sample_ty(v, type, x, y, z);
        a = ec__tf_alpha(&tf, val_i);
        val[i] = val_i;
        alpha[i] = a;
        /* opacity is never negative or NaN: > 0 is != 0, without the
         * unordered test */
        mask |= (uint32_t)(a > 0.0f) << i;
    }
    return mask;
}

/* Cells of samples k0 .. k0+n-1, with the sampler's operations (coord,
 * ec__cell), against the transparency bits, up to the first whose cell is
 * not transparent (ec__kern.opaque_cells). */
int32_t ec__opaque_cells_scalar(const ec__frame *fr, const ec__ray *r,
                                int32_t k0, int32_t n)
{
    const ec__class *cl = fr->cls;
    const int32_t *nb = fr->pyr->nb[0];
    int32_t i;
    for (i = 0; i < n; i++) {
        float t = ec__sample_t(fr, k0 + i);
        int32_t x = ec__cell(coord(r, 0, t), fr->n[0]);
        int32_t y = ec__cell(coord(r, 1, t), fr->n[1]);
        int32_t z = ec__cell(coord(r, 2, t), fr->n[2]);
        if (!ec__cellbit(cl, cl->cell_t, nb, fr->leaf, x, y, z))
            return i;
    }
    return n;
}

/* Position at t (coord's operations) and direction of queued lane j. */
static inline void lane_pos(const ec__shadeq *q, int32_t j, float t,
                            float u[3], float d[3])
{
    int32_t s = q->slot[j];
    int a;
    for (a = 0; a < 3; a++) {
        u[a] = q->ue[a][s] + t * q->ud[a][s];
        d[a] = q->d[a][s];
    }
}

EC_INLINE void shade_scalar_ty(const ec__frame *fr, const ec__shadeq *q,
                               float *rgb, const int32_t type)
{
    int32_t j;
    for (j = 0; j < q->n; j++) {
        float t = ec__sample_t(fr, q->k[j]), u[3], d[3], c4[4], o[3];
        lane_pos(q, j, t, u, d);
        ec__tf_eval(&fr->tf, q->val[j], c4);
        shade_ty(fr->vol, type, fr->gradient, &fr->shade, u, d, t, c4, o);
        rgb[j] = o[0];
        rgb[EC__BATCH + j] = o[1];
        rgb[2 * EC__BATCH + j] = o[2];
    }
}

#define EC__SCALAR_KERN(name, type)                                        \
    static uint32_t sample_##name(const ec__frame *fr, const ec__ray *r,   \
                                  int32_t k0, int32_t n, float *val,       \
                                  float *alpha)                            \
    {                                                                      \
        return sample_scalar_ty(fr, r, k0, n, val, alpha, type);           \
    }                                                                      \
    static void shade_##name(const ec__frame *fr, const ec__shadeq *q,     \
                             float *rgb)                                   \
    {                                                                      \
        shade_scalar_ty(fr, q, rgb, type);                                 \
    }
EC__SCALAR_KERN(u8, EC_U8)
EC__SCALAR_KERN(u16, EC_U16)
EC__SCALAR_KERN(i16, EC_I16)
EC__SCALAR_KERN(f32, EC_F32)
#undef EC__SCALAR_KERN

static const ec__kern kern_scalar[4] = {
    {sample_u8, shade_u8, ec__opaque_cells_scalar},
    {sample_u16, shade_u16, ec__opaque_cells_scalar},
    {sample_i16, shade_i16, ec__opaque_cells_scalar},
    {sample_f32, shade_f32, ec__opaque_cells_scalar}
};

const ec__kern *ec__kern_scalar(int32_t type)
{
    return &kern_scalar[type - EC_U8];
}

/* Nearest interpolation: the value of the nearest voxel, its TF lookup,
 * and shading from the voxel-lattice gradient (grad_nearest_f). */
EC_INLINE uint32_t sample_nearest_ty(const ec__frame *fr, const ec__ray *r,
                                     int32_t k0, int32_t n, float *val,
                                     float *alpha, const int32_t type)
{
    int32_t i;
    uint32_t mask = 0;
    for (i = 0; i < n; i++) {
        float t = ec__sample_t(fr, k0 + i), u[3];
        u[0] = coord(r, 0, t);
        u[1] = coord(r, 1, t);
        u[2] = coord(r, 2, t);
        val[i] = nearest_ty(fr->vol, type, u);
        alpha[i] = ec__tf_alpha(&fr->tf, val[i]);
        mask |= (uint32_t)(alpha[i] > 0.0f) << i;
    }
    return mask;
}

EC_INLINE void shade_nearest_ty(const ec__frame *fr, const ec__shadeq *q,
                                float *rgb, const int32_t type)
{
    int32_t j;
    for (j = 0; j < q->n; j++) {
        float t = ec__sample_t(fr, q->k[j]), u[3], d[3], c4[4], o[3];
        ec__tf_eval(&fr->tf, q->val[j], c4);
        if (fr->shade.on) {
            float g[3];
            lane_pos(q, j, t, u, d);
            grad_nearest_f(fr->vol, type, u, g);
            light_f(&fr->shade, g, d, t, c4, o);
        } else {
            o[0] = c4[0];
            o[1] = c4[1];
            o[2] = c4[2];
        }
        rgb[j] = o[0];
        rgb[EC__BATCH + j] = o[1];
        rgb[2 * EC__BATCH + j] = o[2];
    }
}

#define EC__NEAREST_KERN(name, type)                                       \
    static uint32_t sample_n_##name(const ec__frame *fr,                 \
                                    const ec__ray *r, int32_t k0,          \
                                    int32_t n, float *val, float *alpha)   \
    {                                                                      \
        return sample_nearest_ty(fr, r, k0, n, val, alpha, type);          \
    }                                                                      \
    static void shade_n_##name(const ec__frame *fr, const ec__shadeq *q,   \
                               float *rgb)                                 \
    {                                                                      \
        shade_nearest_ty(fr, q, rgb, type);                                \
    }
EC__NEAREST_KERN(u8, EC_U8)
EC__NEAREST_KERN(u16, EC_U16)
EC__NEAREST_KERN(i16, EC_I16)
EC__NEAREST_KERN(f32, EC_F32)
#undef EC__NEAREST_KERN

static const ec__kern kern_nearest[4] = {
    {sample_n_u8, shade_n_u8, ec__opaque_cells_scalar},
    {sample_n_u16, shade_n_u16, ec__opaque_cells_scalar},
    {sample_n_i16, shade_n_i16, ec__opaque_cells_scalar},
    {sample_n_f32, shade_n_f32, ec__opaque_cells_scalar}
};

const ec__kern *ec__kern_nearest(int32_t type)
{
    return &kern_nearest[type - EC_U8];
}

/* Double precision (docs/SPEC-NOTES.md): the m non-empty samples k0 +
 * lane[j] of a batch (emptiness as float decided it) composited into
 * accd in order, each with its value, TF lookup and shading in double;
 * returns the lane index at which early termination stops the ray, or
 * m. */
static int32_t composite_double(const ec__frame *fr, const ec__ray *r,
                                int32_t k0, int32_t m, const int32_t *lane,
                                const float *val, unsigned flags,
                                double accd[4])
{
    const ec_volume *v = fr->vol;
    const int nearest = fr->interp == EC_INTERP_NEAREST;
    int32_t j;
    for (j = 0; j < m; j++) {
        float t = ec__sample_t(fr, k0 + lane[j]), u[3];
        double c[4], w;
        u[0] = coord(r, 0, t);
        u[1] = coord(r, 1, t);
        u[2] = coord(r, 2, t);
        if (nearest) {
            tf_eval_d(fr, (double)val[lane[j]], c);
        } else {
            double ud[3];
            ud[0] = u[0];
            ud[1] = u[1];
            ud[2] = u[2];
            tf_eval_d(fr, trilinear_d(v, v->type, ud), c);
        }
        w = (1.0 - accd[3]) * c[3];
        if (!(flags & EC__M_ALPHA)) {
            double rgb[3];
            if (fr->shade.on) {
                double g[3];
                if (nearest) grad_nearest_d(v, v->type, u, g);
                else if (fr->gradient == EC_GRADIENT_VOXEL)
                    grad_voxel_d(v, v->type, u, g);
                else if (fr->gradient == EC_GRADIENT_CELL)
                    grad_cell_d(v, v->type, u, g);
                else grad_trilinear_d(v, v->type, u, g);
                light_d(&fr->shade, g, r->d, (double)t, c, rgb);
            } else {
                rgb[0] = c[0];
                rgb[1] = c[1];
                rgb[2] = c[2];
            }
            accd[0] += w * rgb[0];
            accd[1] += w * rgb[1];
            accd[2] += w * rgb[2];
        }
        accd[3] += w;
        if (accd[3] >= fr->a_stop_d) return j;
    }
    return m;
}

/* -------------------------------------------------------------- march */

/* Shades the queued samples and adds their weighted colours to their
 * pixels in queue order, which is each ray's sample order. */
void ec__shadeq_flush(const ec__frame *fr, ec__shadeq *q)
{
    float rgb[3 * EC__BATCH];
    int32_t j, n = q->n;
    if (n == 0) return;
    for (j = n; j < EC__BATCH; j++) {
        q->k[j] = q->k[n - 1];
        q->val[j] = q->val[n - 1];
        q->slot[j] = q->slot[n - 1];
    }
    fr->kern->shade(fr, q, rgb);
    /* a ray's consecutive lanes (a run of one pixel) are added in
     * registers and the pixel is written once a run: the same additions
     * in the same order, without a store and a load of the pixel between
     * two of them on the chain of its sum */
    for (j = 0; j < n;) {
        float *p = q->dst[j];
        float c0 = p[0], c1 = p[1], c2 = p[2];
        do {
            const float w = q->w[j];
            c0 += w * rgb[j];
            c1 += w * rgb[EC__BATCH + j];
            c2 += w * rgb[2 * EC__BATCH + j];
            j++;
        } while (j < n && q->dst[j] == p);
        p[0] = c0;
        p[1] = c1;
        p[2] = c2;
    }
    q->n = 0;
    q->n_slots = 0;
}

/* Gives ray r (pixel dst) the queue's next slot, unless the last slot is
 * already its own; returns that slot. */
static inline int32_t queue_ray(ec__shadeq *q, const ec__ray *r, float *dst)
{
    int32_t s;
    /* a ray is known by its pixel (the ray struct's address is reused) */
    if (q->n_slots > 0 && q->last == (const void *)dst) return q->n_slots - 1;
    s = q->n_slots++;
    q->ue[0][s] = r->ue[0];
    q->ue[1][s] = r->ue[1];
    q->ue[2][s] = r->ue[2];
    q->ud[0][s] = r->ud[0];
    q->ud[1][s] = r->ud[1];
    q->ud[2][s] = r->ud[2];
    q->d[0][s] = r->d[0];
    q->d[1][s] = r->d[1];
    q->d[2][s] = r->d[2];
    q->last = dst;
    return s;
}

/* Composites the non-empty samples of a batch at k (bit i of mask:
 * sample k + i, opacity alpha[i], value val[i]) onto opacity *acc_a, in
 * order, up to the one that reaches a_stop, and queues them for shading
 * when colour is set (the same operations as ec__composite). Returns the
 * lane of the sample the ray stops at, or -1 if it goes on. */
static inline int32_t composite_batch(const ec__frame *fr, ec__shadeq *q,
                                      const ec__ray *r, float *dst,
                                      int32_t k, uint32_t mask,
                                      const float *val, const float *alpha,
                                      float *acc_a, int colour)
{
    const float a_stop = fr->a_stop;
    float a = *acc_a;
    int32_t n = q->n, s = colour ? queue_ray(q, r, dst) : 0, stop = -1;
    for (; mask; mask &= mask - 1u) {
        int32_t l = ec__lowest_bit(mask);
        float w = (1.0f - a) * alpha[l];
        a += w;
        if (colour) {
            q->k[n] = k + l;
            q->val[n] = val[l];
            q->w[n] = w;
            q->dst[n] = dst;
            q->slot[n] = s;
            if (++n == EC__BATCH) {
                q->n = n;
                ec__shadeq_flush(fr, q);
                n = 0;
                /* the ray takes a slot again if it queues more */
                if (a < a_stop && (mask & (mask - 1u)))
                    s = queue_ray(q, r, dst);
            }
        }
        if (a >= a_stop) {
            stop = l;
            break;
        }
    }
    q->n = n;
    *acc_a = a;
    return stop;
}

/* The march: at each batch head the classification decides whether to
 * jump; otherwise the next EC__BATCH samples are evaluated together (an
 * empty sample past the head is evaluated instead of skipped, which
 * changes no pixel), and the non-empty ones are shaded and composited in
 * order. The batch structure is the same for every ISA, so the sample
 * counts are too. */
void ec__march(const ec__frame *fr, const ec__ray *r, int32_t k_start,
               unsigned flags, float *dst, ec__shadeq *q, ec__ray_out *o)
{
    const ec_pyramid *p = fr->pyr;
    const ec__kern *kern = fr->kern;
    const int32_t *nb = p->nb[0];
    const uint8_t *bt = fr->cls ? fr->cls->blk_t : NULL;
    const unsigned skip = flags & EC__M_BLOCKS;
    int32_t k = k_start > r->k_in ? k_start : r->k_in;
    /* k_out is the ray's exit once exact; before, a bound below it
     * (ec__ray_setup), made exact where a batch or the end reaches it */
    int32_t k_out = r->k_out;
    int exact = r->k_exact;
    float acc_a = 0.0f;    /* opacity; the colour accumulates in dst */
    double accd[4] = {0.0, 0.0, 0.0, 0.0};
    uint32_t samples = 0;
    int colour, was_empty = 1;

    flags |= fr->mflags;
    if (!dst) flags |= EC__M_ALPHA;
    colour = !(flags & EC__M_ALPHA);
    if (dst) dst[0] = dst[1] = dst[2] = 0.0f;
    o->z = INFINITY;
    o->s = INFINITY;
    o->k_first = -1;
    o->k_dblock = -1;
    o->k_stop = -1;
    for (;;) {
        float val[EC__BATCH_MAX], alpha[EC__BATCH_MAX];
        int32_t n, len, stop;
        uint32_t mask;
        if (!exact && k >= k_out - EC__BATCH_MAX) {
            k_out = exit_exact(fr, r);
            exact = 1;
        }
        if (k >= k_out) break;
        /* a batch after one with non-empty samples lies at or just past
         * a surface: evaluating it is exact and cheaper than looking up
         * a jump that is rarely there */
        if ((flags & EC__M_DIST) && was_empty) {
            /* distance map: jump from any transparent cell */
            float t = ec__sample_t(fr, k);
            int32_t c[3], D;
            c[0] = ec__cell(coord(r, 0, t), fr->n[0]);
            c[1] = ec__cell(coord(r, 1, t), fr->n[1]);
            c[2] = ec__cell(coord(r, 2, t), fr->n[2]);
            D = fr->dist[(size_t)c[0] + (size_t)fr->nc[0] *
                         ((size_t)c[1] + (size_t)fr->nc[1] * (size_t)c[2])];
            if (D) {
                k = jump_dist(fr, r, k, c, D);
                continue;
            }
        }
        if (skip && was_empty) {
            const ec__class *cl = fr->cls;
            float t = ec__sample_t(fr, k);
            int32_t bc[3];
            size_t b;
            bc[0] = cl->cdiv[0][ec__cell(coord(r, 0, t), fr->n[0]) + 1];
            bc[1] = cl->cdiv[1][ec__cell(coord(r, 1, t), fr->n[1]) + 1];
            bc[2] = cl->cdiv[2][ec__cell(coord(r, 2, t), fr->n[2]) + 1];
            b = (size_t)bc[0] + (size_t)nb[0] *
                ((size_t)bc[1] + (size_t)nb[1] * (size_t)bc[2]);
            if (bt[b]) {
                /* with the cell test below, a leaf block alone is
                 * passed faster by testing its samples' cells than by a
                 * verified jump */
                int32_t kj = jump_blocks(fr, r, k, bc,
                                         (flags & EC__M_TCELLS) ? 1 : 0);
                if (kj != k) {
                    k = kj;
                    continue;
                }
            }
            if ((flags & EC__M_DBLOCK) && o->k_dblock < 0 && !bt[b])
                o->k_dblock = k;
        }
        if ((flags & EC__M_TCELLS) && was_empty) {
            /* samples in transparent cells are empty (Lemma 1): they are
             * passed over, up to the end of the ray in one call, and the
             * batch starts at the first one in a cell that is not. A
             * block jump, where the ray takes them, comes first: it can
             * pass a run of cells the test would read one by one. */
            k += kern->opaque_cells(fr, r, k, k_out - k);
            if (k == k_out) continue;
        }
        if (o->s == INFINITY) o->s = ec__sample_t(fr, k);
        len = was_empty ? EC__BATCH_MAX : EC__BATCH;
        n = k_out - k < len ? k_out - k : len;
        mask = kern->sample(fr, r, k, n, val, alpha);
        was_empty = mask == 0;
        if (mask == 0) {
            samples += (uint32_t)n;
            k += n;
            continue;
        }
        if (o->k_first < 0) {
            o->k_first = k + ec__lowest_bit(mask);
            o->z = ec__sample_t(fr, o->k_first);
            if (flags & EC__M_FIRST) {
                samples += (uint32_t)(o->k_first - k) + 1u;
                o->k_stop = o->k_first + 1;
                break;
            }
        }
        if (fr->precision == EC_PRECISION_DOUBLE) {
            int32_t lane[EC__BATCH_MAX], m, j;
            for (m = 0; mask; mask &= mask - 1u)
                lane[m++] = ec__lowest_bit(mask);
            j = composite_double(fr, r, k, m, lane, val, flags, accd);
            stop = j < m ? lane[j] : -1;
        } else {
            /* opacity alone decides where the ray stops; the samples up
             * to there are queued for shading, and the queue is shaded in
             * full batches, its colours added in sample order */
            stop = composite_batch(fr, q, r, dst, k, mask, val, alpha,
                                   &acc_a, colour);
        }
        if (stop >= 0) {
            samples += (uint32_t)stop + 1u;
            o->k_stop = k + stop + 1;
            break;
        }
        samples += (uint32_t)n;
        k += n;
    }
    if (o->k_stop < 0) o->k_stop = k_out;   /* the exit: exact here */
    if (fr->precision == EC_PRECISION_DOUBLE) {
        if (colour) {
            dst[0] = (float)accd[0];
            dst[1] = (float)accd[1];
            dst[2] = (float)accd[2];
        }
        acc_a = (float)accd[3];
    }
    o->alpha = acc_a;
    o->samples = samples;
}
