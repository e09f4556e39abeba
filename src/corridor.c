/* SPDX-License-Identifier: MIT */
/*
 * Corridors (docs/ALGORITHM.md): the DDA walk of a ray over the padded
 * leaf block grid, which gives the corridor length that the progressive
 * method passes on to later levels.
 */
#include "frame.h"
#include "classify.h"
#include "pyramid.h"

/* Where the ray enters the padded grid of cubes of edge `size` (cells),
 * cube q covering u in [q*size, (q+1)*size], q in [-1, dims]: on entry
 * *t = t0 and *tout = cap; returns 0 if the ray misses the grid before
 * cap, else 1 with *t the entry, *tout the exit (or cap), q the cube at
 * *t (on an exit face, the cube the ray goes into) and inv[a] =
 * 1 / ud[a] (0 where ud[a] = 0). Plane crossings are then
 * (plane - ue) * inv: the reciprocal's rounding (relative 2^-53) is part
 * of the DDA error budget of ALGORITHM.md. */
static int grid_enter(const ec__ray *r, double dt, double size,
                      const int32_t dims[3], double *t, double *tout,
                      int32_t q[3], double inv[3])
{
    double tin = *t, tmax = *tout;
    int a;
    for (a = 0; a < 3; a++) {
        double ue = r->ue[a], ud = r->ud[a];
        double lo = -size, hi = ((double)dims[a] + 1.0) * size;
        inv[a] = r->inv_ud[a] * dt;
        if (ud == 0.0) {
            if (ue < lo || ue > hi) return 0;
            continue;
        }
        {
            double t1 = (lo - ue) / ud, t2 = (hi - ue) / ud;
            if (t1 > t2) { double x = t1; t1 = t2; t2 = x; }
            if (t1 > tin) tin = t1;
            if (t2 < tmax) tmax = t2;
        }
    }
    if (tin >= tmax) return 0;
    for (a = 0; a < 3; a++) {
        double u = (double)r->ue[a] + tin * (double)r->ud[a];
        double f = ec_floor(u / size);
        if (f < -1.0) f = -1.0;
        if (f > (double)dims[a]) f = (double)dims[a];
        if (r->ud[a] < 0.0 && f == u / size && f > -1.0) f -= 1.0;
        q[a] = (int32_t)f;
    }
    *t = tin;
    *tout = tmax;
    return 1;
}

/* The corridor: a DDA over cubes of edge B, the padded leaf grid with the
 * corridor flags blk_n, from t0 up to cap; returns the t at which the ray
 * first enters a leaf block whose flag is 0, or cap if none before cap
 * (blocks outside the padded grid count as having the flag). Next plane
 * crossings are computed from the plane index (no accumulated error). The
 * walk takes whole cubes of the AND pyramid of blk_n at once: a pyramid
 * cube whose flag is 1 contains only leaf blocks whose flag is 1, so the
 * walk finds the same first leaf block with flag 0, and the t at which the
 * ray enters it comes from the same plane-crossing formula. On leaving a
 * pyramid cube, the leaf index along the other axes is recomputed from the
 * ray and clamped into the cube's range, which the ray cannot have left on
 * those axes before its exit.
 */
double ec__corridor(const ec__frame *fr, const ec__ray *r, double t0,
                    double cap)
{
    const ec__class *cl = fr->cls;
    const double size = (double)fr->leaf;
    const int32_t *dims = fr->pyr->nb[0], *pb = cl->pb;
    double t = t0, tout = cap, inv[3];
    int32_t p[3], stp[3];
    int a;
    if (!grid_enter(r, (double)fr->dt, size, dims, &t, &tout, p, inv))
        return cap;
    for (a = 0; a < 3; a++) {
        p[a] += 1;                   /* padded index */
        stp[a] = r->ud[a] > 0.0f ? 1 : (r->ud[a] < 0.0f ? -1 : 0);
    }
    for (;;) {
        double best = 1e300;
        int32_t l = 0, an = -1, np;
        if (!cl->blk_n[(size_t)p[0] + (size_t)pb[0] *
                       ((size_t)p[1] + (size_t)pb[1] * (size_t)p[2])])
            return t;
        while (l + 1 < cl->nh_levels) {
            const int32_t *d = cl->nh_dims[l + 1];
            int32_t s1 = l + 1;
            if (!cl->blk_nh[cl->nh_off[l + 1] + (size_t)(p[0] >> s1) +
                            (size_t)d[0] * ((size_t)(p[1] >> s1) +
                                            (size_t)d[1] *
                                            (size_t)(p[2] >> s1))])
                break;
            l++;
        }
        for (a = 0; a < 3; a++) {
            int32_t q = p[a] >> l, edge;
            double tm;
            if (!stp[a]) continue;
            edge = stp[a] > 0 ? (q + 1) << l : q << l;
            tm = ((double)(edge - 1) * size - (double)r->ue[a]) * inv[a];
            if (tm < best) {
                best = tm;
                an = a;
            }
        }
        if (an < 0 || best >= tout) return cap;
        if (best > t) t = best;
        np = stp[an] > 0 ? ((p[an] >> l) + 1) << l : ((p[an] >> l) << l) - 1;
        if (np < 0 || np > dims[an] + 1) return cap;
        if (l > 0)
            for (a = 0; a < 3; a++) {
                int32_t q0, q1;
                double f;
                if (a == an || !stp[a]) continue;
                q0 = (p[a] >> l) << l;
                q1 = q0 + (1 << l) - 1;
                if (q1 > dims[a] + 1) q1 = dims[a] + 1;
                f = ec_floor(((double)r->ue[a] + t * (double)r->ud[a]) / size) + 1.0;
                p[a] = f < (double)q0 ? q0 : (f > (double)q1 ? q1 : (int32_t)f);
            }
        p[an] = np;
    }
}
