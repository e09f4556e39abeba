/* SPDX-License-Identifier: MIT */
/*
 * Numerical stability at the extremes of every input the API accepts, and
 * the exact status code just past each limit it enforces (docs/LIMITS.md).
 *
 * Every valid scene is rendered with every method (and every ISA this CPU
 * runs) and checked for: status EC_OK; no NaN or infinity in the colour;
 * 0 <= A <= 1; depth and skip either >= 0 or +inf, S <= Z, nothing
 * composited where Z = +inf; one ray a pixel; block, ideal, progressive
 * and distance equal to brute force bit for bit in RGBA and Z (the skip
 * output S is method-specific by definition). The published rule
 * (progressive_paper) must give a valid image, not brute force's.
 *
 * On top of that each case checks a result derived here, independently of
 * the library: with an "opaque" TF (every scalar of the volume maps to the
 * first table entry exactly, opacity 1) every pixel is either untouched
 * (A = 0, Z = +inf) or exactly the entry's colour with A = 1, and the
 * centre ray of an odd-sized image (whose direction is exactly forward)
 * has Z = t of its first in-domain sample, found by stepping the SPEC 3
 * sample positions here. Column scenes of one constant value check the
 * compositing recurrence and early ray termination sample by sample.
 *
 * A hang fails the binary: every test runs under alarm(HANG_SECONDS).
 */
#include "ec_test.h"
#include <float.h>
#include <unistd.h>

#define HANG_SECONDS 120

#ifndef FLT_TRUE_MIN /* C11 */
#define FLT_TRUE_MIN 0x1p-149f
#endif

static int32_t g_isa[5];
static int g_nisa;

/* ------------------------------------------------------------ volumes */

typedef struct vspec {
    int32_t type, n[3];
    float sp[3], org[3];
} vspec;

static size_t type_size(int32_t t)
{
    return t == EC_U8 ? 1 : t == EC_F32 ? 4 : 2;
}

static size_t vcount(const vspec *v)
{
    return (size_t)v->n[0] * (size_t)v->n[1] * (size_t)v->n[2];
}

/* Values (exact integers for integer types) packed into the scalar type. */
static void *pack(int32_t type, const float *vals, size_t n)
{
    unsigned char *b = malloc(n * type_size(type) + 1);
    size_t i;
    assert_non_null(b);
    for (i = 0; i < n; i++) {
        switch (type) {
        case EC_U8: b[i] = (unsigned char)vals[i]; break;
        case EC_U16: { uint16_t x = (uint16_t)vals[i]; memcpy(b + 2 * i, &x, 2); break; }
        case EC_I16: { int16_t x = (int16_t)vals[i]; memcpy(b + 2 * i, &x, 2); break; }
        default: memcpy(b + 4 * i, &vals[i], 4); break;
        }
    }
    return b;
}

static ec_status vol_try(ec_ctx *ctx, const vspec *vs, const float *vals,
                         ec_volume **out)
{
    ec_volume_desc d;
    ec_status st;
    void *buf = pack(vs->type, vals, vcount(vs));
    ec_volume_desc_init(&d);
    d.nx = vs->n[0];
    d.ny = vs->n[1];
    d.nz = vs->n[2];
    d.type = vs->type;
    memcpy(d.spacing, vs->sp, sizeof d.spacing);
    memcpy(d.origin, vs->org, sizeof d.origin);
    d.data = buf;
    st = ec_volume_create(ctx, &d, out);
    free(buf);
    return st;
}

static uint32_t hash3(int32_t i, int32_t j, int32_t k)
{
    uint32_t h = (uint32_t)i * 73856093u ^ (uint32_t)j * 19349663u ^
                 (uint32_t)k * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return h;
}

/* Content in [0, 1]: a radial blob with noise, and scattered voxels at
 * exactly 0 and exactly 1 (the ends of the value range). */
static double unit_content(const vspec *vs, int32_t i, int32_t j, int32_t k)
{
    uint32_t h = hash3(i, j, k);
    double r = 0.0, u;
    int32_t c[3];
    int a;
    c[0] = i; c[1] = j; c[2] = k;
    if (h % 13 == 0) return 1.0;
    if (h % 7 == 0) return 0.0;
    for (a = 0; a < 3; a++) {
        double m = 0.5 * (vs->n[a] - 1), q = (c[a] - m) / (m + 0.5);
        r += q * q;
    }
    u = 1.0 - sqrt(r / 3.0) + 0.2 * ((double)(h % 101) / 100.0 - 0.5);
    return u < 0.0 ? 0.0 : u > 1.0 ? 1.0 : u;
}

/* Content mapped to [lo, hi] (rounded for integer types). */
static float *content(const vspec *vs, double lo, double hi)
{
    float *v = malloc(vcount(vs) * sizeof(float));
    int32_t i, j, k;
    size_t q = 0;
    assert_non_null(v);
    for (k = 0; k < vs->n[2]; k++)
        for (j = 0; j < vs->n[1]; j++)
            for (i = 0; i < vs->n[0]; i++) {
                double x = lo + unit_content(vs, i, j, k) * (hi - lo);
                if (vs->type != EC_F32) x = floor(x + 0.5);
                if (x < lo) x = lo;
                if (x > hi) x = hi;
                v[q++] = (float)x;
            }
    return v;
}

/* --------------------------------------------------------------- TFs */

static const float OPAQUE_RGBA[4] = {0.25f, 0.5f, 0.75f, 1.0f};

/* Transparent bands, a band of opacity 0.3, and opacity exactly 1 at the
 * top of [lo, hi]. */
static ec_tf *tf_structured(ec_ctx *ctx, double lo, double hi)
{
    static const double f[7] = {0.0, 0.3, 0.4, 0.55, 0.75, 0.9, 1.0};
    static const float c[7][4] = {
        {0, 0, 0, 0}, {0, 0, 0, 0}, {1.0f, 0.6f, 0.3f, 0.3f}, {0, 0, 0, 0},
        {0, 0, 0, 0}, {0.3f, 0.8f, 1.0f, 0.8f}, {1, 1, 1, 1}};
    float nodes[35];
    ec_tf *tf = NULL;
    int i;
    for (i = 0; i < 7; i++) {
        nodes[5 * i] = (float)(lo + f[i] * (hi - lo));
        memcpy(nodes + 5 * i + 1, c[i], sizeof c[i]);
    }
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 7, 512, 0.0f, &tf),
                     EC_OK);
    return tf;
}

/* Every value <= vmax maps to entry 0 exactly (x clamps to 0): colour
 * OPAQUE_RGBA, opacity exactly 1. */
static ec_tf *tf_opaque(ec_ctx *ctx, double vmax)
{
    float tab[8] = {0, 0, 0, 0, 1, 1, 1, 1};
    double lo = vmax + fabs(vmax) * 1e-3 + 1.0;
    ec_tf *tf = NULL;
    memcpy(tab, OPAQUE_RGBA, sizeof OPAQUE_RGBA);
    assert_int_equal(ec_tf_create(ctx, tab, 2, (float)lo,
                                  (float)(lo + fabs(lo) * 1e-3 + 1.0), 0.0f, &tf),
                     EC_OK);
    return tf;
}

static ec_tf *tf_transparent(ec_ctx *ctx, double lo, double hi)
{
    const float tab[16] = {1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1, 0};
    ec_tf *tf = NULL;
    assert_int_equal(ec_tf_create(ctx, tab, 4, (float)lo, (float)hi, 0.0f, &tf),
                     EC_OK);
    return tf;
}

/* ------------------------------------------------------------- scenes */

typedef struct scene {
    ec_ctx *ctx;
    vspec vs;
    double vlo, vhi;
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_render *r;
    int32_t w, h;
} scene;

static void scene_open_vals(scene *s, ec_ctx *ctx, const vspec *vs,
                            const float *vals, double vlo, double vhi,
                            int32_t leaf, int32_t w, int32_t h, int32_t threads)
{
    ec_render_desc rd;
    ec_status st;
    memset(s, 0, sizeof *s);
    s->ctx = ctx;
    s->vs = *vs;
    s->vlo = vlo;
    s->vhi = vhi;
    s->w = w;
    s->h = h;
    st = vol_try(ctx, vs, vals, &s->vol);
    if (st != EC_OK) fail_msg("volume: %d %s", (int)st, ec_ctx_last_error(ctx));
    assert_int_equal(ec_pyramid_build(ctx, s->vol, leaf, &s->pyr), EC_OK);
    ec_render_desc_init(&rd);
    rd.width = w;
    rd.height = h;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
    rd.n_threads = threads;
    rd.methods = EC_METHODS_ALL;
    st = ec_render_create(ctx, s->pyr, &rd, &s->r);
    if (st != EC_OK) fail_msg("render: %d %s", (int)st, ec_ctx_last_error(ctx));
}

/* Scene with content() mapped to [vlo, vhi]. */
static void scene_open(scene *s, ec_ctx *ctx, const vspec *vs, double vlo,
                       double vhi, int32_t leaf, int32_t w, int32_t h,
                       int32_t threads)
{
    float *v = content(vs, vlo, vhi);
    scene_open_vals(s, ctx, vs, v, vlo, vhi, leaf, w, h, threads);
    free(v);
}

static void scene_tf(scene *s, ec_tf *tf)
{
    assert_int_equal(ec_render_set_tf(s->r, tf), EC_OK);
    ec_tf_destroy(tf);
}

static void scene_close(scene *s)
{
    ec_render_destroy(s->r);
    ec_pyramid_destroy(s->pyr);
    ec_volume_destroy(s->vol);
}

static float smin3(const float s[3])
{
    float m = s[0];
    if (s[1] < m) m = s[1];
    if (s[2] < m) m = s[2];
    return m;
}

/* ------------------------------------------------------------- images */

typedef struct img {
    int32_t w, h;
    float *rgba, *z, *s;
    ec_frame_stats fs;
} img;

static void img_alloc(img *m, int32_t w, int32_t h)
{
    size_t n = (size_t)w * (size_t)h;
    m->w = w;
    m->h = h;
    m->rgba = malloc(16 * n);
    m->z = malloc(4 * n);
    m->s = malloc(4 * n);
    assert_true(m->rgba && m->z && m->s);
}

static void img_free(img *m)
{
    free(m->rgba);
    free(m->z);
    free(m->s);
    memset(m, 0, sizeof *m);
}

static int finitef_(float x) { return x == x && x - x == 0.0f; }

static void check_valid(const img *m, const char *what, int32_t method)
{
    size_t n = (size_t)m->w * (size_t)m->h, i;
    const char *mn = ec_method_name(method);
    for (i = 0; i < n; i++) {
        const float *p = m->rgba + 4 * i;
        float z = m->z[i], s = m->s[i];
        int c;
        for (c = 0; c < 4; c++)
            if (!finitef_(p[c]) || p[c] < 0.0f)
                fail_msg("%s %s: pixel %zu channel %d = %g", what, mn, i, c,
                         (double)p[c]);
        if (p[3] > 1.0f)
            fail_msg("%s %s: pixel %zu alpha %.9g > 1", what, mn, i,
                     (double)p[3]);
        if (z != z || z < 0.0f || s != s || s < 0.0f)
            fail_msg("%s %s: pixel %zu Z %g S %g", what, mn, i, (double)z,
                     (double)s);
        if (!(s <= z))
            fail_msg("%s %s: pixel %zu S %g > Z %g", what, mn, i, (double)s,
                     (double)z);
        if (z == INFINITY && (p[0] != 0.0f || p[1] != 0.0f || p[2] != 0.0f ||
                              p[3] != 0.0f))
            fail_msg("%s %s: pixel %zu has colour but Z = inf", what, mn, i);
    }
    if (m->fs.rays != (uint64_t)n)
        fail_msg("%s %s: %llu rays for %zu pixels", what, mn,
                 (unsigned long long)m->fs.rays, n);
}

/* Renders one method; fails the test on any status but EC_OK. */
static void render1(scene *s, const ec_camera *cam, const ec_settings *base,
                    int32_t method, int32_t isa, img *out, const char *what)
{
    ec_settings st = *base;
    size_t n = (size_t)s->w * (size_t)s->h;
    ec_status rc;
    st.method = method;
    st.isa = isa;
    memset(&out->fs, 0, sizeof out->fs);
    out->fs.struct_size = sizeof out->fs;
    rc = ec_render_run(s->r, cam, &st, NULL, NULL, &out->fs);
    if (rc != EC_OK)
        fail_msg("%s %s: ec_render_run %d (%s): %s", what,
                 ec_method_name(method), (int)rc, ec_status_str(rc),
                 ec_render_last_error(s->r));
    memcpy(out->rgba, ec_render_output(s->r, EC_OUT_RGBA), 16 * n);
    memcpy(out->z, ec_render_output(s->r, EC_OUT_DEPTH), 4 * n);
    memcpy(out->s, ec_render_output(s->r, EC_OUT_SKIP), 4 * n);
    check_valid(out, what, method);
}

static void check_same(const img *ref, const img *m, const char *what,
                       int32_t method, int32_t isa)
{
    size_t n = (size_t)ref->w * (size_t)ref->h, i;
    for (i = 0; i < n; i++)
        if (memcmp(ref->rgba + 4 * i, m->rgba + 4 * i, 16) != 0 ||
            memcmp(ref->z + i, m->z + i, 4) != 0)
            fail_msg("%s: %s (isa %s) differs from brute at pixel (%d, %d): "
                     "rgba %.9g %.9g %.9g %.9g Z %.9g vs %.9g %.9g %.9g %.9g "
                     "Z %.9g", what, ec_method_name(method), ec_isa_name(isa),
                     (int)(i % (size_t)ref->w), (int)(i / (size_t)ref->w),
                     (double)m->rgba[4 * i], (double)m->rgba[4 * i + 1],
                     (double)m->rgba[4 * i + 2], (double)m->rgba[4 * i + 3],
                     (double)m->z[i], (double)ref->rgba[4 * i],
                     (double)ref->rgba[4 * i + 1], (double)ref->rgba[4 * i + 2],
                     (double)ref->rgba[4 * i + 3], (double)ref->z[i]);
}

/* Every method on every ISA: lossless ones equal to scalar brute force bit
 * for bit, progressive_paper only valid. *ref gets scalar brute force;
 * stats[m] (if given) the scalar stats of method m. */
static void render_all(scene *s, const ec_camera *cam, const ec_settings *st,
                       img *ref, ec_frame_stats stats[EC_N_METHODS],
                       const char *what)
{
    static const int32_t lossless[4] = {EC_BLOCK, EC_IDEAL, EC_PROGRESSIVE,
                                        EC_DISTANCE};
    img m;
    int q, i;
    img_alloc(ref, s->w, s->h);
    img_alloc(&m, s->w, s->h);
    render1(s, cam, st, EC_BRUTE, EC_ISA_SCALAR, ref, what);
    if (stats) stats[EC_BRUTE] = ref->fs;
    for (q = 0; q < g_nisa; q++) {
        if (g_isa[q] != EC_ISA_SCALAR) {
            render1(s, cam, st, EC_BRUTE, g_isa[q], &m, what);
            check_same(ref, &m, what, EC_BRUTE, g_isa[q]);
        }
        for (i = 0; i < 4; i++) {
            render1(s, cam, st, lossless[i], g_isa[q], &m, what);
            check_same(ref, &m, what, lossless[i], g_isa[q]);
            if (stats && g_isa[q] == EC_ISA_SCALAR) stats[lossless[i]] = m.fs;
        }
        render1(s, cam, st, EC_PROGRESSIVE_PAPER, g_isa[q], &m, what);
        if (stats && g_isa[q] == EC_ISA_SCALAR) stats[EC_PROGRESSIVE_PAPER] = m.fs;
    }
    img_free(&m);
}

/* ------------------------------------------------ independent results */

static void cam_set(ec_camera *c, const float e[3], const float f[3],
                    float fov)
{
    int a;
    for (a = 0; a < 3; a++) {
        c->eye[a] = e[a];
        c->forward[a] = f[a];
        c->up[a] = 0.0f;
    }
    /* up: the axis least aligned with forward */
    if (fabsf(f[1]) <= fabsf(f[0]) && fabsf(f[1]) <= fabsf(f[2])) c->up[1] = 1.0f;
    else if (fabsf(f[2]) <= fabsf(f[0])) c->up[2] = 1.0f;
    else c->up[0] = 1.0f;
    c->fov_deg = fov;
}

/* First k whose SPEC 3 sample position (in voxel coordinates, u = ue +
 * t_k ud with ue = (e - o)/s and ud = d/s, docs/SPEC-NOTES.md 2) lies in
 * the domain with t_k <= t_max; -1 if none. */
static long ref_first_inside(const vspec *vs, const float e[3],
                             const float d[3], float dt, float tmax)
{
    float ue[3], ud[3];
    double far2 = 0.0;
    long k, K;
    int a, c;
    for (a = 0; a < 3; a++) {
        ue[a] = (e[a] - vs->org[a]) / vs->sp[a];
        ud[a] = d[a] / vs->sp[a];
    }
    for (c = 0; c < 8; c++) {
        double q = 0.0;
        for (a = 0; a < 3; a++) {
            double w = (double)vs->org[a] +
                       ((c >> a) & 1 ? (double)(vs->n[a] - 1) * vs->sp[a] : 0.0);
            q += (w - e[a]) * (w - e[a]);
        }
        if (q > far2) far2 = q;
    }
    K = (long)(sqrt(far2) / dt) + 16;
    for (k = 0; k <= K; k++) {
        float t = (float)k * dt;
        int in = 1;
        if (tmax > 0.0f && t > tmax) break;
        for (a = 0; a < 3; a++) {
            float u = ue[a] + t * ud[a];
            if (!(u >= 0.0f && u <= (float)(vs->n[a] - 1))) in = 0;
        }
        if (in) return k;
    }
    return -1;
}

/* Opaque TF, shading off: every pixel untouched or exactly OPAQUE_RGBA;
 * the centre pixel of an odd-sized image at the depth found here. */
static void check_opaque(const scene *s, const ec_camera *cam, float dt,
                         float tmax, const img *m, const char *what)
{
    size_t n = (size_t)m->w * (size_t)m->h, i;
    for (i = 0; i < n; i++) {
        const float *p = m->rgba + 4 * i;
        if (p[3] == 0.0f) {
            if (m->z[i] != INFINITY)
                fail_msg("%s: pixel %zu A = 0 but Z = %g", what, i,
                         (double)m->z[i]);
        } else if (memcmp(p, OPAQUE_RGBA, 16) != 0 || !(m->z[i] < INFINITY)) {
            fail_msg("%s: pixel %zu rgba %.9g %.9g %.9g %.9g Z %g, want the "
                     "opaque entry", what, i, (double)p[0], (double)p[1],
                     (double)p[2], (double)p[3], (double)m->z[i]);
        }
    }
    if ((m->w & 1) && (m->h & 1)) {
        rcam rc;
        float d[3];
        long k;
        size_t c = (size_t)(m->h / 2) * (size_t)m->w + (size_t)(m->w / 2);
        rcam_init(&rc, cam, m->w, m->h);
        rcam_dir(&rc, m->w / 2, m->h / 2, d);
        k = ref_first_inside(&s->vs, cam->eye, d, dt, tmax);
        if (k < 0) {
            if (m->rgba[4 * c + 3] != 0.0f)
                fail_msg("%s: centre ray should miss the domain, A = %g", what,
                         (double)m->rgba[4 * c + 3]);
        } else {
            float t = (float)k * dt;
            if (m->rgba[4 * c + 3] != 1.0f || m->z[c] != t || m->s[c] != t)
                fail_msg("%s: centre ray: A %g Z %.9g S %.9g, want 1 and first "
                         "in-domain sample k %ld t %.9g", what,
                         (double)m->rgba[4 * c + 3], (double)m->z[c],
                         (double)m->s[c], k, (double)t);
        }
    }
}

static void settings_base(ec_settings *st, float step, int32_t shade,
                          int32_t ns)
{
    ec_settings_init(st);
    st->step = step;
    st->shade = shade;
    st->ns = ns;
}

/* The structured TF (lossless check) and the opaque TF (independent
 * result) on one scene and camera. */
static void run_both(scene *s, const ec_camera *cam, float step, float tmax,
                     int32_t ns, const char *what)
{
    ec_settings st;
    img ref;
    char buf[256];
    float dt = step > 0.0f ? step : 0.5f * smin3(s->vs.sp);
    settings_base(&st, step, 1, ns);
    st.t_max = tmax;
    scene_tf(s, tf_structured(s->ctx, s->vlo, s->vhi));
    snprintf(buf, sizeof buf, "%s [structured]", what);
    render_all(s, cam, &st, &ref, NULL, buf);
    img_free(&ref);
    st.shade = 0;
    scene_tf(s, tf_opaque(s->ctx, s->vhi));
    snprintf(buf, sizeof buf, "%s [opaque]", what);
    render_all(s, cam, &st, &ref, NULL, buf);
    check_opaque(s, cam, dt, tmax, &ref, buf);
    img_free(&ref);
}

/* ------------------------------------------------------ setup/teardown */

static int setup_alarm_ctx(void **state)
{
    ec_ctx *ctx = NULL;
    alarm(HANG_SECONDS);
    if (ec_ctx_create(NULL, &ctx) != EC_OK) return -1;
    *state = ctx;
    return 0;
}

static int teardown_alarm_ctx(void **state)
{
    ec_ctx_destroy(*state);
    alarm(0);
    return 0;
}

static const vspec V16 = {EC_I16, {13, 11, 9}, {1.0f, 0.5f, 2.0f},
                          {1.0f, -2.0f, 4.0f}};

/* World point of voxel coordinate u (exact for these spacings). */
static void world(const vspec *vs, const double u[3], float p[3])
{
    int a;
    for (a = 0; a < 3; a++) p[a] = (float)(vs->org[a] + u[a] * vs->sp[a]);
}

/* =============================================================== limits */

static void test_limits_volume(void **state)
{
    ec_ctx *ctx = *state;
    vspec vs = {EC_F32, {2, 2, 2}, {1, 1, 1}, {0, 0, 0}};
    float v[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    ec_volume *vol = NULL;
    int a;
    /* spacing: the range is closed */
    for (a = 0; a < 3; a++) {
        vspec t = vs;
        t.sp[a] = EC_SPACING_MIN;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_OK);
        ec_volume_destroy(vol);
        t.sp[a] = EC_SPACING_MAX;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_OK);
        ec_volume_destroy(vol);
        t.sp[a] = nextafterf(EC_SPACING_MIN, 0.0f);
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_EINVAL);
        assert_null(vol);
        t.sp[a] = nextafterf(EC_SPACING_MAX, INFINITY);
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_EINVAL);
        t.sp[a] = 0.0f;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_EINVAL);
        t.sp[a] = -1.0f;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_EINVAL);
        t.sp[a] = NAN;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_ENONFINITE);
        t.sp[a] = INFINITY;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_ENONFINITE);
        /* origin: |o| <= 1e7 */
        t = vs;
        t.org[a] = -1e7f;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_OK);
        ec_volume_destroy(vol);
        t.org[a] = nextafterf(1e7f, INFINITY);
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_EINVAL);
        t.org[a] = -INFINITY;
        assert_int_equal(vol_try(ctx, &t, v, &vol), EC_ENONFINITE);
    }
    /* f32 magnitude: |v| <= EC_F32_MAX_ABS */
    {
        static const float bad[] = {3e38f, -3e38f, FLT_MAX, -FLT_MAX};
        size_t i;
        v[3] = EC_F32_MAX_ABS;
        v[5] = -EC_F32_MAX_ABS;
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_OK);
        ec_volume_destroy(vol);
        v[5] = nextafterf(-EC_F32_MAX_ABS, -INFINITY);
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_EINVAL);
        v[5] = nextafterf(EC_F32_MAX_ABS, INFINITY);
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_EINVAL);
        for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            v[5] = bad[i];
            assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_EINVAL);
        }
        v[5] = INFINITY;
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_ENONFINITE);
        v[5] = -INFINITY;
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_ENONFINITE);
        v[5] = NAN;
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_ENONFINITE);
        /* denormals are accepted */
        v[3] = 1e-40f;
        v[5] = -FLT_TRUE_MIN;
        assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_OK);
        ec_volume_destroy(vol);
    }
    /* dims: >= 2 and <= max_dim (default 32768) */
    {
        ec_volume_desc d;
        unsigned char buf[2 * 2 * 32769];
        ec_ctx_desc cd;
        ec_ctx *small = NULL;
        memset(buf, 0, sizeof buf);
        ec_volume_desc_init(&d);
        d.type = EC_U8;
        d.data = buf;
        d.nx = 32768; d.ny = 2; d.nz = 2;
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
        ec_volume_destroy(vol);
        d.nx = 32769;
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_EOVERFLOW);
        d.nx = 2; d.nz = 1;
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_EINVAL);
        d.nz = 0;
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_EINVAL);
        d.nz = -5;
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_EINVAL);
        ec_ctx_desc_init(&cd);
        cd.max_dim = 8;
        cd.max_volume_bytes = 2 * 2 * 8;
        assert_int_equal(ec_ctx_create(&cd, &small), EC_OK);
        d.nx = 8; d.ny = 2; d.nz = 2;
        assert_int_equal(ec_volume_create(small, &d, &vol), EC_OK);
        ec_volume_destroy(vol);
        d.nx = 9;
        assert_int_equal(ec_volume_create(small, &d, &vol), EC_EOVERFLOW);
        d.nx = 8; d.nz = 3;  /* 48 bytes > max_volume_bytes 32 */
        assert_int_equal(ec_volume_create(small, &d, &vol), EC_EOVERFLOW);
        ec_ctx_destroy(small);
        cd.max_dim = -1;
        assert_int_equal(ec_ctx_create(&cd, &small), EC_EINVAL);
        assert_null(small);
    }
}

static void test_limits_pyramid_tf(void **state)
{
    ec_ctx *ctx = *state;
    vspec vs = {EC_U8, {3, 3, 3}, {1, 1, 1}, {0, 0, 0}};
    float v[27];
    ec_volume *vol = NULL;
    ec_pyramid *p = NULL;
    ec_tf *tf = NULL;
    float tab[12] = {0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1};
    int i;
    for (i = 0; i < 27; i++) v[i] = (float)(i * 9);
    assert_int_equal(vol_try(ctx, &vs, v, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, EC_LEAF_MIN, &p), EC_OK);
    ec_pyramid_destroy(p);
    assert_int_equal(ec_pyramid_build(ctx, vol, EC_LEAF_MAX, &p), EC_OK);
    ec_pyramid_destroy(p);
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &p), EC_OK);
    ec_pyramid_destroy(p);
    p = NULL;
    assert_int_equal(ec_pyramid_build(ctx, vol, EC_LEAF_MIN - 1, &p), EC_EINVAL);
    assert_null(p);
    assert_int_equal(ec_pyramid_build(ctx, vol, EC_LEAF_MAX + 1, &p), EC_EINVAL);
    assert_int_equal(ec_pyramid_build(ctx, vol, -4, &p), EC_EINVAL);
    ec_volume_destroy(vol);

    /* TF: 2..2^24 entries (the count is checked before the table is read) */
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_tf_create(ctx, tab, 1, 0, 1, 0, &tf), EC_EINVAL);
    assert_int_equal(ec_tf_create(ctx, tab, (1 << 24) + 1, 0, 1, 0, &tf),
                     EC_EINVAL);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 1, 1, 0, &tf), EC_EINVAL);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 1, nextafterf(1, 0), 0, &tf),
                     EC_EINVAL);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 1, nextafterf(1, 2), 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    /* range width at most 1e30 */
    assert_int_equal(ec_tf_create(ctx, tab, 2, -5e29f, 4.9e29f, 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_tf_create(ctx, tab, 2, -5e29f, 5.1e29f, 0, &tf), EC_EINVAL);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, INFINITY, 0, &tf), EC_ENONFINITE);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, NAN, &tf), EC_ENONFINITE);
    /* opacity in [0, 1], colour >= 0, all finite */
    tab[7] = nextafterf(1.0f, 2.0f);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_EINVAL);
    tab[7] = -0.0f;
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    tab[7] = 1.0f;
    tab[4] = -FLT_TRUE_MIN;
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_EINVAL);
    tab[4] = FLT_MAX;
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    tab[4] = INFINITY;
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_ENONFINITE);
    tab[4] = NAN;
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0, 1, 0, &tf), EC_ENONFINITE);
    assert_null(tf);
}

static void test_limits_render(void **state)
{
    ec_ctx *ctx = *state;
    scene s;
    ec_render_desc rd;
    ec_render *r = NULL;
    ec_camera cam;
    ec_settings st;
    const float e[3] = {7.0f, 0.5f, 12.0f}, f[3] = {0.1f, 0.2f, 1.0f};
    ec_status rc;
    scene_open(&s, ctx, &V16, 0, 1000, 0, 5, 5, 1);
    scene_tf(&s, tf_structured(ctx, 0, 1000));

    /* image sides 1..65536, threads 0..256 */
    ec_render_desc_init(&rd);
    rd.width = 65536;
    rd.height = 1;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_OK);
    ec_render_destroy(r);
    rd.width = 65537;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_EINVAL);
    rd.width = 0;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_EINVAL);
    rd.width = 1;
    rd.height = 65537;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_EINVAL);
    rd.height = -1;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_EINVAL);
    rd.height = 1;
    rd.n_threads = 257;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_EINVAL);
    rd.n_threads = -1;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &r), EC_EINVAL);
    assert_null(r);

    cam_set(&cam, e, f, 60.0f);
#define RUN(expect)                                                         \
    do {                                                                    \
        rc = ec_render_run(s.r, &cam, &st, NULL, NULL, NULL);               \
        if (rc != (expect))                                                 \
            fail_msg("line %d: status %d (%s), want %d", __LINE__, (int)rc, \
                     ec_render_last_error(s.r), (int)(expect));             \
    } while (0)
    /* fov in (0, 180) */
    ec_settings_init(&st);
    {
        static const float ok[] = {1e-4f, 179.9f, FLT_MIN, 1e-30f};
        static const float bad[] = {0.0f, -0.0f, 180.0f, -1.0f, 1e30f};
        size_t i;
        for (i = 0; i < sizeof ok / sizeof ok[0]; i++) {
            cam.fov_deg = ok[i];
            RUN(EC_OK);
        }
        cam.fov_deg = nextafterf(180.0f, 0.0f);
        RUN(EC_OK);
        for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            cam.fov_deg = bad[i];
            RUN(EC_EINVAL);
        }
        cam.fov_deg = NAN;
        RUN(EC_ENONFINITE);
        cam.fov_deg = INFINITY;
        RUN(EC_ENONFINITE);
        cam.fov_deg = 60.0f;
    }
    /* eye |e_a| <= 1e8; forward/up components <= 1e18, not zero, not
     * parallel */
    /* (rays of 1e8 mm need a step of at least 1e8 / 2^24 mm) */
    st.step = 100.0f;
    cam.eye[1] = 1e8f;
    RUN(EC_OK);
    cam.eye[1] = nextafterf(1e8f, INFINITY);
    RUN(EC_EINVAL);
    cam.eye[1] = NAN;
    RUN(EC_ENONFINITE);
    cam.eye[1] = e[1];
    cam.forward[2] = 1e18f;
    RUN(EC_OK);
    cam.forward[2] = nextafterf(1e18f, INFINITY);
    RUN(EC_EINVAL);
    cam.forward[0] = cam.forward[1] = cam.forward[2] = 0.0f;
    RUN(EC_EINVAL);
    cam.up[0] = 0.0f; cam.up[1] = 1.0f; cam.up[2] = 0.0f;
    RUN(EC_EINVAL); /* forward zero */
    cam.forward[0] = 0.0f; cam.forward[1] = 1.0f; cam.forward[2] = 0.0f;
    RUN(EC_EINVAL); /* parallel to up */
    cam.forward[2] = 1e-3f; /* sin of the angle 1e-3 > 1e-6 */
    RUN(EC_OK);
    cam.forward[2] = 1e-7f;
    RUN(EC_EINVAL);
    cam.up[0] = cam.up[1] = cam.up[2] = 0.0f;
    RUN(EC_EINVAL); /* up zero */
    cam_set(&cam, e, f, 60.0f);

    /* settings */
    ec_settings_init(&st);
    st.ns = EC_NS_MAX;
    RUN(EC_OK);
    st.ns = 2 * EC_NS_MAX;
    RUN(EC_EINVAL);
    st.ns = 3;
    RUN(EC_EINVAL);
    st.ns = 0;
    RUN(EC_EINVAL);
    st.ns = -4;
    RUN(EC_EINVAL);
    st.ns = 1;
    RUN(EC_OK);
    ec_settings_init(&st);
    st.ert_eps = 0.0f;
    RUN(EC_OK);
    st.ert_eps = nextafterf(1.0f, 0.0f);
    RUN(EC_OK);
    st.ert_eps = 1.0f;
    RUN(EC_EINVAL);
    st.ert_eps = -FLT_MIN;
    RUN(EC_EINVAL);
    st.ert_eps = NAN;
    RUN(EC_ENONFINITE);
    ec_settings_init(&st);
    st.step = -1.0f;
    RUN(EC_EINVAL);
    st.step = INFINITY;
    RUN(EC_ENONFINITE);
    st.step = FLT_MAX;
    RUN(EC_OK);
    st.step = 0.0f;
    st.t_max = -1.0f;
    RUN(EC_EINVAL);
    st.t_max = INFINITY;
    RUN(EC_ENONFINITE);
    st.t_max = 0.0f;
    st.kd = -FLT_MIN;
    RUN(EC_EINVAL);
    st.kd = 0.8f;
    st.shininess = NAN;
    RUN(EC_ENONFINITE);
    ec_settings_init(&st);
    st.method = -1;
    RUN(EC_EINVAL);
    st.method = EC_N_METHODS;
    RUN(EC_EINVAL);
    ec_settings_init(&st);
    st.isa = 99;
    RUN(EC_EINVAL);
    ec_settings_init(&st);
    st.max_level = -2;
    RUN(EC_EINVAL);
    /* 2^24 samples a ray: rays of about 17 mm (the eye is inside), step
     * 1e-7 mm */
    ec_settings_init(&st);
    st.step = 1e-7f;
    RUN(EC_EINVAL);
#undef RUN
    scene_close(&s);
}

/* ============================================================ cameras */

static void test_fov_extremes(void **state)
{
    ec_ctx *ctx = *state;
    static const float fovs[] = {1e-4f, 179.9f, 0.0f /* nextafter 180 */, 1e-37f};
    /* eyes: inside, and 40 mm outside looking at the centre */
    double ui[3] = {6.0, 5.0, 4.0}, uo[3] = {6.0, 5.0, -20.0};
    float ein[3], eout[3];
    const float fz[3] = {0, 0, 1};
    size_t i;
    scene s;
    world(&V16, ui, ein);
    world(&V16, uo, eout);
    scene_open(&s, ctx, &V16, 0, 1000, 4, 9, 7, 2);
    for (i = 0; i < sizeof fovs / sizeof fovs[0]; i++) {
        ec_camera cam;
        char what[128];
        float fov = fovs[i] == 0.0f ? nextafterf(180.0f, 0.0f) : fovs[i];
        cam_set(&cam, ein, fz, fov);
        snprintf(what, sizeof what, "fov %.9g inside", (double)fov);
        run_both(&s, &cam, 0.0f, 0.0f, 4, what);
        cam_set(&cam, eout, fz, fov);
        snprintf(what, sizeof what, "fov %.9g outside", (double)fov);
        run_both(&s, &cam, 0.0f, 0.0f, 4, what);
    }
    /* inside with the opaque TF, every ray of any field of view starts in
     * the domain: the whole image is opaque at depth 0 */
    {
        ec_settings st;
        ec_camera cam;
        img ref;
        size_t p;
        settings_base(&st, 0.0f, 0, 4);
        scene_tf(&s, tf_opaque(ctx, s.vhi));
        cam_set(&cam, ein, fz, 179.9f);
        render_all(&s, &cam, &st, &ref, NULL, "fov 179.9 opaque");
        for (p = 0; p < 9 * 7; p++)
            if (ref.rgba[4 * p + 3] != 1.0f || ref.z[p] != 0.0f)
                fail_msg("fov 179.9 inside: pixel %zu A %g Z %g", p,
                         (double)ref.rgba[4 * p + 3], (double)ref.z[p]);
        img_free(&ref);
    }
    scene_close(&s);
}

static void test_image_shapes(void **state)
{
    ec_ctx *ctx = *state;
    static const int32_t shapes[][3] = {
        {1, 1, 4}, {1, 1, EC_NS_MAX}, {1, 257, 8}, {257, 1, 8}, {3, 5, 1024},
        {5, 3, 16}, {8192, 8, 64}, {2, 2, 1}};
    double ue[3] = {6.5, 5.25, -6.0};
    const float f[3] = {0.05f, -0.02f, 1.0f};
    float e[3];
    size_t i;
    world(&V16, ue, e);
    for (i = 0; i < sizeof shapes / sizeof shapes[0]; i++) {
        scene s;
        ec_camera cam;
        ec_settings st;
        ec_frame_stats fst[EC_N_METHODS];
        img ref;
        char what[128];
        int32_t w = shapes[i][0], h = shapes[i][1], ns = shapes[i][2], nl = 1, q;
        for (q = ns; q > 1; q /= 2) nl++;
        scene_open(&s, ctx, &V16, -32768, 32767, 4, w, h, 2);
        cam_set(&cam, e, f, 50.0f);
        snprintf(what, sizeof what, "image %dx%d ns %d", (int)w, (int)h, (int)ns);
        run_both(&s, &cam, 0.0f, 0.0f, ns, what);
        /* levels: log2(ns) + 1 for both progressive methods, whatever the
         * image size */
        settings_base(&st, 0.0f, 1, ns);
        scene_tf(&s, tf_structured(ctx, s.vlo, s.vhi));
        render_all(&s, &cam, &st, &ref, fst, what);
        assert_int_equal(fst[EC_PROGRESSIVE].n_levels, nl);
        assert_int_equal(fst[EC_PROGRESSIVE_PAPER].n_levels, nl);
        assert_int_equal(fst[EC_BRUTE].n_levels, 1);
        img_free(&ref);
        scene_close(&s);
    }
}

/* Eye on voxels, block corners, faces, edges, corners, one ulp inside and
 * outside each face, and far away; forward along each axis (both signs) and
 * one ulp off an axis. */
static void test_eye_positions(void **state)
{
    ec_ctx *ctx = *state;
    const vspec *vs = &V16;
    double top[3];
    double pos[64][3];
    int np = 0, a, i, j;
    static const float dirs[][3] = {
        {1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1},
        {0x1p-23f, 0, 1}, {0, -1, 0x1p-23f}, {-1, 0x1p-23f, -0x1p-23f},
        {FLT_MIN, 0, -1}, {FLT_TRUE_MIN, 1, 0}};
    const int ndirs = (int)(sizeof dirs / sizeof dirs[0]);
    scene s;
    for (a = 0; a < 3; a++) top[a] = vs->n[a] - 1;
    /* voxel, leaf-block corner (leaf 4), centre */
    pos[np][0] = 3; pos[np][1] = 5; pos[np][2] = 2; np++;
    pos[np][0] = 4; pos[np][1] = 8; pos[np][2] = 4; np++;
    pos[np][0] = 8; pos[np][1] = 4; pos[np][2] = 8; np++; /* corner on a face */
    pos[np][0] = 6.5; pos[np][1] = 5.5; pos[np][2] = 4.5; np++;
    /* face centres */
    for (a = 0; a < 3; a++)
        for (j = 0; j < 2; j++) {
            pos[np][0] = 6.25; pos[np][1] = 5.25; pos[np][2] = 3.75;
            pos[np][a] = j ? top[a] : 0.0;
            np++;
        }
    /* edges: two axes on a face, the third mid-way */
    for (a = 0; a < 3; a++)
        for (j = 0; j < 4; j++) {
            int b = (a + 1) % 3, c = (a + 2) % 3;
            pos[np][a] = 0.5 * top[a] + 0.25;
            pos[np][b] = (j & 1) ? top[b] : 0.0;
            pos[np][c] = (j & 2) ? top[c] : 0.0;
            np++;
        }
    /* corners */
    for (j = 0; j < 8; j++) {
        for (a = 0; a < 3; a++) pos[np][a] = ((j >> a) & 1) ? top[a] : 0.0;
        np++;
    }
    scene_open(&s, ctx, vs, 0, 1000, 4, 9, 9, 2);
    for (i = 0; i < np; i++) {
        float e[3];
        world(vs, pos[i], e);
        for (j = 0; j < ndirs; j++) {
            ec_camera cam;
            char what[160];
            cam_set(&cam, e, dirs[j], 40.0f);
            snprintf(what, sizeof what, "eye (%g %g %g) forward (%g %g %g)",
                     pos[i][0], pos[i][1], pos[i][2], (double)dirs[j][0],
                     (double)dirs[j][1], (double)dirs[j][2]);
            run_both(&s, &cam, 0.0f, 0.0f, 4, what);
        }
    }
    /* one ulp inside and outside each face (in world coordinates) */
    for (a = 0; a < 3; a++)
        for (j = 0; j < 2; j++) {
            int side;
            for (side = 0; side < 2; side++) {
                double u[3] = {6.25, 5.25, 3.75};
                float e[3], face, out_dir;
                int d;
                u[a] = j ? top[a] : 0.0;
                world(vs, u, e);
                face = e[a];
                out_dir = j ? INFINITY : -INFINITY;
                e[a] = side ? nextafterf(face, out_dir) : nextafterf(face, -out_dir);
                for (d = 0; d < ndirs; d++) {
                    ec_camera cam;
                    char what[160];
                    cam_set(&cam, e, dirs[d], 40.0f);
                    snprintf(what, sizeof what, "eye 1 ulp %s face %d%c "
                             "forward (%g %g %g)", side ? "outside" : "inside",
                             a, j ? '+' : '-', (double)dirs[d][0],
                             (double)dirs[d][1], (double)dirs[d][2]);
                    run_both(&s, &cam, 0.0f, 0.0f, 4, what);
                }
            }
        }
    /* far outside: 1e6 mm from the centre along each axis, looking at it,
     * away from it, and one ulp off */
    for (a = 0; a < 3; a++)
        for (j = 0; j < 2; j++) {
            double u[3] = {6.0, 5.0, 4.0};
            float e[3], f[3] = {0, 0, 0};
            int v;
            world(vs, u, e);
            e[a] += j ? 1e6f : -1e6f;
            for (v = 0; v < 3; v++) {
                ec_camera cam;
                char what[160];
                f[0] = f[1] = f[2] = 0.0f;
                f[a] = (j ? -1.0f : 1.0f) * (v == 1 ? -1.0f : 1.0f);
                if (v == 2) f[(a + 1) % 3] = 0x1p-23f;
                cam_set(&cam, e, f, 1.0f);
                snprintf(what, sizeof what, "eye 1e6 mm out on axis %d%c, "
                         "variant %d", a, j ? '+' : '-', v);
                run_both(&s, &cam, 0.0f, 0.0f, 4, what);
            }
        }
    scene_close(&s);
}

/* ============================================================ volumes */

static void test_volume_shapes(void **state)
{
    ec_ctx *ctx = *state;
    static const vspec vols[] = {
        {EC_U8, {2, 2, 2}, {1, 1, 1}, {0, 0, 0}},
        {EC_I16, {2, 2, 1000}, {1, 1, 1}, {0, 0, 0}},
        {EC_U16, {7, 6, 5}, {1e-3f, 1e-3f, 1e-3f}, {0, 0, 0}},
        {EC_U16, {7, 6, 5}, {1e3f, 1e3f, 1e3f}, {0, 0, 0}},
        {EC_I16, {9, 9, 6}, {0.1f, 0.1f, 5.0f}, {0, 0, 0}},
        {EC_I16, {9, 8, 7}, {0.5f, 0.5f, 0.5f}, {1e5f, -1e5f, 1e5f}},
        {EC_F32, {5, 6, 7}, {EC_SPACING_MIN, EC_SPACING_MIN, EC_SPACING_MIN},
         {0, 0, 0}},
        {EC_F32, {5, 6, 7}, {EC_SPACING_MAX, EC_SPACING_MIN, 1.0f}, {0, 0, 0}}};
    /* the last one's rays are 4e4 mm long: the default step (half of
     * 1e-4 mm) would need more than 2^24 samples */
    static const float steps[] = {0, 0, 0, 0, 0, 0, 0, 1.0f};
    static const int32_t leaves[] = {EC_LEAF_MIN, EC_LEAF_DEFAULT, EC_LEAF_MAX};
    size_t i, l;
    for (i = 0; i < sizeof vols / sizeof vols[0]; i++)
        for (l = 0; l < 3; l++) {
            const vspec *vs = &vols[i];
            double c[3], ext[3], diag = 0.0;
            float e[3];
            int a;
            scene s;
            ec_camera cam;
            char what[160];
            const float f[3] = {0.02f, 0.01f, 1.0f}, fx[3] = {-1, 0, 0};
            for (a = 0; a < 3; a++) {
                ext[a] = (double)(vs->n[a] - 1) * vs->sp[a];
                c[a] = vs->org[a] + 0.5 * ext[a];
                diag += ext[a] * ext[a];
            }
            diag = sqrt(diag);
            scene_open(&s, ctx, vs, 0, vs->type == EC_U8 ? 255 : 1000,
                       leaves[l], 7, 5, 2);
            /* inside, at the centre, along +z */
            for (a = 0; a < 3; a++) e[a] = (float)c[a];
            cam_set(&cam, e, f, 60.0f);
            snprintf(what, sizeof what, "volume %zu leaf %d inside", i,
                     (int)leaves[l]);
            run_both(&s, &cam, steps[i], 0.0f, 4, what);
            /* outside, on the -z side, looking at the centre */
            e[2] = (float)(vs->org[2] - 0.5 * diag - 1e-3 * diag);
            cam_set(&cam, e, f, 60.0f);
            snprintf(what, sizeof what, "volume %zu leaf %d outside -z", i,
                     (int)leaves[l]);
            run_both(&s, &cam, steps[i], 0.0f, 4, what);
            /* outside, on the +x side, looking along -x */
            for (a = 0; a < 3; a++) e[a] = (float)c[a];
            e[0] = (float)(vs->org[0] + ext[0] + 0.25 * diag);
            cam_set(&cam, e, fx, 30.0f);
            snprintf(what, sizeof what, "volume %zu leaf %d outside +x", i,
                     (int)leaves[l]);
            run_both(&s, &cam, steps[i], 0.0f, 4, what);
            scene_close(&s);
        }
}

/* ============================================================ scalars */

static void test_scalar_extremes(void **state)
{
    ec_ctx *ctx = *state;
    static const struct {
        int32_t type;
        double lo, hi;
    } ranges[] = {
        {EC_U8, 0, 255},
        {EC_I16, -32768, 32767},
        {EC_U16, 0, 65535},
        {EC_F32, -EC_F32_MAX_ABS, EC_F32_MAX_ABS},
        {EC_F32, 0, EC_F32_MAX_ABS},
        {EC_F32, -EC_F32_MAX_ABS, -EC_F32_MAX_ABS * 0.5}};
    size_t i;
    for (i = 0; i < sizeof ranges / sizeof ranges[0]; i++) {
        /* smallest spacing: the largest gradients the API admits */
        vspec vs = {0, {9, 8, 7}, {EC_SPACING_MIN, EC_SPACING_MIN, EC_SPACING_MIN},
                    {0, 0, 0}};
        double c = 4.0 * EC_SPACING_MIN;
        float e[3], f[3] = {0.1f, 0.2f, 1.0f};
        scene s;
        ec_camera cam;
        char what[128];
        vs.type = ranges[i].type;
        scene_open(&s, ctx, &vs, ranges[i].lo, ranges[i].hi, 0, 7, 7, 2);
        e[0] = (float)c;
        e[1] = (float)(3.5 * EC_SPACING_MIN);
        e[2] = (float)(-2.0 * EC_SPACING_MIN);
        cam_set(&cam, e, f, 70.0f);
        snprintf(what, sizeof what, "type %d range [%g, %g]", (int)vs.type,
                 ranges[i].lo, ranges[i].hi);
        run_both(&s, &cam, 0.0f, 0.0f, 2, what);
        {
            /* every gradient mode at the largest gradients: valid and
             * lossless images, or (cell, whose differences are over s
             * rather than 2 s) a clear refusal where its squared length
             * would pass FLT_MAX */
            int32_t g;
            double gc = (ranges[i].hi - ranges[i].lo) / (double)EC_SPACING_MIN;
            for (g = 0; g < EC_N_GRADIENTS; g++) {
                ec_settings st;
                img ref;
                char w2[160];
                settings_base(&st, 0.0f, 1, 2);
                st.gradient = g;
                scene_tf(&s, tf_structured(s.ctx, s.vlo, s.vhi));
                snprintf(w2, sizeof w2, "%s gradient %s", what, ec_gradient_name(g));
                if (g == EC_GRADIENT_CELL && 3.0 * gc * gc * 1.0001 > (double)FLT_MAX) {
                    st.method = EC_BRUTE;
                    assert_int_equal(ec_render_run(s.r, &cam, &st, NULL, NULL, NULL),
                                     EC_EINVAL);
                    assert_non_null(strstr(ec_render_last_error(s.r), "gradient cell"));
                    st.shade = 0;   /* unshaded, the mode does not matter */
                    assert_int_equal(ec_render_run(s.r, &cam, &st, NULL, NULL, NULL),
                                     EC_OK);
                    continue;
                }
                render_all(&s, &cam, &st, &ref, NULL, w2);
                img_free(&ref);
            }
        }
        scene_close(&s);
    }
}

/* Denormal f32 voxels. Rendering runs with denormals treated as zero on
 * x86 and ARM (docs/SPEC-NOTES.md 5, docs/ARM.md), so a TF that is opaque
 * for every positive scalar sees zeros there: a black image. Elsewhere
 * only validity and losslessness are asserted. Also a TF range so narrow that its scale
 * (m-1)/(hi-lo) overflows float. */
static void test_denormals(void **state)
{
    ec_ctx *ctx = *state;
    vspec vs = {EC_F32, {6, 6, 6}, {1, 1, 1}, {0, 0, 0}};
    float v[216], e[3] = {2.5f, 2.5f, -3.0f}, f[3] = {0.05f, 0.1f, 1.0f};
    float tab[8] = {1, 1, 1, 0, 1, 1, 1, 1};
    ec_tf *tf = NULL;
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    int i;
    for (i = 0; i < 216; i++)
        v[i] = (hash3(i, 0, 0) % 3 == 0) ? 0.0f
               : FLT_TRUE_MIN * (float)(1 + hash3(i, 1, 0) % 1000000);
    scene_open_vals(&s, ctx, &vs, v, 0, FLT_MIN, 0, 7, 7, 1);
    cam_set(&cam, e, f, 60.0f);
    /* opacity (x = v / 2^-126 clamped): non-zero for every positive v */
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, FLT_MIN, 0.0f, &tf), EC_OK);
    scene_tf(&s, tf);
    settings_base(&st, 0.0f, 1, 4);
    render_all(&s, &cam, &st, &ref, NULL, "denormal volume");
#if EC_TEST_FPU
    for (i = 0; i < 49; i++)
        if (ref.rgba[4 * i + 3] != 0.0f || ref.z[i] != INFINITY)
            fail_msg("denormal volume: pixel %d A %g Z %g, want black (DAZ)", i,
                     (double)ref.rgba[4 * i + 3], (double)ref.z[i]);
#endif
    img_free(&ref);
    scene_close(&s);

    /* values 0 and 1 with TF range [0, 2^-125]: scale = 511 * 2^125
     * overflows float to +inf; (0 - 0) * inf is NaN, which the lookup must
     * map to entry 0 */
    for (i = 0; i < 216; i++) v[i] = (float)(hash3(i, 2, 0) % 2);
    scene_open_vals(&s, ctx, &vs, v, 0, 1, 0, 7, 7, 1);
    {
        float t512[4 * 512];
        for (i = 0; i < 512; i++) {
            t512[4 * i] = t512[4 * i + 1] = t512[4 * i + 2] = 0.5f;
            t512[4 * i + 3] = i == 0 ? 0.0f : 0.5f;
        }
        assert_int_equal(ec_tf_create(ctx, t512, 512, 0.0f, 2.0f * FLT_MIN,
                                      0.0f, &tf), EC_OK);
    }
    scene_tf(&s, tf);
    render_all(&s, &cam, &st, &ref, NULL, "tf scale overflow");
    /* the centre ray enters the domain and meets value 1 voxels: opacity
     * 0.5 entries, so something is composited; nothing is NaN */
    {
        size_t c = 3 * 7 + 3;
        assert_true(ref.rgba[4 * c + 3] > 0.0f);
    }
    img_free(&ref);
    scene_close(&s);
}

/* The f32 sphere of issue 26: voxels 1e-40 (denormal) inside a radius,
 * 0 outside, under a TF over [0, FLT_MIN] that is opaque for every
 * positive value. Frames read denormals as zero on x86 (DAZ) and on ARM
 * (FZ flushes inputs too), so none of the 64 x 64 pixels is lit, with
 * every method and ISA; the same sphere at 2 FLT_MIN (normal) lights
 * them, so the scene does show what it would. */
static void test_denormal_sphere(void **state)
{
#if EC_TEST_FPU
    enum { N = 16, PX = 64 };
    ec_ctx *ctx = *state;
    vspec vs = {EC_F32, {N, N, N}, {1, 1, 1}, {0, 0, 0}};
    float *v = malloc(sizeof(float) * N * N * N);
    float e[3] = {7.5f, 7.5f, -20.0f}, f[3] = {0.0f, 0.0f, 1.0f};
    float tab[8] = {1, 1, 1, 0, 1, 1, 1, 1};
    ec_tf *tf = NULL;
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    int i, j, k, pass, lit;
    assert_non_null(v);
    for (pass = 0; pass < 2; pass++) {
        const float in = pass == 0 ? 1e-40f : 2.0f * FLT_MIN;
        for (k = 0; k < N; k++)
            for (j = 0; j < N; j++)
                for (i = 0; i < N; i++) {
                    float dx = (float)i - 7.5f, dy = (float)j - 7.5f,
                          dz = (float)k - 7.5f;
                    v[(k * N + j) * N + i] =
                        dx * dx + dy * dy + dz * dz <= 36.0f ? in : 0.0f;
                }
        scene_open_vals(&s, ctx, &vs, v, 0, 2.0 * FLT_MIN, 0, PX, PX, 1);
        cam_set(&cam, e, f, 40.0f);
        assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, FLT_MIN, 0.0f, &tf), EC_OK);
        scene_tf(&s, tf);
        settings_base(&st, 0.0f, 1, 4);
        render_all(&s, &cam, &st, &ref, NULL, pass == 0 ? "denormal sphere" : "FLT_MIN sphere");
        for (lit = 0, i = 0; i < PX * PX; i++)
            lit += ref.rgba[4 * i + 3] != 0.0f || ref.z[i] != INFINITY;
        if (pass == 0 && lit != 0)
            fail_msg("denormal sphere: %d of %d pixels lit, want 0 (denormals read as 0)",
                     lit, PX * PX);
        if (pass == 1 && lit < PX * PX / 8)
            fail_msg("2 FLT_MIN sphere: only %d of %d pixels lit", lit, PX * PX);
        img_free(&ref);
        scene_close(&s);
    }
    free(v);
#else
    (void)state;
    skip();
#endif
}

/* The one place where x86 and ARM flush differently (docs/ARM.md): ARM
 * decides that a result is tiny before rounding, x86 after. A uniform f32
 * volume of v = 7 FLT_MIN (1 - 2^-24) under a TF over [0, 7] that is
 * transparent at 0 and opaque at 7: the TF coordinate v * (float)(1/7) is
 * exactly FLT_MIN (1 - 2.3e-8), which x86 rounds to FLT_MIN (a sample of
 * opacity FLT_MIN: every pixel gets A > 0 and a depth) and ARM flushes to
 * 0 (a transparent sample: no pixel lit). Pinned per architecture so that
 * the documentation stays true. */
static void test_flt_min_tininess(void **state)
{
#if EC_TEST_FPU
    enum { N = 8, PX = 8 };
    ec_ctx *ctx = *state;
    vspec vs = {EC_F32, {N, N, N}, {1, 1, 1}, {0, 0, 0}};
    float v[N * N * N], e[3] = {3.6f, 3.4f, -5.0f}, f[3] = {0.0f, 0.0f, 1.0f};
    float tab[8] = {1, 1, 1, 0, 1, 1, 1, 1};
    const float vv = 8.228459895236627e-38f; /* 0x1.bffffep-124 */
    ec_tf *tf = NULL;
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    int i, lit = 0;
    /* the product is below FLT_MIN before rounding and rounds to it */
    assert_true((double)vv * (double)(1.0f / 7.0f) < (double)FLT_MIN);
    assert_true((float)((double)vv * (double)(1.0f / 7.0f)) == FLT_MIN);
    for (i = 0; i < N * N * N; i++) v[i] = vv;
    scene_open_vals(&s, ctx, &vs, v, 0, 1, 0, PX, PX, 1);
    cam_set(&cam, e, f, 30.0f);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, 7.0f, 0.0f, &tf), EC_OK);
    scene_tf(&s, tf);
    settings_base(&st, 0.0f, 1, 4);
    render_all(&s, &cam, &st, &ref, NULL, "FLT_MIN tininess");
    for (i = 0; i < PX * PX; i++) lit += ref.rgba[4 * i + 3] != 0.0f;
#if defined(__x86_64__) || defined(__i386__)
    if (lit != PX * PX) fail_msg("x86: %d of %d pixels lit, want all (tiny after rounding)", lit, PX * PX);
#else
    if (lit != 0) fail_msg("ARM: %d of %d pixels lit, want none (tiny before rounding)", lit, PX * PX);
#endif
    img_free(&ref);
    scene_close(&s);
#else
    (void)state;
    skip();
#endif
}

/* TF all transparent: black, no depth, and the skipping methods evaluate
 * no sample at all. */
static void test_tf_transparent(void **state)
{
    ec_ctx *ctx = *state;
    double u[3] = {6.0, 5.0, -10.0};
    float e[3];
    const float f[3] = {0.02f, 0.05f, 1.0f};
    ec_frame_stats fst[EC_N_METHODS];
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    size_t p;
    int m;
    world(&V16, u, e);
    scene_open(&s, ctx, &V16, -32768, 32767, 4, 33, 31, 2);
    scene_tf(&s, tf_transparent(ctx, -32768, 32767));
    cam_set(&cam, e, f, 50.0f);
    settings_base(&st, 0.0f, 1, 8);
    render_all(&s, &cam, &st, &ref, fst, "transparent tf");
    for (p = 0; p < 33 * 31; p++)
        if (ref.z[p] != INFINITY || ref.rgba[4 * p + 3] != 0.0f)
            fail_msg("transparent tf: pixel %zu not black", p);
    assert_true(fst[EC_BRUTE].samples > 1000);
    for (m = EC_BLOCK; m < EC_N_METHODS; m++) {
        if (fst[m].samples != 0)
            fail_msg("transparent tf: %s evaluated %llu samples, want 0",
                     ec_method_name(m), (unsigned long long)fst[m].samples);
        if (m != EC_IDEAL && fst[m].skipped != fst[EC_BRUTE].samples)
            fail_msg("transparent tf: %s skipped %llu, brute evaluated %llu",
                     ec_method_name(m), (unsigned long long)fst[m].skipped,
                     (unsigned long long)fst[EC_BRUTE].samples);
    }
    img_free(&ref);
    scene_close(&s);
}

/* ============================================ compositing, termination */

/* A 2x2xN column of one value along +z, seen along its axis from outside by
 * the centre ray of a 3x3 image: every in-domain sample has the same
 * opacity a and colour c (shading off), so the pixel is the SPEC 5
 * recurrence over the samples, computed here, with early termination at
 * A >= 1 - eps. The number of in-domain samples is exact: eye at u_z = -10,
 * dt = 0.5 (spacing 1), so samples k = 20 .. 20 + 2 (N - 1). */
static void column_case(ec_ctx *ctx, float alpha, float eps, const char *what)
{
    vspec vs = {EC_F32, {2, 2, 40}, {1, 1, 1}, {0, 0, 0}};
    float vals[160], tab[8];
    const float col[3] = {0.5f, 0.25f, 1.0f};
    float e[3] = {0.5f, 0.5f, -10.0f}, f[3] = {0, 0, 1};
    float acc[4] = {0, 0, 0, 0}, a_stop = 1.0f - eps;
    ec_frame_stats fst[EC_N_METHODS];
    ec_tf *tf = NULL;
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    long k, n_in = 2 * (40 - 1) + 1, used = 0;
    size_t c = 4;
    int i;
    for (i = 0; i < 160; i++) vals[i] = 0.5f;
    for (i = 0; i < 2; i++) {
        memcpy(tab + 4 * i, col, sizeof col);
        tab[4 * i + 3] = alpha;
    }
    scene_open_vals(&s, ctx, &vs, vals, 0.5, 0.5, 0, 3, 3, 1);
    /* l_ref = dt: the corrected opacity is 1 - (1 - a)^1 = a for these a */
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, 1.0f, 0.5f, &tf), EC_OK);
    scene_tf(&s, tf);
    cam_set(&cam, e, f, 10.0f);
    settings_base(&st, 0.5f, 0, 2);
    st.ert_eps = eps;
    render_all(&s, &cam, &st, &ref, fst, what);
    for (k = 0; k < n_in; k++) {
        float w = (1.0f - acc[3]) * alpha;
        acc[0] += w * col[0];
        acc[1] += w * col[1];
        acc[2] += w * col[2];
        acc[3] += w;
        used++;
        if (acc[3] >= a_stop) break;
    }
    if (memcmp(ref.rgba + 4 * c, acc, 16) != 0 || ref.z[c] != 10.0f ||
        ref.s[c] != 10.0f)
        fail_msg("%s: centre %.9g %.9g %.9g %.9g Z %g S %g, want %.9g %.9g "
                 "%.9g %.9g Z 10 S 10", what, (double)ref.rgba[4 * c],
                 (double)ref.rgba[4 * c + 1], (double)ref.rgba[4 * c + 2],
                 (double)ref.rgba[4 * c + 3], (double)ref.z[c],
                 (double)ref.s[c], (double)acc[0], (double)acc[1],
                 (double)acc[2], (double)acc[3]);
    img_free(&ref);
    scene_close(&s);
    /* the centre ray alone (a 1x1 image), to count its samples */
    scene_open_vals(&s, ctx, &vs, vals, 0.5, 0.5, 0, 1, 1, 1);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, 1.0f, 0.5f, &tf), EC_OK);
    scene_tf(&s, tf);
    render_all(&s, &cam, &st, &ref, fst, what);
    if (memcmp(ref.rgba, acc, 16) != 0)
        fail_msg("%s: 1x1 image differs from the recurrence", what);
    if (fst[EC_BRUTE].samples != (uint64_t)used)
        fail_msg("%s: brute evaluated %llu samples, the recurrence stops "
                 "after %ld", what, (unsigned long long)fst[EC_BRUTE].samples,
                 used);
    img_free(&ref);
    scene_close(&s);
}

static void test_opacity_and_ert(void **state)
{
    ec_ctx *ctx = *state;
    /* opacity exactly 1: one sample, A = 1 exactly */
    column_case(ctx, 1.0f, 1.0f / 256.0f, "opacity 1");
    column_case(ctx, 1.0f, 0.0f, "opacity 1, eps 0");
    /* eps 0: only A = 1 stops; with a = 1/2 the float recurrence reaches
     * 1 exactly (a tie rounds up to 1), with a = 1/4 it never does */
    column_case(ctx, 0.5f, 0.0f, "opacity 0.5, eps 0");
    column_case(ctx, 0.25f, 0.0f, "opacity 0.25, eps 0");
    /* eps just below 1: 1 - eps = 2^-24, the first sample stops */
    column_case(ctx, 0.25f, nextafterf(1.0f, 0.0f), "eps 1 - 2^-24");
    column_case(ctx, 1e-3f, 0.5f, "eps 0.5");
    column_case(ctx, 1e-3f, 1.0f / 256.0f, "opacity 1e-3");
}

/* The 15x13 view of V16 from voxel position u along f (fov 50) with a TF
 * table of m entries over the whole int16 range. */
static void v16_view(scene *s, ec_ctx *ctx, const double u[3], const float f[3],
                     const float *tab, int32_t m, int32_t threads,
                     ec_camera *cam)
{
    float e[3];
    ec_tf *tf = NULL;
    world(&V16, u, e);
    scene_open(s, ctx, &V16, -32768, 32767, 4, 15, 13, threads);
    assert_int_equal(ec_tf_create(ctx, tab, m, -32768.0f, 32767.0f, 0.0f, &tf),
                     EC_OK);
    scene_tf(s, tf);
    cam_set(cam, e, f, 50.0f);
}

/* TF all opaque over the whole scalar range, with shading: the first
 * in-domain sample of every ray ends it (A = 1 exactly). */
static void test_tf_opaque_shaded(void **state)
{
    ec_ctx *ctx = *state;
    const double u[3] = {6.0, 5.0, -10.0};
    const float tab[8] = {0.2f, 0.4f, 0.6f, 1.0f, 0.9f, 0.8f, 0.7f, 1.0f};
    const float f[3] = {0.02f, 0.05f, 1.0f};
    ec_frame_stats fst[EC_N_METHODS];
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    size_t p;
    v16_view(&s, ctx, u, f, tab, 2, 2, &cam);
    settings_base(&st, 0.0f, 1, 4);
    st.ert_eps = 0.0f;
    render_all(&s, &cam, &st, &ref, fst, "all opaque");
    for (p = 0; p < 15 * 13; p++) {
        float a = ref.rgba[4 * p + 3];
        if (!(a == 0.0f || a == 1.0f) || (a == 1.0f) != (ref.z[p] < INFINITY) ||
            (a == 1.0f && ref.s[p] != ref.z[p]))
            fail_msg("all opaque: pixel %zu A %g Z %g S %g", p, (double)a,
                     (double)ref.z[p], (double)ref.s[p]);
    }
    /* one sample per ray that hits */
    {
        uint64_t hit = 0;
        for (p = 0; p < 15 * 13; p++) hit += ref.rgba[4 * p + 3] == 1.0f;
        assert_true(hit > 0);
        assert_int_equal(fst[EC_BRUTE].samples, hit);
    }
    img_free(&ref);
    scene_close(&s);
}

/* Shininess at and past the powers by squaring (integers up to 256) and
 * far past any int32_t: every ISA and lossless method gives the bits of
 * scalar brute force, and a huge exponent takes the specular term of
 * every c < 1 to 0, so only pixels whose c is 1 can differ from ks = 0
 * (none on this oblique view). */
static void test_shininess_extremes(void **state)
{
    static const float sh[] = {0.0f, 1.0f, 255.0f, 256.0f, 256.5f, 257.0f,
                               3e9f, 1e30f, FLT_MAX};
    ec_ctx *ctx = *state;
    const double u[3] = {6.0, 5.0, -10.0};
    const float tab[12] = {0.2f, 0.4f, 0.6f, 0.0f, 0.9f, 0.8f, 0.7f, 0.3f,
                           1.0f, 1.0f, 1.0f, 0.6f};
    const float f[3] = {0.31f, 0.17f, 1.0f};
    ec_camera cam;
    ec_settings st;
    img ref, noks;
    scene s;
    size_t i, n = 15 * 13;
    char what[64];
    v16_view(&s, ctx, u, f, tab, 3, 1, &cam);
    settings_base(&st, 0.0f, 1, 4);
    st.ks = 0.0f;
    render_all(&s, &cam, &st, &noks, NULL, "ks 0");
    for (i = 0; i < sizeof sh / sizeof sh[0]; i++) {
        settings_base(&st, 0.0f, 1, 4);
        st.shininess = sh[i];
        snprintf(what, sizeof what, "shininess %g", (double)sh[i]);
        render_all(&s, &cam, &st, &ref, NULL, what);
        if (sh[i] >= 3e9f)
            assert_memory_equal(ref.rgba, noks.rgba, 16 * n);
        else if (sh[i] <= 1.0f)
            assert_memory_not_equal(ref.rgba, noks.rgba, 16 * n);
        img_free(&ref);
    }
    img_free(&noks);
    scene_close(&s);
}

/* ================================================================ steps */

static void test_step_extremes(void **state)
{
    ec_ctx *ctx = *state;
    /* 4x4x4000 column, eye inside at one end looking along it */
    vspec vs = {EC_I16, {4, 4, 4000}, {1, 1, 1}, {0, 0, 0}};
    float e[3] = {1.5f, 1.25f, 0.5f}, f[3] = {0.01f, 0.02f, 1.0f};
    ec_frame_stats fst[EC_N_METHODS];
    ec_camera cam;
    ec_settings st;
    img ref;
    scene s;
    ec_status rc;
    size_t p;
    scene_open(&s, ctx, &vs, 0, 1000, 0, 3, 3, 1);
    scene_tf(&s, tf_structured(ctx, 0, 1000));
    cam_set(&cam, e, f, 20.0f);
    /* step 1e-4 voxel: rays of 4000 mm would need 4e7 samples */
    settings_base(&st, 1e-4f, 1, 2);
    rc = ec_render_run(s.r, &cam, &st, NULL, NULL, NULL);
    assert_int_equal(rc, EC_EINVAL);
    /* ... but t_max bounds the ray: accepted, and the work bounded */
    st.t_max = 2.0f;
    run_both(&s, &cam, 1e-4f, 2.0f, 2, "step 1e-4 t_max 2");
    scene_tf(&s, tf_structured(ctx, 0, 1000));
    render_all(&s, &cam, &st, &ref, fst, "step 1e-4 t_max 2");
    {
        uint64_t per_ray = (uint64_t)(2.0 / 1e-4) + 2;
        if (fst[EC_BRUTE].samples > 9 * per_ray)
            fail_msg("step 1e-4 t_max 2: %llu samples for 9 rays",
                     (unsigned long long)fst[EC_BRUTE].samples);
        for (p = 0; p < 9; p++)
            if (ref.z[p] < INFINITY && ref.z[p] > 2.0f)
                fail_msg("pixel %zu: Z %g beyond t_max", p, (double)ref.z[p]);
    }
    img_free(&ref);
    scene_close(&s);

    /* step larger than the whole volume: one sample at most, at t = 0 when
     * the eye is inside */
    {
        static const float steps[] = {1e4f, 1e30f, 1e37f, FLT_MAX};
        size_t i;
        double uin[3] = {6.5, 5.5, 4.5}, uout[3] = {6.5, 5.5, -3.0};
        float ein[3], eout[3];
        world(&V16, uin, ein);
        world(&V16, uout, eout);
        scene_open(&s, ctx, &V16, 0, 1000, 4, 9, 9, 2);
        for (i = 0; i < sizeof steps / sizeof steps[0]; i++) {
            char what[96];
            const float fz[3] = {0.1f, 0.2f, 1.0f};
            cam_set(&cam, ein, fz, 90.0f);
            snprintf(what, sizeof what, "step %g inside", (double)steps[i]);
            run_both(&s, &cam, steps[i], 0.0f, 4, what);
            settings_base(&st, steps[i], 0, 4);
            scene_tf(&s, tf_opaque(ctx, s.vhi));
            render_all(&s, &cam, &st, &ref, NULL, what);
            for (p = 0; p < 81; p++)
                if (ref.z[p] != 0.0f || ref.rgba[4 * p + 3] != 1.0f)
                    fail_msg("%s: pixel %zu Z %g", what, p, (double)ref.z[p]);
            img_free(&ref);
            cam_set(&cam, eout, fz, 90.0f);
            snprintf(what, sizeof what, "step %g outside", (double)steps[i]);
            run_both(&s, &cam, steps[i], 0.0f, 4, what);
            render_all(&s, &cam, &st, &ref, NULL, what);
            for (p = 0; p < 81; p++)
                if (ref.z[p] != INFINITY)
                    fail_msg("%s: pixel %zu Z %g, want no sample", what, p,
                             (double)ref.z[p]);
            img_free(&ref);
        }
        scene_close(&s);
    }
    /* tiny step on a small volume, eye inside: accepted without t_max */
    {
        vspec t = {EC_U8, {4, 4, 4}, {1, 1, 1}, {0, 0, 0}};
        float e2[3] = {1.5f, 1.5f, 1.5f};
        scene_open(&s, ctx, &t, 0, 255, 0, 3, 3, 1);
        cam_set(&cam, e2, f, 60.0f);
        run_both(&s, &cam, 1e-4f, 0.0f, 2, "step 1e-4, 4^3 volume");
        scene_close(&s);
    }
}

/* Denormal step and t_max: frames are set up with denormals treated as
 * zero (x86 and ARM), so they read as 0 (the default step, no limit). */
static void test_denormal_settings(void **state)
{
#if EC_TEST_FPU
    ec_ctx *ctx = *state;
    double u[3] = {6.0, 5.0, -10.0};
    float e[3];
    const float f[3] = {0.02f, 0.05f, 1.0f};
    ec_camera cam;
    ec_settings st;
    img ref, m;
    scene s;
    world(&V16, u, e);
    scene_open(&s, ctx, &V16, 0, 1000, 4, 7, 5, 1);
    scene_tf(&s, tf_structured(ctx, 0, 1000));
    cam_set(&cam, e, f, 50.0f);
    settings_base(&st, 0.0f, 1, 2);
    render_all(&s, &cam, &st, &ref, NULL, "step 0");
    {
        int i, lit = 0;
        for (i = 0; i < 35; i++) lit += ref.rgba[4 * i + 3] > 0.0f;
        assert_true(lit > 0); /* so that a t_max of ~0 would show */
    }
    st.step = FLT_TRUE_MIN;
    render_all(&s, &cam, &st, &m, NULL, "denormal step");
    check_same(&ref, &m, "denormal step vs step 0", EC_BRUTE, EC_ISA_SCALAR);
    img_free(&m);
    st.step = 0.0f;
    st.t_max = 1e-40f;
    render_all(&s, &cam, &st, &m, NULL, "denormal t_max");
    check_same(&ref, &m, "denormal t_max vs none", EC_BRUTE, EC_ISA_SCALAR);
    img_free(&m);
    img_free(&ref);
    scene_close(&s);
#else
    (void)state;
    skip();
#endif
}

/* t_max far beyond every ray's length (t_max / step beyond 2^31) means no
 * limit: the image of t_max = 0. */
static void test_tmax_large(void **state)
{
    ec_ctx *ctx = *state;
    vspec vs = {EC_I16, {4, 4, 400}, {1, 1, 1}, {0, 0, 0}};
    float e[3] = {1.5f, 1.25f, 0.5f}, f[3] = {0.01f, 0.02f, 1.0f};
    ec_camera cam;
    ec_settings st;
    img ref, ref2;
    scene s;
    alarm(30); /* a few milliseconds of work: a slow frame is a hang */
    scene_open(&s, ctx, &vs, 0, 1000, 0, 3, 3, 1);
    scene_tf(&s, tf_structured(ctx, 0, 1000));
    cam_set(&cam, e, f, 20.0f);
    {
        static const float big[] = {1e7f, 1e10f, 1e30f, FLT_MAX};
        size_t i;
        settings_base(&st, 0.0f, 1, 2);
        render_all(&s, &cam, &st, &ref, NULL, "t_max 0");
        for (i = 0; i < sizeof big / sizeof big[0]; i++) {
            char what[64];
            st.t_max = big[i];
            snprintf(what, sizeof what, "t_max %g", (double)big[i]);
            render_all(&s, &cam, &st, &ref2, NULL, what);
            if (memcmp(ref.rgba, ref2.rgba, 9 * 16) != 0 ||
                memcmp(ref.z, ref2.z, 9 * 4) != 0)
                fail_msg("%s differs from no limit", what);
            img_free(&ref2);
        }
        img_free(&ref);
    }
    scene_close(&s);
}

/* ============================================ progressive_paper's rule */

/* alpha_0 = 2 atan(2 s tan(fov/2) / H) towards 0 (tiny fov, tall image,
 * and fovs whose tan(fov/2) flushes to 0) and towards pi (fov 179.9, large
 * ns, one-row image). */
static void test_paper_alpha0(void **state)
{
    ec_ctx *ctx = *state;
    static const struct {
        float fov;
        int32_t w, h, ns;
    } cases[] = {
        {1e-4f, 3, 8191, 64}, {1e-4f, 5, 2049, EC_NS_MAX},
        {1e-37f, 3, 65, 8}, {FLT_MIN, 5, 33, 4},
        {179.9f, 3, 1, EC_NS_MAX}, {179.9f, 2, 2, EC_NS_MAX},
        {179.9f, 9, 7, 512}};
    double u[3] = {6.0, 5.0, -10.0};
    float e[3];
    const float f[3] = {0, 0, 1};
    size_t i;
    world(&V16, u, e);
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        scene s;
        ec_camera cam;
        ec_settings st;
        img m;
        char what[128];
        scene_open(&s, ctx, &V16, 0, 1000, 4, cases[i].w, cases[i].h, 2);
        scene_tf(&s, tf_structured(ctx, 0, 1000));
        cam_set(&cam, e, f, cases[i].fov);
        settings_base(&st, 0.0f, 1, cases[i].ns);
        snprintf(what, sizeof what, "paper fov %g %dx%d ns %d",
                 (double)cases[i].fov, (int)cases[i].w, (int)cases[i].h,
                 (int)cases[i].ns);
        img_alloc(&m, cases[i].w, cases[i].h);
        render1(&s, &cam, &st, EC_PROGRESSIVE_PAPER, EC_ISA_SCALAR, &m, what);
        img_free(&m);
        /* and the lossless methods on the same scene */
        render_all(&s, &cam, &st, &m, NULL, what);
        img_free(&m);
        scene_close(&s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_limits_volume, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_limits_pyramid_tf, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_limits_render, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_fov_extremes, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_image_shapes, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_eye_positions, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_volume_shapes, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_scalar_extremes, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_denormals, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_tf_transparent, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_opacity_and_ert, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_tf_opaque_shaded, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_shininess_extremes, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_step_extremes, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_tmax_large, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_denormal_settings, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_denormal_sphere, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_flt_min_tininess, setup_alarm_ctx, teardown_alarm_ctx),
        cmocka_unit_test_setup_teardown(test_paper_alpha0, setup_alarm_ctx, teardown_alarm_ctx),
    };
    int32_t isa;
    for (isa = EC_ISA_SCALAR; isa <= EC_ISA_NEON; isa++)
        if (ec_isa_supported(isa)) g_isa[g_nisa++] = isa;
    return cmocka_run_group_tests(tests, NULL, NULL);
}
