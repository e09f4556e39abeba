/* SPDX-License-Identifier: MIT */
/*
 * Rays: a pixel's ray in voxel coordinates and the samples it has in the
 * domain. Sample k sits at t_k = (float)k * dt and voxel coordinate
 * u = ue + t_k * ud (ec__sample_t and ec__coord in frame.h; ue = (eye -
 * origin) / spacing, ud = d / spacing, both rounded to float once per
 * ray). Along a ray every coordinate is a monotone function of k, so
 * "inside the domain on an axis" and "t_k >= t" each hold on an interval
 * of k: the ray's entry k_in and exit k_out are found by exact searches
 * over k that start at a double estimate, the exit only where a march can
 * reach it (below it a bound is kept). Also the directions of a row's rays
 * in vectorised loops, and the first sample at or after a distance.
 */
#include "frame.h"
#include "volume.h"
#include "camera.h"

/* -------------------------------------------------------------- rays */

/* Axis condition at sample k: kind 0 is u >= 0, kind 1 is u <= n-1. */
static int axis_ok(const ec__frame *fr, const ec__ray *r, int a, int kind,
                   int32_t k)
{
    float u = ec__coord(r, a, ec__sample_t(fr, k));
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
        *dx = fr->u_err[a] * ec_fabs(iu) + 2.0;
    } else {
        /* the float product is kept only far from underflow (and its
         * reciprocal far from overflow) */
        float p = ray->ud[a] * fr->dt;
        iu = p > 1e-30f || p < -1e-30f
             ? (double)(1.0f / p)
             : 1.0 / ((double)ray->ud[a] * (double)fr->dt);
        g = (ray->ud[a] > 0.0f ? top - ue : 0.0 - ue) * iu;
        *dx = fr->u_err[a] * ec_fabs(iu) * (1.0 + 1.0 / 1048576.0) + 2.0 +
              ec_fabs(g) * (1.0 / 2097152.0);
    }
    *gx = g;
}

/* The exact exit: the smallest exit of the axes whose estimate can be the
 * first (an axis whose exit is surely after another axis's cannot end the
 * ray), each found by the exact search. */
int32_t ec__exit_exact(const ec__frame *fr, const ec__ray *ray)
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
        int32_t kout = ec__exit_exact(fr, ray);
        ray->k_exact = 1;
        if (ray->k_in >= kout) ray->k_in = kout = 0;
        ray->k_out = kout;
    }
    return ray->k_out;
}

/* Plane 6 of ec__row_dirs: per ray, a bound below which every sample is
 * inside the domain on every axis (ec__ray_setup_dir's ksafe), from the
 * exit estimate g = (face - ue) / (ud dt) of each axis in float, less its
 * margin: the section 0 bound u_err / |ud dt| + 2, the three roundings of
 * g (relative 3 * 2^-24, taken as 2^-20 of |g|), 2 more for the rounding
 * of the difference and a relative 2^-16 on the first term. An axis with
 * ud = 0 bounds nothing (ec__ray_setup_dir decides a ray parallel to its
 * faces); one whose ud dt is below 1e-20 in magnitude gives 0, so that the
 * exit is searched at once. Selects only, no division by 0; ray.c is
 * built with -fno-trapping-math (the Makefile), without which gcc 12
 * takes no loop whose selects read a quotient several lanes at once (the
 * same values either way: the option only lets a division be executed
 * where its exceptions could be raised). */
static void row_exit_bounds(const ec__frame *fr, int32_t n, float *out)
{
    const size_t m = (size_t)n;
    const float kmax = (float)(fr->k_tmax + 1), dt = fr->dt;
    float *restrict kb = out + 6 * m;
    int32_t i;
    int a;
    for (i = 0; i < n; i++) kb[i] = kmax;
    for (a = 0; a < 3; a++) {
        const float *restrict e = out + (size_t)(3 + a) * m;
        const float hi = (float)(fr->n[a] - 1) - fr->ue[a];
        const float lo = 0.0f - fr->ue[a];
        const float ue = (float)(fr->u_err[a] * (1.0 + 1.0 / 65536.0));
        for (i = 0; i < n; i++) {
            float u = e[i], p = u * dt;
            float pp = p + (p < 0.0f ? -1e-30f : 1e-30f);
            float ap = pp < 0.0f ? -pp : pp;
            float g = (u > 0.0f ? hi : lo) / pp;
            float ag = g < 0.0f ? -g : g;
            float c = g - (ue / ap + 4.0f + ag * (1.0f / 1048576.0f));
            c = ap < 1e-20f ? 0.0f : c;
            c = u != 0.0f ? c : kmax;
            kb[i] = c < kb[i] ? c : kb[i];
        }
    }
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
    row_exit_bounds(fr, n, out);
}

void ec__ray_setup(const ec__frame *fr, int32_t x, int32_t y, ec__ray *ray)
{
    /* a row of one pixel: the same loops as the frame's rows */
    float p[7];
    ec__row_dirs(fr, y, x, 1, 1, p);
    ec__ray_setup_dir(fr, p, p + 3, p[6], ray);
}

void ec__ray_setup_dir(const ec__frame *fr, const float d[3],
                       const float ud[3], float kb, ec__ray *ray)
{
    const int32_t ksafe = kb > 0.0f ? (int32_t)kb : 0;
    int32_t kin = 0;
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
    /* an eye in the domain (every endoscopic camera): sample 0 is inside
     * on every axis, for every direction, ud = 0 included */
    for (a = 0; a < 3 && !fr->eye_in; a++) {
        double ue = ray->ue[a], top = (double)(fr->n[a] - 1);
        if (ray->ud[a] == 0.0f) {
            if (!(ue >= 0.0 && ue <= top)) {
                /* parallel to this axis's faces, outside them: no sample */
                ray->k_in = ray->k_out = 0;
                ray->k_exact = 1;
                return;
            }
            continue;
        }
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
