/* SPDX-License-Identifier: MIT */
/*
 * Double precision (EC_PRECISION_DOUBLE, docs/SPEC-NOTES.md): the double
 * branch of ec__march. The scalar float kernels decide which samples are
 * empty; each non-empty one is then evaluated in double (its trilinear
 * value, or the nearest voxel's, the TF lookup, the gradient of the
 * frame's mode or of the nearest-neighbour field, SPEC 4 lighting) and
 * composited in double. Positions, cells, jumps and the emptiness test
 * are the float ones, so classification and skipping stay exact.
 */
#include "frame.h"
#include "volume.h"
#include "tf.h"
#include "shade.h"
#include "nearest.h"
#include "ec_math.h"

/* --------------------------------------------- double-precision path */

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
            d[a][q] = (double)ec__voxel_ty(v, type, hi[0], hi[1], hi[2]) -
                      (double)ec__voxel_ty(v, type, lo[0], lo[1], lo[2]);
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
    return ec__pow(c, (double)e);
}

/* SPEC 4 lighting in double. */
static void light_d(const ec__shade *sh, const double g[3], const float d[3],
                    double t, const double rgb[3], double out[3])
{
    double gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2], f;
    int a;
    if (gg > 0.0) {
        double c = ec_fabs(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / ec_sqrt(gg);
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

/* Double precision (docs/SPEC-NOTES.md): the m non-empty samples k0 +
 * lane[j] of a batch (emptiness as float decided it) composited into
 * accd in order, each with its value, TF lookup and shading in double;
 * returns the lane index at which early termination stops the ray, or
 * m. */
int32_t ec__composite_double(const ec__frame *fr, const ec__ray *r,
                             int32_t k0, int32_t m, const int32_t *lane,
                             unsigned flags, double accd[4])
{
    const ec_volume *v = fr->vol;
    const int nearest = fr->interp == EC_INTERP_NEAREST;
    int32_t j;
    for (j = 0; j < m; j++) {
        float t = ec__sample_t(fr, k0 + lane[j]), u[3];
        double c[4], w;
        u[0] = ec__coord(r, 0, t);
        u[1] = ec__coord(r, 1, t);
        u[2] = ec__coord(r, 2, t);
        if (nearest) {
            tf_eval_d(fr, (double)ec__nearest_ty(v, v->type, u), c);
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
                if (nearest) ec__grad_nearest_d(v, v->type, u, g);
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
