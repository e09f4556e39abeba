/* SPDX-License-Identifier: MIT */
/*
 * Camera paths of the optional I/O part: the frames of a fly-through from
 * the cameras of a path file. Up to as many frames as cameras, frames are
 * cameras picked evenly along the file (first and last included). More
 * frames interpolate: eyes on a centripetal Catmull-Rom spline through the
 * cameras' eyes (the cameras are the knots; Barry-Goldman's evaluation),
 * orientations by quaternion slerp between the cameras of each span, and
 * frames at constant speed along the spline's arc length.
 */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"
#include "ec_io.h"
#include "io_internal.h"

/* Samples per span for the arc-length table. */
#define PATH_SUB 64

typedef struct pq {
    double w, x, y, z;
} pq;

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3d(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static int norm3(double v[3])
{
    double l = sqrt(dot3(v, v));
    if (!(l > 1e-300)) return 0;
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
    return 1;
}

/* Orientation of a camera (forward f, up u) as the rotation taking the
 * axes (x, y, z) to (r, u', -f), r = f x u, u' = r x f; 0 if degenerate. */
static int cam_quat(const float *c, pq *q)
{
    double f[3] = {c[3], c[4], c[5]}, up[3] = {c[6], c[7], c[8]};
    double r[3], u[3], m[3][3], tr;
    if (!norm3(f)) return 0;
    cross3d(f, up, r);
    if (!norm3(r)) return 0;
    cross3d(r, f, u);
    /* columns: r, u, -f */
    m[0][0] = r[0]; m[0][1] = u[0]; m[0][2] = -f[0];
    m[1][0] = r[1]; m[1][1] = u[1]; m[1][2] = -f[1];
    m[2][0] = r[2]; m[2][1] = u[2]; m[2][2] = -f[2];
    tr = m[0][0] + m[1][1] + m[2][2];
    if (tr > 0.0) {
        double s = 2.0 * sqrt(tr + 1.0);
        q->w = 0.25 * s;
        q->x = (m[2][1] - m[1][2]) / s;
        q->y = (m[0][2] - m[2][0]) / s;
        q->z = (m[1][0] - m[0][1]) / s;
    } else if (m[0][0] > m[1][1] && m[0][0] > m[2][2]) {
        double s = 2.0 * sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]);
        q->w = (m[2][1] - m[1][2]) / s;
        q->x = 0.25 * s;
        q->y = (m[0][1] + m[1][0]) / s;
        q->z = (m[0][2] + m[2][0]) / s;
    } else if (m[1][1] > m[2][2]) {
        double s = 2.0 * sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]);
        q->w = (m[0][2] - m[2][0]) / s;
        q->x = (m[0][1] + m[1][0]) / s;
        q->y = 0.25 * s;
        q->z = (m[1][2] + m[2][1]) / s;
    } else {
        double s = 2.0 * sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]);
        q->w = (m[1][0] - m[0][1]) / s;
        q->x = (m[0][2] + m[2][0]) / s;
        q->y = (m[1][2] + m[2][1]) / s;
        q->z = 0.25 * s;
    }
    return 1;
}

static pq slerp(pq a, pq b, double t)
{
    double d = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z, s0, s1, l;
    pq o;
    if (d < 0.0) { /* the shorter way round */
        b.w = -b.w; b.x = -b.x; b.y = -b.y; b.z = -b.z;
        d = -d;
    }
    if (d > 0.9995) {
        s0 = 1.0 - t;
        s1 = t;
    } else {
        double th = acos(d), sn = sin(th);
        s0 = sin((1.0 - t) * th) / sn;
        s1 = sin(t * th) / sn;
    }
    o.w = s0 * a.w + s1 * b.w;
    o.x = s0 * a.x + s1 * b.x;
    o.y = s0 * a.y + s1 * b.y;
    o.z = s0 * a.z + s1 * b.z;
    l = sqrt(o.w * o.w + o.x * o.x + o.y * o.y + o.z * o.z);
    o.w /= l; o.x /= l; o.y /= l; o.z /= l;
    return o;
}

/* forward = -(third column), up = second column of the rotation. */
static void quat_cam(pq q, float *out)
{
    double w = q.w, x = q.x, y = q.y, z = q.z;
    out[3] = (float)-(2.0 * (x * z + w * y));
    out[4] = (float)-(2.0 * (y * z - w * x));
    out[5] = (float)-(1.0 - 2.0 * (x * x + y * y));
    out[6] = (float)(2.0 * (x * y - w * z));
    out[7] = (float)(1.0 - 2.0 * (x * x + z * z));
    out[8] = (float)(2.0 * (y * z + w * x));
}

/* The four control points of span i (eyes i-1 .. i+2, mirrored at the
 * ends) and their centripetal knots. */
static void span_points(const float *cams, int32_t n, int32_t i, double p[4][3],
                        double t[4])
{
    int k, a;
    for (k = 0; k < 4; k++) {
        int32_t j = i - 1 + k;
        for (a = 0; a < 3; a++) {
            if (j < 0)
                p[k][a] = 2.0 * cams[a] - cams[9 + a];
            else if (j >= n)
                p[k][a] = 2.0 * cams[9 * (size_t)(n - 1) + (size_t)a] -
                          cams[9 * (size_t)(n - 2) + (size_t)a];
            else
                p[k][a] = cams[9 * (size_t)j + (size_t)a];
        }
    }
    t[0] = 0.0;
    for (k = 1; k < 4; k++) {
        double d[3], dd;
        for (a = 0; a < 3; a++) d[a] = p[k][a] - p[k - 1][a];
        dd = sqrt(sqrt(dot3(d, d))); /* |d|^0.5: centripetal */
        t[k] = t[k - 1] + (dd > 1e-9 ? dd : 1e-9);
    }
}

/* The eye at fraction u in [0, 1] of span i. */
static void span_eye(const double p[4][3], const double t[4], double u,
                     double out[3])
{
    double tt = t[1] + u * (t[2] - t[1]);
    int a;
    for (a = 0; a < 3; a++) {
        double a1 = ((t[1] - tt) * p[0][a] + (tt - t[0]) * p[1][a]) / (t[1] - t[0]);
        double a2 = ((t[2] - tt) * p[1][a] + (tt - t[1]) * p[2][a]) / (t[2] - t[1]);
        double a3 = ((t[3] - tt) * p[2][a] + (tt - t[2]) * p[3][a]) / (t[3] - t[2]);
        double b1 = ((t[2] - tt) * a1 + (tt - t[0]) * a2) / (t[2] - t[0]);
        double b2 = ((t[3] - tt) * a2 + (tt - t[1]) * a3) / (t[3] - t[1]);
        out[a] = ((t[2] - tt) * b1 + (tt - t[1]) * b2) / (t[2] - t[1]);
    }
}

static ec_status path_frames(const float *cams, int32_t n, int32_t frames,
                             const ec_io_read_options *opt, float **out,
                             char *msg, size_t msg_size)
{
    ec_io_read_options o;
    float *fr;
    double *arc = NULL;
    pq *q = NULL;
    int32_t f, i;
    ec_status st;
    if (out) *out = NULL;
    if (!cams || !out || n < 1 || frames < 1) {
        ec__io_msg(msg, msg_size, "ec_io_path_frames: NULL argument, no "
                   "camera or no frame");
        return EC_EINVAL;
    }
    st = ec__io_options(opt, &o, "ec_io_path_frames", msg, msg_size);
    if (st != EC_OK) return st;
    if ((size_t)frames > SIZE_MAX / (9 * sizeof(float))) {
        ec__io_msg(msg, msg_size, "ec_io_path_frames: %ld frames overflow",
                   (long)frames);
        return EC_EOVERFLOW;
    }
    fr = (float *)ec__io_alloc(&o, (size_t)frames * 9 * sizeof(float));
    if (!fr) {
        ec__io_msg(msg, msg_size, "ec_io_path_frames: out of memory");
        return EC_ENOMEM;
    }
    if (frames <= n || n == 1) {
        /* cameras picked evenly along the file */
        for (f = 0; f < frames; f++) {
            int32_t idx = frames == 1 || n == 1
                              ? 0
                              : (int32_t)(((int64_t)f * (n - 1) +
                                           (frames - 1) / 2) / (frames - 1));
            memcpy(fr + 9 * (size_t)f, cams + 9 * (size_t)idx, 9 * sizeof(float));
        }
        *out = fr;
        return EC_OK;
    }
    arc = (double *)ec__io_alloc(&o, ((size_t)(n - 1) * PATH_SUB + 1) *
                                         sizeof(double));
    q = (pq *)ec__io_alloc(&o, (size_t)n * sizeof(pq));
    if (!arc || !q) {
        ec__io_free(&o, arc);
        ec__io_free(&o, q);
        ec__io_free(&o, fr);
        ec__io_msg(msg, msg_size, "ec_io_path_frames: out of memory");
        return EC_ENOMEM;
    }
    for (i = 0; i < n; i++) {
        if (!cam_quat(cams + 9 * (size_t)i, &q[i])) {
            ec__io_free(&o, arc);
            ec__io_free(&o, q);
            ec__io_free(&o, fr);
            ec__io_msg(msg, msg_size,
                       "ec_io_path_frames: camera %ld has a zero forward "
                       "vector or an up vector parallel to it",
                       (long)i + 1);
            return EC_EINVAL;
        }
    }
    /* cumulative arc length at PATH_SUB samples a span */
    arc[0] = 0.0;
    for (i = 0; i + 1 < n; i++) {
        double p[4][3], t[4], prev[3];
        int k;
        span_points(cams, n, i, p, t);
        span_eye(p, t, 0.0, prev);
        for (k = 1; k <= PATH_SUB; k++) {
            double e[3], d[3];
            int a;
            span_eye(p, t, (double)k / PATH_SUB, e);
            for (a = 0; a < 3; a++) d[a] = e[a] - prev[a];
            arc[(size_t)i * PATH_SUB + (size_t)k] =
                arc[(size_t)i * PATH_SUB + (size_t)k - 1] + sqrt(dot3(d, d));
            memcpy(prev, e, sizeof prev);
        }
    }
    {
        const size_t m = (size_t)(n - 1) * PATH_SUB;
        const double total = arc[m];
        size_t j = 0;
        for (f = 0; f < frames; f++) {
            double s = total * (double)f / (double)(frames - 1), u, e[3];
            double p[4][3], t[4];
            int32_t span;
            int a;
            float *c = fr + 9 * (size_t)f;
            while (j + 1 < m && arc[j + 1] < s) j++;
            /* s lies in [arc[j], arc[j+1]]: within that sample interval,
             * bisect for the point whose chord from its start is the
             * remaining length (chord and arc agree closely there) */
            if (total > 0.0 && arc[j + 1] > arc[j]) {
                double r = s - arc[j], lo = 0.0, hi = 1.0, e0[3];
                int32_t sp = (int32_t)(j / PATH_SUB);
                double u0 = (double)(j - (size_t)sp * PATH_SUB) / PATH_SUB;
                int it;
                span_points(cams, n, sp, p, t);
                span_eye(p, t, u0, e0);
                if (r < 0.0) r = 0.0;
                for (it = 0; it < 40; it++) {
                    double mid = 0.5 * (lo + hi), em[3], d[3];
                    span_eye(p, t, u0 + mid / PATH_SUB, em);
                    for (a = 0; a < 3; a++) d[a] = em[a] - e0[a];
                    if (sqrt(dot3(d, d)) < r) lo = mid;
                    else hi = mid;
                }
                u = ((double)j + 0.5 * (lo + hi)) / PATH_SUB;
            } else {
                u = (double)f / (double)(frames - 1) * (double)(n - 1);
            }
            if (f == frames - 1) u = (double)(n - 1);
            span = (int32_t)u;
            if (span > n - 2) span = n - 2;
            u -= span;
            span_points(cams, n, span, p, t);
            span_eye(p, t, u, e);
            for (a = 0; a < 3; a++) c[a] = (float)e[a];
            quat_cam(slerp(q[span], q[span + 1], u), c);
            if (f == 0) memcpy(c, cams, 9 * sizeof(float));
            if (f == frames - 1)
                memcpy(c, cams + 9 * (size_t)(n - 1), 9 * sizeof(float));
        }
    }
    ec__io_free(&o, arc);
    ec__io_free(&o, q);
    *out = fr;
    return EC_OK;
}

ec_status ec_io_path_frames(const float *cams, int32_t n, int32_t frames,
                            const ec_io_read_options *opt, float **out,
                            char *msg, size_t msg_size)
{
    char local[EC__IO_MSG_LOCAL] = "";
    char *m = msg && msg_size ? msg : local;
    size_t ms = msg && msg_size ? msg_size : sizeof local;
    return ec__io_report(opt, path_frames(cams, n, frames, opt, out, m, ms), m);
}
