/* SPDX-License-Identifier: MIT */
/*
 * Conformance with the normative rendering model (SPEC.md): trilinear
 * interpolation, transfer-function lookup and opacity correction, camera
 * rays, shading, compositing, early ray termination and the depth/skip
 * outputs. Expectations are computed here from the SPEC formulas (in float,
 * in the operation order the SPEC gives), never copied from the library.
 */
#include "ec_test.h"
#include "gradient.h"
#include "volume.h"
#include "tf.h"
#include "camera.h"
#include "shade.h"
#include <float.h>

/* ------------------------------------------------------------ helpers */

static size_t type_size(int32_t t)
{
    return t == EC_U8 ? 1 : t == EC_F32 ? 4 : 2;
}

/* Packs float values into a buffer of the given scalar type. */
static void *pack_typed(int32_t type, const float *v, size_t n)
{
    unsigned char *b = malloc(n * type_size(type) + 1);
    size_t i;
    assert_non_null(b);
    for (i = 0; i < n; i++) {
        switch (type) {
        case EC_U8: b[i] = (unsigned char)v[i]; break;
        case EC_U16: { uint16_t x = (uint16_t)v[i]; memcpy(b + 2 * i, &x, 2); break; }
        case EC_I16: { int16_t x = (int16_t)v[i]; memcpy(b + 2 * i, &x, 2); break; }
        default: memcpy(b + 4 * i, &v[i], 4); break;
        }
    }
    return b;
}

static ec_volume *mkvol(ec_ctx *ctx, int32_t type, int32_t nx, int32_t ny,
                        int32_t nz, const float sp[3], const float org[3],
                        const float *vals)
{
    ec_volume_desc d;
    ec_volume *v = NULL;
    void *buf = pack_typed(type, vals, (size_t)nx * ny * nz);
    ec_volume_desc_init(&d);
    d.nx = nx;
    d.ny = ny;
    d.nz = nz;
    d.type = type;
    memcpy(d.spacing, sp, sizeof d.spacing);
    if (org) memcpy(d.origin, org, sizeof d.origin);
    d.data = buf;
    assert_int_equal(ec_volume_create(ctx, &d, &v), EC_OK);
    free(buf);
    return v;
}

/* Reference volume: float values, x fastest. */
typedef struct rvol {
    int32_t n[3];
    float s[3], o[3];
    const float *v;
} rvol;

static float rv_at(const rvol *V, int32_t i, int32_t j, int32_t k)
{
    return V->v[(size_t)i + (size_t)V->n[0] * ((size_t)j + (size_t)V->n[1] * k)];
}

static float lerpf(float a, float b, float f) { return a + f * (b - a); }

/* SPEC 1 trilinear: i0 = min(floor(u), n-2), f = u - i0; x, y, z. */
static float ref_tri(const rvol *V, const float u[3])
{
    int32_t i0[3];
    float f[3];
    int a;
    for (a = 0; a < 3; a++) {
        int32_t i = (int32_t)floorf(u[a]);
        if (i > V->n[a] - 2) i = V->n[a] - 2;
        i0[a] = i;
        f[a] = u[a] - (float)i;
    }
    {
        int32_t i = i0[0], j = i0[1], k = i0[2];
        float c00 = lerpf(rv_at(V, i, j, k), rv_at(V, i + 1, j, k), f[0]);
        float c10 = lerpf(rv_at(V, i, j + 1, k), rv_at(V, i + 1, j + 1, k), f[0]);
        float c01 = lerpf(rv_at(V, i, j, k + 1), rv_at(V, i + 1, j, k + 1), f[0]);
        float c11 = lerpf(rv_at(V, i, j + 1, k + 1), rv_at(V, i + 1, j + 1, k + 1), f[0]);
        float c0 = lerpf(c00, c10, f[1]);
        float c1 = lerpf(c01, c11, f[1]);
        return lerpf(c0, c1, f[2]);
    }
}

/* Reference TF: corrected table, mapping as in SPEC 2. */
typedef struct rtf {
    float *E; /* m*4 corrected */
    int32_t m;
    float lo, scale;
} rtf;

static float corr_alpha(float a, double dt, double lref)
{
    double c = 1.0 - pow(1.0 - (double)a, dt / lref);
    float f = (float)c;
    if (f < FLT_MIN) f = 0.0f;
    return f;
}

static void rtf_init(rtf *T, const float *rgba, int32_t m, float lo, float hi,
                     double dt, double lref)
{
    int32_t i;
    T->E = malloc(sizeof(float) * 4 * (size_t)m);
    assert_non_null(T->E);
    for (i = 0; i < m; i++) {
        T->E[4 * i + 0] = rgba[4 * i + 0];
        T->E[4 * i + 1] = rgba[4 * i + 1];
        T->E[4 * i + 2] = rgba[4 * i + 2];
        T->E[4 * i + 3] = corr_alpha(rgba[4 * i + 3], dt, lref);
    }
    T->m = m;
    T->lo = lo;
    T->scale = (float)((double)(m - 1) / ((double)hi - (double)lo));
}

static void rtf_eval(const rtf *T, float v, float out[4])
{
    float x = (v - T->lo) * T->scale;
    int32_t mi, c;
    float w, w1;
    if (!(x > 0.0f)) x = 0.0f;
    if (x > (float)(T->m - 1)) x = (float)(T->m - 1);
    mi = (int32_t)x;
    if (mi > T->m - 2) mi = T->m - 2;
    w = x - (float)mi;
    w1 = 1.0f - w;
    for (c = 0; c < 4; c++)
        out[c] = w1 * T->E[4 * mi + c] + w * T->E[4 * mi + 4 + c];
}


typedef struct rset {
    float dt, eps, tmax;
    int32_t shade, gradient;
    float ka, kd, ks, sh, k1, k2;
} rset;

static void rset_from(rset *r, const ec_settings *s, float dt)
{
    r->dt = dt;
    r->eps = s->ert_eps;
    r->tmax = s->t_max;
    r->shade = s->shade;
    r->gradient = s->gradient;
    r->ka = s->ka;
    r->kd = s->kd;
    r->ks = s->ks;
    r->sh = s->shininess;
    r->k1 = s->k1;
    r->k2 = s->k2;
}

/* SPEC 4 voxel (D at the corners, clamped indices, then SPEC 1's lerps)
 * and cell (corner differences, then two lerps) gradients. */
static void ref_grad_cellwise(const rvol *V, int32_t mode, const float u[3],
                              float g[3])
{
    int32_t i0[3], a, q;
    float f[3], D[3][8];
    for (a = 0; a < 3; a++) {
        int32_t i = (int32_t)floorf(u[a]);
        if (i > V->n[a] - 2) i = V->n[a] - 2;
        i0[a] = i;
        f[a] = u[a] - (float)i;
    }
    for (q = 0; q < 8; q++) {
        int32_t p[3];
        p[0] = i0[0] + (q & 1);
        p[1] = i0[1] + ((q >> 1) & 1);
        p[2] = i0[2] + (q >> 2);
        for (a = 0; a < 3; a++) {
            int32_t hi[3], lo[3];
            memcpy(hi, p, sizeof hi);
            memcpy(lo, p, sizeof lo);
            if (mode == EC_GRADIENT_VOXEL) {
                hi[a] = p[a] + 1 < V->n[a] ? p[a] + 1 : V->n[a] - 1;
                lo[a] = p[a] - 1 > 0 ? p[a] - 1 : 0;
            } else {
                hi[a] = i0[a] + 1;
                lo[a] = i0[a];
            }
            D[a][q] = rv_at(V, hi[0], hi[1], hi[2]) - rv_at(V, lo[0], lo[1], lo[2]);
        }
    }
    if (mode == EC_GRADIENT_VOXEL) {
        for (a = 0; a < 3; a++) {
            const float *c = D[a];
            float y0 = lerpf(lerpf(c[0], c[1], f[0]), lerpf(c[2], c[3], f[0]), f[1]);
            float y1 = lerpf(lerpf(c[4], c[5], f[0]), lerpf(c[6], c[7], f[0]), f[1]);
            g[a] = lerpf(y0, y1, f[2]) / (2.0f * V->s[a]);
        }
    } else {
        /* D[a] is constant along a; lerp over the other two in order */
        g[0] = lerpf(lerpf(D[0][0], D[0][2], f[1]), lerpf(D[0][4], D[0][6], f[1]), f[2]) / V->s[0];
        g[1] = lerpf(lerpf(D[1][0], D[1][1], f[0]), lerpf(D[1][4], D[1][5], f[0]), f[2]) / V->s[1];
        g[2] = lerpf(lerpf(D[2][0], D[2][1], f[0]), lerpf(D[2][2], D[2][3], f[0]), f[1]) / V->s[2];
    }
}

/* SPEC 4 headlight shading at voxel coordinate u. */
static void ref_shade(const rvol *V, const rset *S, const float u[3],
                      const float d[3], float t, const float rgb[3],
                      float out[3])
{
    float g[3], gl, att;
    int a, c;
    if (!S->shade) {
        memcpy(out, rgb, 3 * sizeof(float));
        return;
    }
    if (S->gradient == EC_GRADIENT_FIELD)
        for (a = 0; a < 3; a++) {
            float up[3], um[3];
            memcpy(up, u, sizeof up);
            memcpy(um, u, sizeof um);
            up[a] = u[a] + 1.0f;
            if (up[a] > (float)(V->n[a] - 1)) up[a] = (float)(V->n[a] - 1);
            um[a] = u[a] - 1.0f;
            if (um[a] < 0.0f) um[a] = 0.0f;
            g[a] = (ref_tri(V, up) - ref_tri(V, um)) / (2.0f * V->s[a]);
        }
    else
        ref_grad_cellwise(V, S->gradient, u, g);
    gl = sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    if (gl == 0.0f) {
        for (c = 0; c < 3; c++) out[c] = rgb[c] * (S->ka + S->kd);
    } else {
        float cc = fabsf(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / gl;
        float sp = S->ks * powf(cc, S->sh);
        for (c = 0; c < 3; c++) out[c] = rgb[c] * (S->ka + S->kd * cc) + sp;
    }
    att = 1.0f / (1.0f + S->k1 * t + S->k2 * t * t);
    for (c = 0; c < 3; c++) out[c] *= att;
}

/* One reference ray (brute force): every in-domain sample from k = 0. */
static void ref_ray(const rvol *V, const rtf *T, const rset *S,
                    const float e[3], const float d[3], float rgba[4],
                    float *Z, float *Sk, long *nsamp)
{
    float ue[3], ud[3];
    double maxd = 0;
    long k, K, ns = 0;
    int a, entered = 0, ci;
    rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0.0f;
    *Z = *Sk = INFINITY;
    for (a = 0; a < 3; a++) {
        ue[a] = (e[a] - V->o[a]) / V->s[a];
        ud[a] = d[a] / V->s[a];
    }
    for (ci = 0; ci < 8; ci++) {
        double dd = 0;
        for (a = 0; a < 3; a++) {
            double cw = V->o[a] + ((ci >> a) & 1 ? (double)(V->n[a] - 1) * V->s[a] : 0.0);
            dd += (cw - e[a]) * (cw - e[a]);
        }
        if (sqrt(dd) > maxd) maxd = sqrt(dd);
    }
    K = (long)(maxd / S->dt) + 4;
    for (k = 0; k <= K; k++) {
        float t = (float)k * S->dt, u[3], v, c[4], rgb[3];
        int in = 1;
        if (S->tmax > 0.0f && t > S->tmax) break;
        for (a = 0; a < 3; a++) {
            u[a] = ue[a] + t * ud[a];
            if (!(u[a] >= 0.0f && u[a] <= (float)(V->n[a] - 1))) in = 0;
        }
        if (!in) {
            if (entered) break;
            continue;
        }
        if (!entered) {
            entered = 1;
            *Sk = t;
        }
        v = ref_tri(V, u);
        ns++;
        rtf_eval(T, v, c);
        if (c[3] > 0.0f) {
            float w;
            if (*Z == INFINITY) *Z = t;
            ref_shade(V, S, u, d, t, c, rgb);
            w = (1.0f - rgba[3]) * c[3];
            rgba[0] += w * rgb[0];
            rgba[1] += w * rgb[1];
            rgba[2] += w * rgb[2];
            rgba[3] += w;
            if (rgba[3] >= 1.0f - S->eps) break;
        }
    }
    if (nsamp) *nsamp = ns;
}

/* A scene: volume + pyramid + tf + renderer. */
typedef struct scene {
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
    ec_render *r;
    int32_t w, h;
} scene;

static void scene_open(ec_ctx *ctx, scene *s, ec_volume *vol, ec_tf *tf,
                       int32_t w, int32_t h)
{
    ec_render_desc rd;
    memset(s, 0, sizeof *s);
    s->vol = vol;
    s->tf = tf;
    s->w = w;
    s->h = h;
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &s->pyr), EC_OK);
    ec_render_desc_init(&rd);
    rd.width = w;
    rd.height = h;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
    rd.n_threads = 1;
    assert_int_equal(ec_render_create(ctx, s->pyr, &rd, &s->r), EC_OK);
    assert_int_equal(ec_render_set_tf(s->r, tf), EC_OK);
}

static void scene_close(scene *s)
{
    ec_render_destroy(s->r);
    ec_pyramid_destroy(s->pyr);
    ec_tf_destroy(s->tf);
    ec_volume_destroy(s->vol);
}

static void scene_run(scene *s, const ec_camera *cam, const ec_settings *st,
                      ec_frame_stats *fs)
{
    ec_status rc;
    if (fs) {
        memset(fs, 0, sizeof *fs);
        fs->struct_size = sizeof *fs;
    }
    rc = ec_render_run(s->r, cam, st, NULL, NULL, fs);
    if (rc != EC_OK)
        fail_msg("ec_render_run: %d (%s): %s", (int)rc, ec_status_str(rc),
                 ec_render_last_error(s->r));
}

static void set_cam(ec_camera *c, float ex, float ey, float ez, float fx,
                    float fy, float fz, float ux, float uy, float uz, float fov)
{
    c->eye[0] = ex; c->eye[1] = ey; c->eye[2] = ez;
    c->forward[0] = fx; c->forward[1] = fy; c->forward[2] = fz;
    c->up[0] = ux; c->up[1] = uy; c->up[2] = uz;
    c->fov_deg = fov;
}

static int near_rel(float a, float b, float tol)
{
    float m = fabsf(a) > fabsf(b) ? fabsf(a) : fabsf(b);
    return fabsf(a - b) <= tol * (m > 1.0f ? m : 1.0f);
}


/* -------------------------------------------------------- trilinear */

/* Values of a 3x4x5 test volume: distinct, exactly representable in each
 * type, even (so that halves are exact). */
static float tri_value(int32_t type, int32_t i, int32_t j, int32_t k)
{
    int32_t h = (i * 7 + j * 13 + k * 29 + i * j * 3 + j * k * 5 + i * k * 11) % 61;
    switch (type) {
    case EC_U8: return (float)(4 * h);                 /* 0..240 */
    case EC_U16: return (float)(1000 * h + 2 * i);     /* up to 60004 */
    case EC_I16: return (float)(1000 * h - 30000 + 2 * k);
    default: return (float)(h - 30) * 0.25f + (float)i * 1024.0f - 2048.0f;
    }
}

static void test_trilinear_types(void **state)
{
    static const int32_t types[4] = {EC_U8, EC_U16, EC_I16, EC_F32};
    const int32_t n[3] = {3, 4, 5};
    const float sp[3] = {1.0f, 2.0f, 0.5f};
    int ti;
    for (ti = 0; ti < 4; ti++) {
        int32_t type = types[ti], i, j, k, a;
        float vals[60];
        rvol V;
        ec_volume *vol;
        uint64_t seed = 12345;
        for (k = 0; k < 5; k++)
            for (j = 0; j < 4; j++)
                for (i = 0; i < 3; i++)
                    vals[i + 3 * (j + 4 * k)] = tri_value(type, i, j, k);
        vol = mkvol(*state, type, n[0], n[1], n[2], sp, NULL, vals);
        V.n[0] = 3; V.n[1] = 4; V.n[2] = 5;
        V.v = vals;
        /* every voxel (grid point) returns its value exactly, including
         * u = n-1 on any axis (i0 = n-2, f = 1) */
        for (k = 0; k < 5; k++)
            for (j = 0; j < 4; j++)
                for (i = 0; i < 3; i++) {
                    float u[3];
                    u[0] = (float)i; u[1] = (float)j; u[2] = (float)k;
                    if (ec__trilinear(vol, u) != vals[i + 3 * (j + 4 * k)])
                        fail_msg("type %d: voxel (%d,%d,%d): got %.9g want %.9g",
                                 (int)type, (int)i, (int)j, (int)k,
                                 (double)ec__trilinear(vol, u),
                                 (double)vals[i + 3 * (j + 4 * k)]);
                }
        /* edge midpoints, face centres, cell centres of every cell, and
         * the half-way points on the upper faces: exact averages */
        for (k = 0; k < 4; k++)
            for (j = 0; j < 3; j++)
                for (i = 0; i < 2; i++) {
                    int m;
                    for (m = 1; m < 8; m++) {
                        /* m's bits choose which axes sit at +0.5 */
                        double want = 0;
                        int cnt = 0, c;
                        float u[3], got;
                        u[0] = (float)i + ((m & 1) ? 0.5f : 0.0f);
                        u[1] = (float)j + ((m & 2) ? 0.5f : 0.0f);
                        u[2] = (float)k + ((m & 4) ? 0.5f : 0.0f);
                        for (c = 0; c < 8; c++) {
                            int32_t di = c & 1, dj = (c >> 1) & 1, dk = (c >> 2) & 1;
                            if ((di && !(m & 1)) || (dj && !(m & 2)) ||
                                (dk && !(m & 4)))
                                continue;
                            want += vals[(i + di) + 3 * ((j + dj) + 4 * (k + dk))];
                            cnt++;
                        }
                        want /= cnt;
                        got = ec__trilinear(vol, u);
                        if ((double)got != want)
                            fail_msg("type %d: at (%g,%g,%g): got %.9g want %.9g",
                                     (int)type, (double)u[0], (double)u[1],
                                     (double)u[2], (double)got, want);
                    }
                }
        /* u = n-1 on one axis, fractional on the others: the upper slab's
         * bilinear value */
        for (a = 0; a < 3; a++) {
            float u[3] = {0.5f, 1.5f, 2.5f};
            double want = 0;
            int c;
            u[a] = (float)(n[a] - 1);
            for (c = 0; c < 8; c++) {
                int32_t ii = (int32_t)floorf(u[0]) + (c & 1);
                int32_t jj = (int32_t)floorf(u[1]) + ((c >> 1) & 1);
                int32_t kk = (int32_t)floorf(u[2]) + ((c >> 2) & 1);
                int32_t idx[3];
                idx[0] = ii; idx[1] = jj; idx[2] = kk;
                if ((c >> a) & 1) continue;
                idx[a] = n[a] - 1;
                want += vals[idx[0] + 3 * (idx[1] + 4 * idx[2])];
            }
            want /= 4.0;
            assert_true((double)ec__trilinear(vol, u) == want);
        }
        /* random points: bitwise the SPEC formula in float */
        for (i = 0; i < 2000; i++) {
            float u[3], got, want;
            for (a = 0; a < 3; a++) {
                seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                u[a] = (float)((double)(seed >> 11) / 9007199254740992.0) *
                       (float)(n[a] - 1);
                if ((seed >> 7) % 13 == 0) u[a] = (float)(n[a] - 1);
                if ((seed >> 9) % 17 == 0) u[a] = 0.0f;
            }
            got = ec__trilinear(vol, u);
            want = ref_tri(&V, u);
            if (memcmp(&got, &want, sizeof got) != 0)
                fail_msg("type %d: at (%.9g,%.9g,%.9g): got %.9g want %.9g",
                         (int)type, (double)u[0], (double)u[1], (double)u[2],
                         (double)got, (double)want);
        }
        ec_volume_destroy(vol);
    }
}

/* Borrowed data with padded rows and slices reads the same voxels. */
static void test_trilinear_strided(void **state)
{
    const int32_t nx = 3, ny = 4, nz = 5;
    const size_t row = 16, slice = 4 * 16 + 8;
    uint16_t *buf = calloc(slice * nz / 2 + 8, 2);
    float vals[60];
    int32_t i, j, k;
    ec_volume_desc d;
    ec_volume *vol = NULL, *packed;
    const float sp[3] = {1, 1, 1};
    assert_non_null(buf);
    for (k = 0; k < nz; k++)
        for (j = 0; j < ny; j++)
            for (i = 0; i < nx; i++) {
                float v = tri_value(EC_U16, i, j, k);
                vals[i + nx * (j + ny * k)] = v;
                buf[(k * slice + j * row) / 2 + i] = (uint16_t)v;
            }
    ec_volume_desc_init(&d);
    d.nx = nx; d.ny = ny; d.nz = nz;
    d.type = EC_U16;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    d.data = buf;
    d.row_stride = row;
    d.slice_stride = slice;
    d.flags = EC_VOLUME_BORROW;
    assert_int_equal(ec_volume_create(*state, &d, &vol), EC_OK);
    packed = mkvol(*state, EC_U16, nx, ny, nz, sp, NULL, vals);
    for (i = 0; i < 500; i++) {
        float u[3];
        u[0] = (float)(i % 7) * (2.0f / 6.0f);
        u[1] = (float)((i / 7) % 9) * (3.0f / 8.0f);
        u[2] = (float)((i / 63) % 9) * 0.5f;
        assert_true(ec__trilinear(vol, u) == ec__trilinear(packed, u));
    }
    /* copied (not borrowed) strided data too */
    ec_volume_destroy(vol);
    d.flags = 0;
    assert_int_equal(ec_volume_create(*state, &d, &vol), EC_OK);
    memset(buf, 0xff, slice * nz); /* the copy must not depend on buf */
    for (i = 0; i < 500; i++) {
        float u[3];
        u[0] = (float)(i % 5) * 0.5f;
        u[1] = (float)((i / 5) % 7) * 0.5f;
        u[2] = (float)((i / 35) % 9) * 0.5f;
        assert_true(ec__trilinear(vol, u) == ec__trilinear(packed, u));
    }
    ec_volume_destroy(vol);
    ec_volume_destroy(packed);
    free(buf);
}

/* --------------------------------------------------------------- tf */

static void test_tf_lookup_inline(void **state)
{
    /* m = 5 over [-8, 8]: entries at -8, -4, 0, 4, 8; scale 0.25 exactly */
    static const float E[20] = {
        0.0f, 0.1f, 0.2f, 0.0f,
        1.0f, 0.5f, 0.25f, 0.5f,
        0.5f, 0.5f, 0.5f, 0.75f,
        0.25f, 1.0f, 0.0f, 1.0f,
        2.0f, 0.0f, 1.0f, 0.125f};
    ec__tfmap t;
    float out[4];
    int c;
    (void)state;
    t.table = E;
    t.m = 5;
    t.lo = -8.0f;
    t.scale = (float)(4.0 / 16.0);
    t.xmax = 4.0f;
    assert_true(t.scale == 0.25f);
    /* exactly on entries, including lo and hi */
    for (c = 0; c < 5; c++) {
        int ch;
        ec__tf_eval(&t, -8.0f + 4.0f * (float)c, out);
        for (ch = 0; ch < 4; ch++) assert_true(out[ch] == E[4 * c + ch]);
    }
    /* below lo and above hi clamp to the end entries */
    ec__tf_eval(&t, -1000.0f, out);
    for (c = 0; c < 4; c++) assert_true(out[c] == E[c]);
    ec__tf_eval(&t, -8.5f, out);
    for (c = 0; c < 4; c++) assert_true(out[c] == E[c]);
    ec__tf_eval(&t, 8.001f, out);
    for (c = 0; c < 4; c++) assert_true(out[c] == E[16 + c]);
    ec__tf_eval(&t, 1e30f, out);
    for (c = 0; c < 4; c++) assert_true(out[c] == E[16 + c]);
    /* between entries: -6 is half way from entry 0 to 1; 5 a quarter
     * from 3 to 4; 7.5 is 7/8 from 3 to 4 */
    ec__tf_eval(&t, -6.0f, out);
    for (c = 0; c < 4; c++) assert_float_equal(out[c], 0.5f * E[c] + 0.5f * E[4 + c], 1e-7);
    ec__tf_eval(&t, 5.0f, out);
    for (c = 0; c < 4; c++)
        assert_float_equal(out[c], 0.75f * E[12 + c] + 0.25f * E[16 + c], 1e-7);
    ec__tf_eval(&t, 7.5f, out);
    for (c = 0; c < 4; c++)
        assert_float_equal(out[c], 0.125f * E[12 + c] + 0.875f * E[16 + c], 1e-7);
}

static void test_tf_correct(void **state)
{
    float in[5 * 4], out[5 * 4];
    static const float a[5] = {0.5f, 0.0f, 1.0f, 0.25f, 1e-3f};
    int i;
    (void)state;
    for (i = 0; i < 5; i++) {
        in[4 * i + 0] = 0.1f * (float)i;
        in[4 * i + 1] = 1.0f;
        in[4 * i + 2] = 3.0f;
        in[4 * i + 3] = a[i];
    }
    ec__tf_correct(in, 5, 0.5, 1.0, out);
    assert_true(out[3] == (float)(1.0 - sqrt(0.5)));
    assert_float_equal(out[3], 0.29289321881f, 1e-7);
    assert_true(out[7] == 0.0f);
    assert_true(out[11] == 1.0f);
    assert_float_equal(out[15], (float)(1.0 - pow(0.75, 0.5)), 1e-7);
    assert_float_equal(out[19], (float)(1.0 - pow(0.999, 0.5)), 1e-9);
    for (i = 0; i < 5; i++) {
        /* colour is not corrected */
        assert_true(out[4 * i + 0] == in[4 * i + 0]);
        assert_true(out[4 * i + 1] == in[4 * i + 1]);
        assert_true(out[4 * i + 2] == in[4 * i + 2]);
    }
    /* dt/l_ref = 2: 1 - (1-a)^2 */
    ec__tf_correct(in, 5, 3.0, 1.5, out);
    assert_float_equal(out[3], 0.75f, 1e-7);
    assert_float_equal(out[15], 1.0f - 0.5625f, 1e-7);
    assert_true(out[7] == 0.0f && out[11] == 1.0f);
    /* dt = l_ref: unchanged */
    ec__tf_correct(in, 5, 0.7, 0.7, out);
    for (i = 0; i < 5; i++) assert_true(out[4 * i + 3] == in[4 * i + 3]);
}

/* A one-sample render: f32 2x2x2 constant volume v, eye on the z = 0 face,
 * step 10 so that only t = 0 lies in the domain, shading off, eps 0. */
static void one_sample(ec_ctx *ctx, ec_tf *tf, float v, float rgba[4],
                       float *Z, float *S)
{
    float vals[8];
    const float sp[3] = {1, 1, 1};
    scene s;
    ec_camera cam;
    ec_settings st;
    int i;
    for (i = 0; i < 8; i++) vals[i] = v;
    scene_open(ctx, &s, mkvol(ctx, EC_F32, 2, 2, 2, sp, NULL, vals), tf, 1, 1);
    set_cam(&cam, 0.5f, 0.5f, 0.0f, 0, 0, 1, 0, 1, 0, 40);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    st.step = 10.0f;
    st.shade = 0;
    st.ert_eps = 0.0f;
    scene_run(&s, &cam, &st, NULL);
    memcpy(rgba, ec_render_output(s.r, EC_OUT_RGBA), 4 * sizeof(float));
    *Z = ec_render_output(s.r, EC_OUT_DEPTH)[0];
    *S = ec_render_output(s.r, EC_OUT_SKIP)[0];
    s.tf = NULL; /* caller owns tf */
    scene_close(&s);
}

static void test_tf_lookup_render(void **state)
{
    static const float E[20] = {
        0.0f, 0.1f, 0.2f, 0.0f,
        1.0f, 0.5f, 0.25f, 0.5f,
        0.5f, 0.5f, 0.5f, 0.75f,
        0.25f, 1.0f, 0.0f, 1.0f,
        2.0f, 0.0f, 1.0f, 0.125f};
    static const float vs[] = {-8.0f, 8.0f, -100.0f, 250.0f, -4.0f, 0.0f,
                               4.0f, -6.0f, -5.0f, 1.0f, 5.5f, 7.75f, -7.9f};
    ec_tf *tf = NULL;
    rtf T;
    size_t i;
    /* l_ref = step: the corrected table equals the given one */
    assert_int_equal(ec_tf_create(*state, E, 5, -8.0f, 8.0f, 10.0f, &tf), EC_OK);
    rtf_init(&T, E, 5, -8.0f, 8.0f, 10.0, 10.0);
    for (i = 0; i < 20; i++) assert_true(T.E[i] == E[i]);
    for (i = 0; i < sizeof vs / sizeof vs[0]; i++) {
        float got[4], want[4], Z, S;
        rtf_eval(&T, vs[i], want);
        one_sample(*state, tf, vs[i], got, &Z, &S);
        /* single sample: A = alpha, C = alpha * rgb */
        if (!(got[3] == want[3] && near_rel(got[0], want[3] * want[0], 1e-6f) &&
              near_rel(got[1], want[3] * want[1], 1e-6f) &&
              near_rel(got[2], want[3] * want[2], 1e-6f)))
            fail_msg("v=%g: got (%.9g %.9g %.9g %.9g) want alpha %.9g rgb (%.9g %.9g %.9g)",
                     (double)vs[i], (double)got[0], (double)got[1],
                     (double)got[2], (double)got[3], (double)want[3],
                     (double)want[0], (double)want[1], (double)want[2]);
        assert_true(S == 0.0f);
        if (want[3] > 0.0f)
            assert_true(Z == 0.0f);
        else
            assert_true(isinf(Z) && Z > 0);
    }
    ec_tf_destroy(tf);
    free(T.E);
}

/* Opacity correction through a render, with default and explicit l_ref. */
static void test_tf_lref_render(void **state)
{
    /* spacing (2, 0.5, 3): default l_ref = 0.5, default dt = 0.25 */
    const float sp[3] = {2.0f, 0.5f, 3.0f};
    float vals[8], rgba[16];
    int i, pass;
    for (i = 0; i < 8; i++) vals[i] = 1.0f;
    for (i = 0; i < 4; i++) {
        rgba[4 * i + 0] = 1.0f;
        rgba[4 * i + 1] = 1.0f;
        rgba[4 * i + 2] = 1.0f;
        rgba[4 * i + 3] = 0.5f;
    }
    for (pass = 0; pass < 2; pass++) {
        ec_tf *tf = NULL;
        scene s;
        ec_camera cam;
        ec_settings st;
        float want, A, lref = pass == 0 ? 0.0f : 1.0f;
        long k;
        float acc = 0.0f, a;
        assert_int_equal(ec_tf_create(*state, rgba, 4, 0.0f, 3.0f, lref, &tf), EC_OK);
        scene_open(*state, &s, mkvol(*state, EC_U8, 2, 2, 2, sp, NULL, vals), tf, 1, 1);
        /* eye on the x = 0 face, looking +x through 2 mm: u_x = 0.125k,
         * k = 0..8 in the domain: 9 samples */
        set_cam(&cam, 0.0f, 0.25f, 1.5f, 1, 0, 0, 0, 0, 1, 30);
        ec_settings_init(&st);
        st.method = EC_BRUTE;
        st.shade = 0;
        st.ert_eps = 0.0f;
        scene_run(&s, &cam, &st, NULL);
        A = ec_render_output(s.r, EC_OUT_RGBA)[3];
        a = corr_alpha(0.5f, 0.25, pass == 0 ? 0.5 : 1.0);
        for (k = 0; k < 9; k++) acc += (1.0f - acc) * a;
        want = acc;
        if (!near_rel(A, want, 1e-6f))
            fail_msg("l_ref %g: A %.9g want %.9g (closed form %.9g)", (double)lref,
                     (double)A, (double)want,
                     1.0 - pow(1.0 - a, 9.0));
        assert_float_equal(A, (float)(1.0 - pow(1.0 - (double)a, 9.0)), 1e-5);
        scene_close(&s);
    }
}

static double node_fn(const float *nodes, int32_t n, double s, int ch)
{
    int32_t i;
    if (s <= nodes[0]) return nodes[1 + ch];
    if (s >= nodes[5 * (n - 1)]) return nodes[5 * (n - 1) + 1 + ch];
    for (i = 0; i + 1 < n; i++) {
        double a = nodes[5 * i], b = nodes[5 * (i + 1)];
        if (s >= a && s <= b) {
            double w = (s - a) / (b - a);
            return (1 - w) * nodes[5 * i + 1 + ch] + w * nodes[5 * (i + 1) + 1 + ch];
        }
    }
    return NAN;
}

static void test_tf_nodes(void **state)
{
    static const float nodes[] = {
        -100.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        -20.0f, 0.2f, 0.4f, 0.6f, 0.0f,
        37.5f, 1.0f, 0.5f, 0.0f, 0.8f,
        300.0f, 0.3f, 0.9f, 1.0f, 1.0f};
    const int32_t ms[3] = {9, 2, 257};
    int mi;
    for (mi = 0; mi < 3; mi++) {
        ec_tf *tf = NULL;
        int32_t m = ms[mi], i;
        int ch;
        assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 4, m, 0.0f, &tf), EC_OK);
        assert_int_equal(tf->m, m);
        assert_true(tf->lo == -100.0f);
        assert_true(tf->hi == 300.0f);
        for (i = 0; i < m; i++) {
            double s = -100.0 + (double)i * 400.0 / (double)(m - 1);
            for (ch = 0; ch < 4; ch++) {
                double want = node_fn(nodes, 4, s, ch);
                double got = tf->rgba[4 * i + ch];
                if (fabs(got - want) > 2e-6)
                    fail_msg("m=%d entry %d (scalar %g) ch %d: got %.9g want %.9g",
                             (int)m, (int)i, s, ch, got, want);
            }
        }
        /* end entries are the end nodes exactly */
        for (ch = 0; ch < 4; ch++) {
            assert_true(tf->rgba[ch] == nodes[1 + ch]);
            assert_true(tf->rgba[4 * (m - 1) + ch] == nodes[16 + ch]);
        }
        ec_tf_destroy(tf);
    }
    {
        /* m <= 0: 4096 entries */
        ec_tf *tf = NULL;
        assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 4, 0, 0.0f, &tf), EC_OK);
        assert_int_equal(tf->m, 4096);
        ec_tf_destroy(tf);
    }
    {
        /* through a render: a single sample at v = 37.5 with m = 9 lies
         * between entries 2 (scalar 0) and 3 (scalar 50) */
        ec_tf *tf = NULL;
        float got[4], want[4], Z, S, tab[36];
        rtf T;
        int32_t i;
        assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 4, 9, 10.0f, &tf), EC_OK);
        for (i = 0; i < 9; i++) {
            int ch;
            double s = -100.0 + (double)i * 50.0;
            for (ch = 0; ch < 4; ch++) tab[4 * i + ch] = (float)node_fn(nodes, 4, s, ch);
        }
        rtf_init(&T, tab, 9, -100.0f, 300.0f, 10.0, 10.0);
        rtf_eval(&T, 37.5f, want);
        one_sample(*state, tf, 37.5f, got, &Z, &S);
        assert_float_equal(got[3], want[3], 2e-6);
        assert_float_equal(got[0], want[3] * want[0], 2e-6);
        assert_float_equal(got[2], want[3] * want[2], 2e-6);
        ec_tf_destroy(tf);
        free(T.E);
    }
}

/* ----------------------------------------------------------- camera */

static void test_camera_rays(void **state)
{
    ec_camera cam;
    ec__camera c;
    const char *why = NULL;
    float d[3], s35 = sqrtf(3.5f);
    (void)state;
    set_cam(&cam, 1, 2, 3, 0, 0, 1, 0, 1, 0, 90);
    assert_int_equal(ec__camera_setup(&c, &cam, 4, 2, &why), EC_OK);
    /* r = normalize(f x u) = (0,0,1) x (0,1,0) = (-1, 0, 0); u' = r x f */
    assert_float_equal(c.r[0], -1.0f, 1e-7);
    assert_float_equal(c.r[1], 0.0f, 1e-7);
    assert_float_equal(c.r[2], 0.0f, 1e-7);
    assert_float_equal(c.u[0], 0.0f, 1e-7);
    assert_float_equal(c.u[1], 1.0f, 1e-7);
    assert_float_equal(c.u[2], 0.0f, 1e-7);
    assert_float_equal(c.t, 1.0f, 1e-6);
    assert_float_equal(c.a, 2.0f, 1e-7);
    /* pixel (0,0): px = (2*0.5/4 - 1)*1*2 = -1.5, py = (1 - 0.5)*1 = 0.5
     * d = normalize((0,0,1) + -1.5*(-1,0,0) + 0.5*(0,1,0)) */
    ec__camera_dir(&c, 0, 0, d);
    assert_float_equal(d[0], 1.5f / s35, 2e-7);
    assert_float_equal(d[1], 0.5f / s35, 2e-7);
    assert_float_equal(d[2], 1.0f / s35, 2e-7);
    /* pixel (W-1, H-1) = (3, 1): px = 1.5, py = -0.5 */
    ec__camera_dir(&c, 3, 1, d);
    assert_float_equal(d[0], -1.5f / s35, 2e-7);
    assert_float_equal(d[1], -0.5f / s35, 2e-7);
    assert_float_equal(d[2], 1.0f / s35, 2e-7);
    /* pixel (1, 0): px = (2*1.5/4 - 1)*2 = -0.5, py = 0.5 */
    ec__camera_dir(&c, 1, 0, d);
    assert_float_equal(d[0], 0.5f / sqrtf(1.5f), 2e-7);
    assert_float_equal(d[1], 0.5f / sqrtf(1.5f), 2e-7);
    assert_float_equal(d[2], 1.0f / sqrtf(1.5f), 2e-7);
    /* eye is copied */
    assert_true(c.e[0] == 1.0f && c.e[1] == 2.0f && c.e[2] == 3.0f);

    /* odd W, H: the centre ray is the forward direction */
    set_cam(&cam, 0, 0, 0, 0, 0, 1, 0, 1, 0, 70);
    assert_int_equal(ec__camera_setup(&c, &cam, 5, 3, &why), EC_OK);
    ec__camera_dir(&c, 2, 1, d);
    assert_true(d[0] == 0.0f && d[1] == 0.0f && d[2] == 1.0f);
    {
        /* a general forward (not unit, not axis aligned), up not
         * orthogonal: compare with the SPEC formulas in float */
        rcam rc;
        int32_t x, y;
        double fl = sqrt(1.0 + 4.0 + 9.0);
        set_cam(&cam, 5, -1, 2, 1, -2, 3, 0.3f, 0.1f, 1, 57);
        assert_int_equal(ec__camera_setup(&c, &cam, 7, 5, &why), EC_OK);
        rcam_init(&rc, &cam, 7, 5);
        ec__camera_dir(&c, 3, 2, d);
        assert_float_equal(d[0], 1.0 / fl, 2e-7);
        assert_float_equal(d[1], -2.0 / fl, 2e-7);
        assert_float_equal(d[2], 3.0 / fl, 2e-7);
        /* basis orthonormal and right handed as specified */
        assert_float_equal(c.r[0] * c.f[0] + c.r[1] * c.f[1] + c.r[2] * c.f[2], 0.0f, 1e-6);
        assert_float_equal(c.u[0] * c.f[0] + c.u[1] * c.f[1] + c.u[2] * c.f[2], 0.0f, 1e-6);
        assert_float_equal(c.u[0] * c.r[0] + c.u[1] * c.r[1] + c.u[2] * c.r[2], 0.0f, 1e-6);
        for (y = 0; y < 5; y++)
            for (x = 0; x < 7; x++) {
                float w[3];
                int a;
                ec__camera_dir(&c, x, y, d);
                rcam_dir(&rc, x, y, w);
                for (a = 0; a < 3; a++)
                    if (fabsf(d[a] - w[a]) > 4e-7f)
                        fail_msg("pixel (%d,%d) axis %d: got %.9g want %.9g",
                                 (int)x, (int)y, a, (double)d[a], (double)w[a]);
            }
    }
}

/* Handedness and row order through full renders: with f = +z and u = +y,
 * the left column looks toward world +x and the top row toward +y. */
static void test_camera_orientation_render(void **state)
{
    float vals[9 * 9 * 9];
    const float sp[3] = {1, 1, 1};
    int pass;
    for (pass = 0; pass < 2; pass++) {
        static const float tab[8] = {0, 0, 0, 0, 1, 1, 1, 1};
        ec_tf *tf = NULL;
        scene s;
        ec_camera cam;
        ec_settings st;
        const float *rgba;
        int32_t i, j, k;
        for (k = 0; k < 9; k++)
            for (j = 0; j < 9; j++)
                for (i = 0; i < 9; i++)
                    vals[i + 9 * (j + 9 * k)] = (pass == 0 ? i >= 5 : j >= 5) ? 100.0f : 0.0f;
        assert_int_equal(ec_tf_create(*state, tab, 2, 0.0f, 100.0f, 0.0f, &tf), EC_OK);
        scene_open(*state, &s, mkvol(*state, EC_U8, 9, 9, 9, sp, NULL, vals), tf,
                   pass == 0 ? 2 : 1, pass == 0 ? 1 : 2);
        set_cam(&cam, 4, 4, -10, 0, 0, 1, 0, 1, 0, 30);
        ec_settings_init(&st);
        st.method = EC_BRUTE;
        scene_run(&s, &cam, &st, NULL);
        rgba = ec_render_output(s.r, EC_OUT_RGBA);
        /* first pixel (left / top) sees the slab, the second does not */
        assert_true(rgba[3] > 0.5f);
        assert_true(rgba[7] == 0.0f);
        scene_close(&s);
    }
}

/* ------------------------------------------------------ compositing */

static void test_composite_sequence(void **state)
{
    float acc[4] = {0, 0, 0, 0};
    static const float red[3] = {1, 0, 0}, green[3] = {0, 1, 0}, blue[3] = {0, 0, 1};
    static const float grey[3] = {0.5f, 0.5f, 0.5f};
    (void)state;
    ec__composite(acc, 0.5f, red);
    assert_true(acc[0] == 0.5f && acc[1] == 0.0f && acc[2] == 0.0f && acc[3] == 0.5f);
    ec__composite(acc, 0.5f, green);
    assert_true(acc[0] == 0.5f && acc[1] == 0.25f && acc[2] == 0.0f && acc[3] == 0.75f);
    ec__composite(acc, 0.0f, grey); /* alpha 0 changes nothing */
    assert_true(acc[0] == 0.5f && acc[1] == 0.25f && acc[2] == 0.0f && acc[3] == 0.75f);
    ec__composite(acc, 1.0f, blue);
    assert_true(acc[0] == 0.5f && acc[1] == 0.25f && acc[2] == 0.25f && acc[3] == 1.0f);
    ec__composite(acc, 0.5f, grey); /* A = 1: nothing more is added */
    assert_true(acc[0] == 0.5f && acc[1] == 0.25f && acc[2] == 0.25f && acc[3] == 1.0f);
    {
        float b[4] = {0, 0, 0, 0};
        static const float c1[3] = {0.8f, 0.4f, 0.2f};
        ec__composite(b, 0.25f, c1);
        ec__composite(b, 0.5f, c1);
        /* A = 0.25 + 0.75*0.5 = 0.625; C = A * c1 */
        assert_float_equal(b[3], 0.625f, 1e-7);
        assert_float_equal(b[0], 0.625f * 0.8f, 1e-7);
        assert_float_equal(b[1], 0.625f * 0.4f, 1e-7);
        assert_float_equal(b[2], 0.625f * 0.2f, 1e-7);
    }
}

/* Three slabs with different colours and opacities along z: the pixel is
 * the front-to-back composite of the per-sample values. */
static void test_composite_render(void **state)
{
    enum { NZ = 13 };
    float vals[2 * 2 * NZ];
    const float sp[3] = {1, 1, 1};
    /* table over [0, 3], entries 0..3 */
    static const float tab[16] = {
        0, 0, 0, 0,
        1, 0, 0, 0.5f,
        0, 1, 0, 0.25f,
        0, 0, 1, 1.0f};
    ec_tf *tf = NULL;
    scene s;
    ec_camera cam;
    ec_settings st;
    const float *rgba;
    float acc[4] = {0, 0, 0, 0};
    int32_t k;
    for (k = 0; k < NZ; k++) {
        /* slabs at k = 3 (value 1), k = 6 (2), k = 9 (3), else 0 */
        float v = k == 3 ? 1.0f : k == 6 ? 2.0f : k == 9 ? 3.0f : 0.0f;
        vals[4 * k + 0] = vals[4 * k + 1] = vals[4 * k + 2] = vals[4 * k + 3] = v;
    }
    /* l_ref = dt = 1: no correction */
    assert_int_equal(ec_tf_create(*state, tab, 4, 0.0f, 3.0f, 1.0f, &tf), EC_OK);
    scene_open(*state, &s, mkvol(*state, EC_U8, 2, 2, NZ, sp, NULL, vals), tf, 1, 1);
    set_cam(&cam, 0.5f, 0.5f, 0.0f, 0, 0, 1, 0, 1, 0, 10);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    st.step = 1.0f;
    st.shade = 0;
    st.ert_eps = 0.0f;
    scene_run(&s, &cam, &st, NULL);
    rgba = ec_render_output(s.r, EC_OUT_RGBA);
    /* samples at integer z hit the voxels exactly: (0.5 red), (0.25 green),
     * (1 blue) */
    {
        static const float r1[3] = {1, 0, 0}, g1[3] = {0, 1, 0}, b1[3] = {0, 0, 1};
        ec__composite(acc, 0.5f, r1);
        ec__composite(acc, 0.25f, g1);
        ec__composite(acc, 1.0f, b1);
    }
    /* by hand: A = 0.5, 0.625, 1; C = (0.5, 0.125, 0.375) */
    assert_true(acc[0] == 0.5f && acc[1] == 0.125f && acc[2] == 0.375f && acc[3] == 1.0f);
    assert_true(rgba[0] == 0.5f && rgba[1] == 0.125f && rgba[2] == 0.375f && rgba[3] == 1.0f);
    assert_true(ec_render_output(s.r, EC_OUT_DEPTH)[0] == 3.0f);
    scene_close(&s);
}

/* ---------------------------------------------------- early termination */

static void test_ert(void **state)
{
    enum { NZ = 64 };
    float vals[3 * 3 * NZ], tab[256 * 4];
    const float sp[3] = {1, 1, 1};
    const float epss[3] = {0.0f, 1.0f / 256.0f, 0.1f};
    ec_tf *tf = NULL;
    scene s;
    ec_camera cam;
    ec_settings st;
    float a;
    int i, e;
    for (i = 0; i < 3 * 3 * NZ; i++) vals[i] = 100.0f;
    for (i = 0; i < 256; i++) {
        tab[4 * i + 0] = 1.0f;
        tab[4 * i + 1] = 0.5f;
        tab[4 * i + 2] = 0.25f;
        tab[4 * i + 3] = 0.6f;
    }
    /* u8 over [0, 255] with 256 entries: x = v exactly, w = 0 */
    assert_int_equal(ec_tf_create(*state, tab, 256, 0.0f, 255.0f, 0.0f, &tf), EC_OK);
    scene_open(*state, &s, mkvol(*state, EC_U8, 3, 3, NZ, sp, NULL, vals), tf, 1, 1);
    /* l_ref = 1, dt = 0.5 (defaults): a = 1 - 0.4^0.5 */
    a = (float)(1.0 - sqrt(0.4));
    assert_float_equal(a, 0.367544468f, 1e-7);
    set_cam(&cam, 1.0f, 1.0f, 0.0f, 0, 0, 1, 0, 1, 0, 30);
    for (e = 0; e < 3; e++) {
        ec_frame_stats fs;
        const float *rgba, *Z;
        float A = 0.0f;
        long k = 0;
        const long n_dom = 2 * (NZ - 1) + 1; /* u_z = 0, 0.5, ..., 63 */
        ec_settings_init(&st);
        st.method = EC_BRUTE;
        st.shade = 0;
        st.ert_eps = epss[e];
        scene_run(&s, &cam, &st, &fs);
        /* follow SPEC 5 in float */
        while (k < n_dom) {
            A += (1.0f - A) * a;
            k++;
            if (A >= 1.0f - epss[e]) break;
        }
        rgba = ec_render_output(s.r, EC_OUT_RGBA);
        Z = ec_render_output(s.r, EC_OUT_DEPTH);
        if (fs.samples != (uint64_t)k)
            fail_msg("eps %g: %llu samples, want %ld", (double)epss[e],
                     (unsigned long long)fs.samples, k);
        assert_true(rgba[3] == A);
        if (e > 0) {
            assert_true(k < n_dom);
            assert_float_equal(rgba[3], (float)(1.0 - pow(1.0 - (double)a, (double)k)), 1e-6);
            assert_true(rgba[3] >= 1.0f - epss[e]);
        } else {
            /* A never reaches exactly 1 here: the ray runs to the exit */
            assert_int_equal(k, n_dom);
        }
        assert_float_equal(rgba[0], rgba[3] * 1.0f, 1e-6);
        assert_float_equal(rgba[1], rgba[3] * 0.5f, 1e-6);
        assert_float_equal(rgba[2], rgba[3] * 0.25f, 1e-6);
        assert_true(Z[0] == 0.0f);
        assert_int_equal(fs.rays, 1);
    }
    /* eps 1/256 explicitly: 13 samples (A_12 = 0.99590 < 0.99609 <= A_13) */
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    st.shade = 0;
    {
        ec_frame_stats fs;
        scene_run(&s, &cam, &st, &fs);
        assert_int_equal(fs.samples, 13);
    }
    /* t_max = 3.2: samples t = 0, 0.5, ..., 3.0 */
    {
        ec_frame_stats fs;
        float A = 0.0f;
        int kk;
        st.ert_eps = 0.0f;
        st.t_max = 3.2f;
        scene_run(&s, &cam, &st, &fs);
        assert_int_equal(fs.samples, 7);
        for (kk = 0; kk < 7; kk++) A += (1.0f - A) * a;
        assert_true(ec_render_output(s.r, EC_OUT_RGBA)[3] == A);
        /* exactly on a sample: t_max = 3.0 = t_6 is not past t_max */
        st.t_max = 3.0f;
        scene_run(&s, &cam, &st, &fs);
        assert_int_equal(fs.samples, 7);
        assert_true(ec_render_output(s.r, EC_OUT_RGBA)[3] == A);
        st.t_max = nextafterf(3.0f, 0.0f);
        scene_run(&s, &cam, &st, &fs);
        assert_int_equal(fs.samples, 6);
        assert_int_equal(fs.skipped, 0);
    }
    scene_close(&s);
}

/* ----------------------------------------------------------- shading */

static void test_shade_direct(void **state)
{
    /* F = 10 i + 20 j, spacing (2, 4, 1): g = (5, 5, 0) inside */
    float vals[10 * 6 * 4];
    const float sp[3] = {2.0f, 4.0f, 1.0f};
    ec_volume *vol;
    ec__shade sh;
    float out[3], d[3];
    static const float rgb[3] = {0.5f, 0.25f, 1.0f};
    int32_t i, j, k;
    for (k = 0; k < 4; k++)
        for (j = 0; j < 6; j++)
            for (i = 0; i < 10; i++) vals[i + 10 * (j + 6 * k)] = (float)(10 * i + 20 * j);
    vol = mkvol(*state, EC_U8, 10, 6, 4, sp, NULL, vals);
    sh.on = 1;
    sh.ka = 0.2f;
    sh.kd = 0.8f;
    sh.ks = 0.2f;
    sh.shininess = 20.0f;
    sh.k1 = 0.0f;
    sh.k2 = 0.0f;
    {
        /* d = (0.6, 0, 0.8): c = |5*0.6| / (5 sqrt 2) */
        float u[3] = {4.5f, 2.25f, 1.5f};
        double c = 3.0 / (5.0 * sqrt(2.0));
        int ch;
        d[0] = 0.6f; d[1] = 0.0f; d[2] = 0.8f;
        ec__shade_sample(vol, &sh, u, d, 3.0f, rgb, out);
        for (ch = 0; ch < 3; ch++)
            assert_float_equal(out[ch], rgb[ch] * (0.2 + 0.8 * c) + 0.2 * pow(c, 20.0), 2e-6);
        /* opposite direction: |g.d| */
        d[0] = -0.6f; d[2] = -0.8f;
        ec__shade_sample(vol, &sh, u, d, 3.0f, rgb, out);
        for (ch = 0; ch < 3; ch++)
            assert_float_equal(out[ch], rgb[ch] * (0.2 + 0.8 * c) + 0.2 * pow(c, 20.0), 2e-6);
        /* along the gradient: c = 1 */
        d[0] = (float)(1.0 / sqrt(2.0)); d[1] = d[0]; d[2] = 0.0f;
        ec__shade_sample(vol, &sh, u, d, 3.0f, rgb, out);
        for (ch = 0; ch < 3; ch++) assert_float_equal(out[ch], rgb[ch] * 1.0f + 0.2f, 2e-6);
        /* attenuation 1/(1 + k1 t + k2 t^2), t = 10 */
        sh.k1 = 0.01f;
        sh.k2 = 0.001f;
        ec__shade_sample(vol, &sh, u, d, 10.0f, rgb, out);
        for (ch = 0; ch < 3; ch++)
            assert_float_equal(out[ch], (rgb[ch] + 0.2) / 1.2, 2e-6);
        sh.k1 = sh.k2 = 0.0f;
        /* other coefficients */
        sh.ka = 0.1f; sh.kd = 0.5f; sh.ks = 0.7f; sh.shininess = 3.0f;
        d[0] = 0.0f; d[1] = 0.6f; d[2] = 0.8f;
        ec__shade_sample(vol, &sh, u, d, 1.0f, rgb, out);
        c = 3.0 / (5.0 * sqrt(2.0));
        for (ch = 0; ch < 3; ch++)
            assert_float_equal(out[ch], rgb[ch] * (0.1 + 0.5 * c) + 0.7 * pow(c, 3.0), 2e-6);
    }
    {
        /* on the x = 0 face the x difference is clamped: g_x = (F(1) -
         * F(0)) / (2 sx) = 2.5, g_y = 5 */
        float u[3] = {0.0f, 2.0f, 1.0f};
        double gx = 2.5, gy = 5.0, gl = sqrt(gx * gx + gy * gy);
        double c = fabs(gx * 0.6 + gy * 0.8) / gl;
        int ch;
        d[0] = 0.6f; d[1] = 0.8f; d[2] = 0.0f;
        ec__shade_sample(vol, &sh, u, d, 1.0f, rgb, out);
        for (ch = 0; ch < 3; ch++)
            assert_float_equal(out[ch], rgb[ch] * (0.1 + 0.5 * c) + 0.7 * pow(c, 3.0), 2e-6);
    }
    {
        /* shading off: rgb unchanged (also with attenuation set) */
        float u[3] = {3.0f, 3.0f, 1.0f};
        sh.on = 0;
        sh.k1 = 1.0f;
        ec__shade_sample(vol, &sh, u, d, 5.0f, rgb, out);
        assert_true(out[0] == rgb[0] && out[1] == rgb[1] && out[2] == rgb[2]);
    }
    ec_volume_destroy(vol);
    {
        /* |g| = 0 (constant volume): rgb * (ka + kd) */
        float cv[27];
        float u[3] = {1.0f, 1.0f, 1.0f};
        for (i = 0; i < 27; i++) cv[i] = 7.0f;
        vol = mkvol(*state, EC_F32, 3, 3, 3, sp, NULL, cv);
        sh.on = 1;
        sh.ka = 0.2f; sh.kd = 0.8f; sh.ks = 0.2f; sh.shininess = 20.0f;
        sh.k1 = sh.k2 = 0.0f;
        d[0] = 1.0f; d[1] = 0.0f; d[2] = 0.0f;
        ec__shade_sample(vol, &sh, u, d, 1.0f, rgb, out);
        assert_float_equal(out[0], rgb[0] * 1.0f, 1e-7);
        assert_float_equal(out[1], rgb[1] * 1.0f, 1e-7);
        assert_float_equal(out[2], rgb[2] * 1.0f, 1e-7);
        sh.ka = 0.3f; sh.kd = 0.4f;
        sh.k1 = 0.5f;
        ec__shade_sample(vol, &sh, u, d, 2.0f, rgb, out);
        assert_float_equal(out[0], rgb[0] * 0.7f / 2.0f, 1e-7);
        assert_float_equal(out[2], rgb[2] * 0.7f / 2.0f, 1e-7);
        ec_volume_destroy(vol);
    }
}

/* Shading through a render: F linear in x, so g is along x everywhere
 * (also where the differences are clamped) and c = |d_x|; each sample has
 * the same shaded colour and C = A * rgb_s. */
static void test_shade_render(void **state)
{
    enum { NX = 12, NY = 5, NZ = 7 };
    float vals[NX * NY * NZ], tab[2 * 4];
    const float sp[3] = {1.5f, 1.0f, 1.0f};
    ec_tf *tf = NULL;
    scene s;
    ec_camera cam;
    ec_settings st;
    const float *rgba;
    double fl = sqrt(1.0 + 0.0 + 4.0), dx = 1.0 / fl, c, want[3];
    static const float rgb[3] = {1.0f, 0.5f, 0.25f};
    int32_t i, j, k, ch, pass;
    for (k = 0; k < NZ; k++)
        for (j = 0; j < NY; j++)
            for (i = 0; i < NX; i++) vals[i + NX * (j + NY * k)] = (float)(10 * i);
    for (i = 0; i < 2; i++) {
        tab[4 * i + 0] = rgb[0];
        tab[4 * i + 1] = rgb[1];
        tab[4 * i + 2] = rgb[2];
        tab[4 * i + 3] = 0.05f;
    }
    assert_int_equal(ec_tf_create(*state, tab, 2, 0.0f, 110.0f, 0.0f, &tf), EC_OK);
    scene_open(*state, &s, mkvol(*state, EC_U8, NX, NY, NZ, sp, NULL, vals), tf, 1, 1);
    for (pass = 0; pass < 2; pass++) {
        ec_settings_init(&st);
        st.method = EC_BRUTE;
        st.shade = 1;
        st.ert_eps = 0.0f;
        if (pass == 1) {
            st.ka = 0.3f; st.kd = 0.6f; st.ks = 0.5f; st.shininess = 2.0f;
        }
        set_cam(&cam, 0.2f, 2.0f, 0.1f, 1, 0, 2, 0, 1, 0, 20);
        scene_run(&s, &cam, &st, NULL);
        rgba = ec_render_output(s.r, EC_OUT_RGBA);
        c = dx;
        for (ch = 0; ch < 3; ch++)
            want[ch] = rgb[ch] * (st.ka + st.kd * c) + st.ks * pow(c, st.shininess);
        assert_true(rgba[3] > 0.1f);
        for (ch = 0; ch < 3; ch++)
            if (fabs(rgba[ch] - rgba[3] * want[ch]) > 2e-5)
                fail_msg("pass %d ch %d: C %.9g, A*rgb_s %.9g", (int)pass, (int)ch,
                         (double)rgba[ch], rgba[3] * want[ch]);
    }
    /* with attenuation: compare with the reference ray */
    {
        rvol V;
        rtf T;
        rset R;
        rcam rc;
        float d[3], w[4], Z, S;
        long ns;
        V.n[0] = NX; V.n[1] = NY; V.n[2] = NZ;
        memcpy(V.s, sp, sizeof V.s);
        V.o[0] = V.o[1] = V.o[2] = 0.0f;
        V.v = vals;
        ec_settings_init(&st);
        st.method = EC_BRUTE;
        st.shade = 1;
        st.ert_eps = 0.0f;
        st.k1 = 0.05f;
        st.k2 = 0.01f;
        scene_run(&s, &cam, &st, NULL);
        rgba = ec_render_output(s.r, EC_OUT_RGBA);
        rtf_init(&T, tab, 2, 0.0f, 110.0f, 0.5, 1.0);
        rset_from(&R, &st, 0.5f);
        rcam_init(&rc, &cam, 1, 1);
        rcam_dir(&rc, 0, 0, d);
        ref_ray(&V, &T, &R, cam.eye, d, w, &Z, &S, &ns);
        for (ch = 0; ch < 4; ch++) assert_float_equal(rgba[ch], w[ch], 2e-5);
        /* attenuation makes a visible difference here */
        want[0] = rgb[0] * (st.ka + st.kd * c) + st.ks * pow(c, st.shininess);
        assert_true(w[0] < 0.9f * rgba[3] * (float)want[0]);
        free(T.E);
    }
    scene_close(&s);
}

/* ------------------------------------------------------ depth and skip */

static void test_depth_slab(void **state)
{
    enum { NZ = 20 };
    float vals[3 * 3 * NZ];
    const float sp[3] = {1, 1, 1};
    static const float tab[8] = {1, 1, 1, 0, 1, 1, 1, 1};
    ec_tf *tf = NULL;
    scene s;
    ec_camera cam;
    ec_settings st;
    int32_t i, m;
    for (i = 0; i < 3 * 3 * NZ; i++) vals[i] = (i / 9) >= 10 ? 200.0f : 0.0f;
    assert_int_equal(ec_tf_create(*state, tab, 2, 0.0f, 200.0f, 0.0f, &tf), EC_OK);
    scene_open(*state, &s, mkvol(*state, EC_U8, 3, 3, NZ, sp, NULL, vals), tf, 1, 1);
    for (m = EC_BRUTE; m <= EC_PROGRESSIVE; m++) {
        const float *Z, *S;
        ec_settings_init(&st);
        st.method = m;
        /* eye inside: u_z = 2.3 + 0.5 k; first u_z > 9 at k = 14 (9.3) */
        set_cam(&cam, 1.0f, 1.0f, 2.3f, 0, 0, 1, 0, 1, 0, 30);
        scene_run(&s, &cam, &st, NULL);
        Z = ec_render_output(s.r, EC_OUT_DEPTH);
        S = ec_render_output(s.r, EC_OUT_SKIP);
        if (Z[0] != 7.0f) fail_msg("method %d: Z %.9g want 7", (int)m, (double)Z[0]);
        assert_true(S[0] <= Z[0]);
        if (m == EC_BRUTE) assert_true(S[0] == 0.0f);
        /* eye outside: first in-domain sample k = 11 (u_z = 0.4), first
         * non-empty k = 29 (u_z = 9.4) */
        set_cam(&cam, 1.0f, 1.0f, -5.1f, 0, 0, 1, 0, 1, 0, 30);
        {
            ec_frame_stats fs;
            scene_run(&s, &cam, &st, &fs);
            /* brute evaluates every in-domain sample; ideal starts at the
             * first non-empty one, skipping k = 11..28 */
            if (m == EC_BRUTE) assert_int_equal(fs.skipped, 0);
            if (m == EC_IDEAL) assert_int_equal(fs.skipped, 18);
            assert_int_equal(fs.rays, 1);
        }
        if (Z[0] != 14.5f) fail_msg("method %d: Z %.9g want 14.5", (int)m, (double)Z[0]);
        assert_true(S[0] <= Z[0]);
        assert_true(S[0] >= 5.5f);
        if (m == EC_BRUTE) assert_true(S[0] == 5.5f);
        /* looking away from the slab: nothing non-empty, Z = +inf; the
         * ray from inside still samples (brute: S = 0) */
        set_cam(&cam, 1.0f, 1.0f, 8.0f, 0, 0, -1, 0, 1, 0, 30);
        scene_run(&s, &cam, &st, NULL);
        assert_true(isinf(Z[0]) && Z[0] > 0);
        assert_true(ec_render_output(s.r, EC_OUT_RGBA)[3] == 0.0f);
        if (m == EC_BRUTE) assert_true(S[0] == 0.0f);
        /* a ray that misses the volume: Z = S = +inf, colour 0 */
        set_cam(&cam, 10.0f, 1.0f, -5.0f, 0, 0, 1, 0, 1, 0, 30);
        scene_run(&s, &cam, &st, NULL);
        assert_true(isinf(Z[0]) && Z[0] > 0);
        assert_true(isinf(S[0]) && S[0] > 0);
        assert_true(ec_render_output(s.r, EC_OUT_RGBA)[3] == 0.0f);
    }
    scene_close(&s);
}

/* --------------------------------------------- full reference renders */

typedef struct ref_case {
    int32_t nx, ny, nz, type;
    float sp[3], org[3];
    ec_camera cam;
    int32_t w, h;
    int32_t shade, gradient;
    float k1, k2, step, eps, tmax;
} ref_case;

static float smooth_field(int32_t i, int32_t j, int32_t k, int32_t nx, int32_t ny, int32_t nz)
{
    double x = (double)i / (nx - 1) - 0.5, y = (double)j / (ny - 1) - 0.45,
           z = (double)k / (nz - 1) - 0.55;
    double r = sqrt(x * x + y * y + z * z);
    double v = 200.0 * exp(-8.0 * (r - 0.3) * (r - 0.3) * 10.0) + 30.0 * sin(7 * x + 3 * z);
    if (v < 0) v = 0;
    if (v > 255) v = 255;
    return (float)floor(v);
}

static void run_ref_case(ec_ctx *ctx, const ref_case *rc_)
{
    static const float nodes[] = {
        0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        60.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        120.0f, 0.9f, 0.5f, 0.3f, 0.4f,
        200.0f, 1.0f, 0.9f, 0.8f, 0.9f,
        255.0f, 1.0f, 1.0f, 1.0f, 1.0f};
    size_t nvox = (size_t)rc_->nx * rc_->ny * rc_->nz;
    float *vals = malloc(nvox * sizeof(float));
    ec_tf *tf = NULL;
    scene s;
    ec_settings st;
    rvol V;
    rtf T;
    rset R;
    rcam cm;
    float dt, minsp;
    int32_t i, j, k, m, x, y;
    assert_non_null(vals);
    for (k = 0; k < rc_->nz; k++)
        for (j = 0; j < rc_->ny; j++)
            for (i = 0; i < rc_->nx; i++)
                vals[i + rc_->nx * (j + rc_->ny * (size_t)k)] =
                    smooth_field(i, j, k, rc_->nx, rc_->ny, rc_->nz);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 5, 256, 0.0f, &tf), EC_OK);
    scene_open(ctx, &s, mkvol(ctx, rc_->type, rc_->nx, rc_->ny, rc_->nz, rc_->sp, rc_->org, vals),
               tf, rc_->w, rc_->h);
    V.n[0] = rc_->nx; V.n[1] = rc_->ny; V.n[2] = rc_->nz;
    memcpy(V.s, rc_->sp, sizeof V.s);
    memcpy(V.o, rc_->org, sizeof V.o);
    V.v = vals;
    minsp = rc_->sp[0];
    if (rc_->sp[1] < minsp) minsp = rc_->sp[1];
    if (rc_->sp[2] < minsp) minsp = rc_->sp[2];
    dt = rc_->step > 0.0f ? rc_->step : 0.5f * minsp;
    rtf_init(&T, tf->rgba, tf->m, tf->lo, tf->hi, (double)dt, (double)minsp);
    rcam_init(&cm, &rc_->cam, rc_->w, rc_->h);
    for (m = EC_BRUTE; m <= EC_PROGRESSIVE; m++) {
        const float *rgba, *Zb, *Sb;
        int bad = 0;
        if (m == EC_PROGRESSIVE_PAPER) continue;
        ec_settings_init(&st);
        st.method = m;
        st.shade = rc_->shade;
        st.k1 = rc_->k1;
        st.k2 = rc_->k2;
        st.step = rc_->step;
        st.ert_eps = rc_->eps;
        st.t_max = rc_->tmax;
        st.ns = 2;
        st.gradient = rc_->gradient;
        rset_from(&R, &st, dt);
        scene_run(&s, &rc_->cam, &st, NULL);
        rgba = ec_render_output(s.r, EC_OUT_RGBA);
        Zb = ec_render_output(s.r, EC_OUT_DEPTH);
        Sb = ec_render_output(s.r, EC_OUT_SKIP);
        for (y = 0; y < rc_->h && bad < 5; y++)
            for (x = 0; x < rc_->w && bad < 5; x++) {
                float d[3], want[4], Z, S;
                long ns;
                size_t p = (size_t)y * rc_->w + x;
                int ch, ok = 1;
                rcam_dir(&cm, x, y, d);
                ref_ray(&V, &T, &R, rc_->cam.eye, d, want, &Z, &S, &ns);
                for (ch = 0; ch < 4; ch++)
                    if (fabsf(rgba[4 * p + ch] - want[ch]) > 1e-4f) ok = 0;
                if (Zb[p] != Z) ok = 0;
                if (m == EC_BRUTE && Sb[p] != S) ok = 0;
                if (!(Sb[p] <= Zb[p]) && !isinf(Zb[p])) ok = 0;
                if (!ok) {
                    bad++;
                    print_message("method %s pixel (%d,%d): got (%.7g %.7g %.7g %.7g) Z %.9g S %.9g;"
                                  " want (%.7g %.7g %.7g %.7g) Z %.9g S %.9g\n",
                                  ec_method_name(m), (int)x, (int)y,
                                  (double)rgba[4 * p], (double)rgba[4 * p + 1],
                                  (double)rgba[4 * p + 2], (double)rgba[4 * p + 3],
                                  (double)Zb[p], (double)Sb[p], (double)want[0],
                                  (double)want[1], (double)want[2], (double)want[3],
                                  (double)Z, (double)S);
                }
            }
        if (bad) fail_msg("reference mismatch, method %s", ec_method_name(m));
        /* the scene must be meaningful: some pixels hit, some partial */
        {
            int hit = 0, part = 0;
            for (x = 0; x < rc_->w * rc_->h; x++) {
                if (isfinite(Zb[x])) hit++;
                if (rgba[4 * x + 3] > 0.0f && rgba[4 * x + 3] < 0.99f) part++;
            }
            if (hit == 0 || part == 0)
                fail_msg("degenerate reference scene: %d hit, %d partial", hit, part);
        }
    }
    free(T.E);
    scene_close(&s);
    free(vals);
}

/* The domain interval [k_in, k_out) of every ray, against the reference's
 * scan of every sample with the float predicate: in a volume of constant
 * value and a TF of constant small opacity every in-domain sample is
 * composited, so the opacity is a function of their count, and Z and S
 * are the first one. The exit of a ray is searched exactly only on the
 * axes whose estimate can be the first exit (ec__ray_setup); eyes inside,
 * outside and on faces, directions with zero and tiny components, and
 * anisotropic spacings make the estimates tight and wrong alike. */
static void test_domain_interval(void **state)
{
    static const float nodes[] = {0.0f, 0.9f, 0.6f, 0.3f, 0.013f,
                                  255.0f, 0.9f, 0.6f, 0.3f, 0.013f};
    static const int32_t methods[] = {EC_BRUTE, EC_BLOCK, EC_PROGRESSIVE};
    uint32_t seed = 12345u;
    int32_t c, ncase = 0, nhit = 0;
#define RND() (seed = seed * 1664525u + 1013904223u, (double)(seed >> 8) / 16777216.0)
    for (c = 0; c < 12; c++) {
        int32_t n[3], a, i, cam_i, w = 5, h = 4;
        float sp[3], org[3], *vals;
        size_t nv;
        ec_tf *tf;
        scene sc;
        rvol V;
        rtf T;
        rset R;
        float dt, minsp;
        for (a = 0; a < 3; a++) {
            n[a] = 2 + (int32_t)(RND() * 18.0);
            sp[a] = (float)(0.3 + 2.7 * RND());
            org[a] = (float)(-10.0 + 20.0 * RND());
        }
        nv = (size_t)n[0] * n[1] * n[2];
        vals = malloc(nv * sizeof(float));
        assert_non_null(vals);
        for (i = 0; i < (int32_t)nv; i++) vals[i] = 100.0f;
        assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 2, 256, 0.0f, &tf), EC_OK);
        scene_open(*state, &sc, mkvol(*state, c % 2 ? EC_U8 : EC_I16, n[0], n[1], n[2],
                                      sp, org, vals), tf, w, h);
        memcpy(V.n, n, sizeof V.n);
        memcpy(V.s, sp, sizeof V.s);
        memcpy(V.o, org, sizeof V.o);
        V.v = vals;
        minsp = sp[0] < sp[1] ? sp[0] : sp[1];
        if (sp[2] < minsp) minsp = sp[2];
        dt = 0.5f * minsp;
        rtf_init(&T, tf->rgba, tf->m, tf->lo, tf->hi, (double)dt, (double)minsp);
        for (cam_i = 0; cam_i < 24; cam_i++) {
            ec_camera cam;
            ec_settings st;
            rcam cm;
            float e[3], f[3];
            int32_t mi, x, y;
            for (a = 0; a < 3; a++) {
                double ext = (double)(n[a] - 1) * sp[a], q = RND();
                /* inside, outside, or exactly on a face */
                if (q < 0.15) e[a] = org[a];
                else if (q < 0.3) e[a] = (float)(org[a] + ext);
                else e[a] = (float)(org[a] - 0.5 * ext + 2.0 * ext * RND());
                q = RND();
                f[a] = q < 0.15 ? 0.0f : (q < 0.25 ? 1e-7f : (float)(2.0 * RND() - 1.0));
            }
            if (f[0] == 0.0f && f[1] == 0.0f && f[2] == 0.0f) f[2] = 1.0f;
            set_cam(&cam, e[0], e[1], e[2], f[0], f[1], f[2],
                    fabsf(f[1]) > 0.9f * fabsf(f[0]) + 0.9f * fabsf(f[2]) ? 1.0f : 0.0f,
                    fabsf(f[1]) > 0.9f * fabsf(f[0]) + 0.9f * fabsf(f[2]) ? 0.0f : 1.0f,
                    0.0f, (float)(20.0 + 100.0 * RND()));
            rcam_init(&cm, &cam, w, h);
            for (mi = 0; mi < 3; mi++) {
                const float *rgba, *Zb, *Sb;
                ec_settings_init(&st);
                st.method = methods[mi];
                st.shade = 0;
                st.ert_eps = 0.0f;
                st.ns = 2;
                rset_from(&R, &st, dt);
                if (ec_render_run(sc.r, &cam, &st, NULL, NULL, NULL) != EC_OK)
                    fail_msg("case %d camera %d: %s", (int)c, (int)cam_i,
                             ec_render_last_error(sc.r));
                rgba = ec_render_output(sc.r, EC_OUT_RGBA);
                Zb = ec_render_output(sc.r, EC_OUT_DEPTH);
                Sb = ec_render_output(sc.r, EC_OUT_SKIP);
                for (y = 0; y < h; y++)
                    for (x = 0; x < w; x++) {
                        size_t p = (size_t)y * w + x;
                        float d[3], want[4], Z, S;
                        long ns;
                        rcam_dir(&cm, x, y, d);
                        ref_ray(&V, &T, &R, cam.eye, d, want, &Z, &S, &ns);
                        if (rgba[4 * p + 3] != want[3] || Zb[p] != Z ||
                            (st.method == EC_BRUTE && Sb[p] != S))
                            fail_msg("case %d camera %d method %s pixel (%d,%d): "
                                     "A %.9g Z %.9g S %.9g, want A %.9g Z %.9g S %.9g "
                                     "(%ld samples)", (int)c, (int)cam_i,
                                     ec_method_name(st.method), (int)x, (int)y,
                                     (double)rgba[4 * p + 3], (double)Zb[p],
                                     (double)Sb[p], (double)want[3], (double)Z,
                                     (double)S, ns);
                        if (mi == 0 && ns > 0) nhit++;
                    }
                ncase++;
            }
        }
        free(T.E);
        scene_close(&sc);
        free(vals);
    }
#undef RND
    /* the scenes must be meaningful: most rays cross the volume */
    assert_true(ncase == 12 * 24 * 3);
    if (nhit < 12 * 24 * 5 * 4 / 4) fail_msg("only %d rays of %d cross a volume", (int)nhit, 12 * 24 * 20);
}

static void test_reference_renders(void **state)
{
    ref_case c;
    memset(&c, 0, sizeof c);
    /* eye outside, anisotropic spacing, origin, shading on */
    c.nx = 14; c.ny = 11; c.nz = 9; c.type = EC_U8;
    c.sp[0] = 1.0f; c.sp[1] = 1.25f; c.sp[2] = 2.0f;
    c.org[0] = -3.0f; c.org[1] = 2.0f; c.org[2] = -1.0f;
    set_cam(&c.cam, 3.5f, 8.0f, -12.0f, 0.1f, -0.05f, 1.0f, 0.0f, 1.0f, 0.1f, 60.0f);
    c.w = 7; c.h = 5;
    c.shade = 1;
    run_ref_case(*state, &c);
    /* eye inside, attenuation, eps 0, other types */
    c.type = EC_I16;
    set_cam(&c.cam, 4.0f, 9.0f, 7.0f, 0.3f, -0.2f, -1.0f, 0.0f, 0.0f, 1.0f, 100.0f);
    c.w = 5; c.h = 6;
    c.k1 = 0.02f; c.k2 = 0.003f;
    c.eps = 0.0f;
    run_ref_case(*state, &c);
    /* no shading, coarse step, t_max, eps 0.1, f32 */
    c.type = EC_F32;
    c.shade = 0;
    c.step = 0.7f;
    c.eps = 0.1f;
    c.tmax = 14.5f;
    set_cam(&c.cam, -8.0f, 20.0f, 6.0f, 1.0f, -0.6f, 0.2f, 0.0f, 1.0f, 0.0f, 45.0f);
    c.w = 6; c.h = 6;
    run_ref_case(*state, &c);
    /* u16, eye on a face */
    c.type = EC_U16;
    c.shade = 1;
    c.step = 0.0f;
    c.tmax = 0.0f;
    c.eps = 1.0f / 256.0f;
    set_cam(&c.cam, -3.0f, 9.0f, 5.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 75.0f);
    c.w = 5; c.h = 5;
    run_ref_case(*state, &c);
    /* the other gradient modes on the first and last scenes */
    for (c.gradient = EC_GRADIENT_FIELD; c.gradient < EC_N_GRADIENTS; c.gradient++) {
        run_ref_case(*state, &c);
        c.type = EC_U8;
        set_cam(&c.cam, 3.5f, 8.0f, -12.0f, 0.1f, -0.05f, 1.0f, 0.0f, 1.0f, 0.1f, 60.0f);
        c.w = 7; c.h = 5;
        run_ref_case(*state, &c);
        c.type = EC_U16;
        set_cam(&c.cam, -3.0f, 9.0f, 5.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 75.0f);
        c.w = 5; c.h = 5;
    }
}

/* The gradient mode through renders: nearest interpolation keeps its
 * voxel-grid differences whatever the mode (the same bits); double
 * precision computes the chosen mode (double and float of one mode agree
 * to float rounding, while cell and field differ far more). */
static void test_gradient_render(void **state)
{
    enum { N = 12 };
    static const float sp[3] = {1.0f, 1.25f, 0.8f};
    static const float nodes[] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                  70.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                  140.0f, 0.9f, 0.6f, 0.4f, 0.5f,
                                  255.0f, 1.0f, 1.0f, 0.9f, 1.0f};
    float vals[N * N * N];
    const size_t np = 9 * 7;
    float *img[2][EC_N_GRADIENTS];
    scene s;
    ec_tf *tf;
    ec_camera cam;
    ec_settings st;
    int32_t i, j, k, m, prec;
    for (k = 0; k < N; k++)
        for (j = 0; j < N; j++)
            for (i = 0; i < N; i++) {
                double x = i - 5.3, y = j - 6.1, z = k - 5.7;
                double r = sqrt(x * x + 0.7 * y * y + 1.3 * z * z);
                vals[i + N * (j + N * k)] = (float)floor(255.0 * exp(-0.08 * r * r));
            }
    assert_int_equal(ec_tf_create_from_nodes(*state, nodes, 4, 256, 0.0f, &tf), EC_OK);
    scene_open(*state, &s, mkvol(*state, EC_U8, N, N, N, sp, NULL, vals), tf, 9, 7);
    set_cam(&cam, -6.0f, 5.0f, 4.0f, 1.0f, 0.1f, 0.15f, 0.0f, 1.0f, 0.0f, 50.0f);
    /* nearest: the same image in every mode */
    for (m = 0; m < EC_N_GRADIENTS; m++) {
        ec_settings_init(&st);
        st.interp = EC_INTERP_NEAREST;
        st.gradient = m;
        scene_run(&s, &cam, &st, NULL);
        img[0][m] = malloc(np * 16);
        assert_non_null(img[0][m]);
        memcpy(img[0][m], ec_render_output(s.r, EC_OUT_RGBA), np * 16);
        if (m > 0) assert_memory_equal(img[0][m], img[0][0], np * 16);
    }
    for (m = 0; m < EC_N_GRADIENTS; m++) free(img[0][m]);
    /* trilinear: float and double of each mode */
    for (prec = 0; prec < 2; prec++)
        for (m = 0; m < EC_N_GRADIENTS; m++) {
            ec_settings_init(&st);
            st.precision = prec ? EC_PRECISION_DOUBLE : EC_PRECISION_FLOAT;
            st.gradient = m;
            scene_run(&s, &cam, &st, NULL);
            img[prec][m] = malloc(np * 16);
            assert_non_null(img[prec][m]);
            memcpy(img[prec][m], ec_render_output(s.r, EC_OUT_RGBA), np * 16);
        }
    {
        float dmode = 0.0f, dprec = 0.0f;
        size_t q;
        for (q = 0; q < np * 4; q++) {
            for (m = 0; m < EC_N_GRADIENTS; m++) {
                float d = fabsf(img[1][m][q] - img[0][m][q]);
                if (d > dprec) dprec = d;
            }
            if (fabsf(img[1][EC_GRADIENT_CELL][q] - img[1][EC_GRADIENT_FIELD][q]) > dmode)
                dmode = fabsf(img[1][EC_GRADIENT_CELL][q] - img[1][EC_GRADIENT_FIELD][q]);
        }
        if (!(dprec < 1e-4f) || !(dmode > 1e-2f))
            fail_msg("double vs float of a mode %g (want < 1e-4), cell vs field in "
                     "double %g (want > 1e-2)", (double)dprec, (double)dmode);
    }
    for (prec = 0; prec < 2; prec++)
        for (m = 0; m < EC_N_GRADIENTS; m++) free(img[prec][m]);
    scene_close(&s);
}

/* Hand-computed gradients of the three modes (SPEC 4) on v = i^2 + 2 j^2 +
 * 8 k, 5x3x2 voxels, spacing (1, 2, 0.5), at points on and off the
 * borders. Every operation is exact here, so the values are too:
 *   P1 = (0.5, 1.5, 0.25): x from the low border (v(-1) clamps to v(0)),
 *     y up to the top (v(3) clamps to v(2)), z over both (nz = 2).
 *     field = voxel: D_x = (1, 4) lerp 0.5 = 2.5 / 2; D_y = (8, 6) -> 7 / 4;
 *     D_z = 8 / 1. cell: (1 / 1, 6 / 2, 8 / 0.5).
 *   P2 = (2.25, 0.5, 1): interior x, low y, the top z face (k0 = 0, f = 1).
 *     field = voxel: D_x = (8, 12) -> 9 / 2; D_y = (2, 8) -> 5 / 4;
 *     D_z = 8 / 1. cell: (5, 2 / 2, 16). */
static void test_gradient_modes(void **state)
{
    static const float sp[3] = {1.0f, 2.0f, 0.5f};
    static const float pts[2][3] = {{0.5f, 1.5f, 0.25f}, {2.25f, 0.5f, 1.0f}};
    static const float want[2][3][3] = {
        /* field, voxel, cell */
        {{1.25f, 1.75f, 8.0f}, {1.25f, 1.75f, 8.0f}, {1.0f, 3.0f, 16.0f}},
        {{4.5f, 1.25f, 8.0f}, {4.5f, 1.25f, 8.0f}, {5.0f, 1.0f, 16.0f}}};
    static const int32_t types[4] = {EC_U8, EC_U16, EC_I16, EC_F32};
    float vals[5 * 3 * 2];
    int32_t i, j, k, t, p, m;
    for (k = 0; k < 2; k++)
        for (j = 0; j < 3; j++)
            for (i = 0; i < 5; i++) vals[i + 5 * (j + 3 * k)] = (float)(i * i + 2 * j * j + 8 * k);
    for (t = 0; t < 4; t++) {
        ec_volume *vol = mkvol(*state, types[t], 5, 3, 2, sp, NULL, vals);
        for (p = 0; p < 2; p++)
            for (m = 0; m < EC_N_GRADIENTS; m++) {
                float g[3];
                ec__grad_ty(vol, vol->type, m, pts[p], g);
                if (g[0] != want[p][m][0] || g[1] != want[p][m][1] || g[2] != want[p][m][2])
                    fail_msg("type %d point %d gradient %s: (%.9g %.9g %.9g), want (%g %g %g)",
                             (int)types[t], (int)p, ec_gradient_name(m), (double)g[0],
                             (double)g[1], (double)g[2], (double)want[p][m][0],
                             (double)want[p][m][1], (double)want[p][m][2]);
            }
        ec_volume_destroy(vol);
    }
    {
        int32_t g;
        assert_int_equal(ec_gradient_from_name("cell", &g), EC_OK);
        assert_int_equal(g, EC_GRADIENT_CELL);
        assert_int_equal(ec_gradient_from_name("voxels", &g), EC_EINVAL);
        assert_null(ec_gradient_name(EC_N_GRADIENTS));
        assert_string_equal(ec_gradient_name(EC_GRADIENT_FIELD), "field");
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_trilinear_types, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_trilinear_strided, setup_ctx, teardown_ctx),
        cmocka_unit_test(test_tf_lookup_inline),
        cmocka_unit_test(test_tf_correct),
        cmocka_unit_test_setup_teardown(test_tf_lookup_render, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_tf_lref_render, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_tf_nodes, setup_ctx, teardown_ctx),
        cmocka_unit_test(test_camera_rays),
        cmocka_unit_test_setup_teardown(test_camera_orientation_render, setup_ctx, teardown_ctx),
        cmocka_unit_test(test_composite_sequence),
        cmocka_unit_test_setup_teardown(test_composite_render, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_ert, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_shade_direct, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_shade_render, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_gradient_modes, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_gradient_render, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_depth_slab, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_reference_renders, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_domain_interval, setup_ctx, teardown_ctx),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
