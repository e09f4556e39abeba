/* SPDX-License-Identifier: MIT */
/*
 * The speed/accuracy settings: nearest interpolation (hand-computed values
 * on a 3x3x3 volume), double precision (equal to float where float is
 * exact, within a derived bound where it is not), max_level previews (the
 * level callback's buffers), the depth-only and alpha-only renders (bitwise
 * the full render's Z and A, with fewer samples for depth), and the
 * classification being redone only when the TF or the zero set changes.
 * That every method stays bitwise equal to brute force under these settings
 * is checked on random cases by test_lossless.
 */
#include "ec_test.h"
#include <float.h>


static ec_volume *mk_f32(ec_ctx *ctx, int32_t nx, int32_t ny, int32_t nz,
                         const float *vals)
{
    ec_volume_desc d;
    ec_volume *v = NULL;
    ec_volume_desc_init(&d);
    d.nx = nx;
    d.ny = ny;
    d.nz = nz;
    d.type = EC_F32;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    d.data = vals;
    assert_int_equal(ec_volume_create(ctx, &d, &v), EC_OK);
    return v;
}

typedef struct scene {
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
    ec_render *r;
} scene;

static void scene_free(scene *s)
{
    ec_render_destroy(s->r);
    ec_tf_destroy(s->tf);
    ec_pyramid_destroy(s->pyr);
    ec_volume_destroy(s->vol);
}

static ec_render *mk_render(ec_ctx *ctx, const ec_pyramid *pyr,
                            const ec_tf *tf, int32_t w, int32_t h,
                            uint32_t outputs)
{
    ec_render_desc rd;
    ec_render *r = NULL;
    ec_render_desc_init(&rd);
    rd.width = w;
    rd.height = h;
    rd.outputs = outputs;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    return r;
}

static void run_ok(ec_render *r, const ec_camera *cam, const ec_settings *st,
                   ec_frame_stats *fs)
{
    ec_status s;
    if (fs) {
        memset(fs, 0, sizeof *fs);
        fs->struct_size = sizeof *fs;
    }
    s = ec_render_run(r, cam, st, NULL, NULL, fs);
    if (s != EC_OK) print_message("run: %s\n", ec_render_last_error(r));
    assert_int_equal(s, EC_OK);
}

/* ------------------------------------------------------------ nearest */

/* 3x3x3 volume, v(i,j,k) = i + 3j + 9k, unit spacing; TF of 27 entries
 * over [0, 26] (lookup x = v exactly, so each voxel value reads one
 * entry), entry m: opacity (m+1)/64, colour (m/32, 1 - m/32, 1/2); l_ref
 * = dt = 0.5 so the corrected table equals the raw one. One pixel looking
 * along +x from (0, 0.5, 1.5): samples at u = (0.5 k, 0.5, 1.5), k = 0..4.
 * Nearest voxel, ties up: x 0, 0.5, 1, 1.5, 2 -> 0, 1, 1, 2, 2; y 0.5 ->
 * 1; z 1.5 -> 2: values 21, 22, 22, 23, 23. */
static void nearest_scene(ec_ctx *ctx, scene *s, float vals[27],
                          float table[27 * 4], ec_camera *cam)
{
    int32_t i, j, k, m;
    for (k = 0; k < 3; k++)
        for (j = 0; j < 3; j++)
            for (i = 0; i < 3; i++)
                vals[i + 3 * j + 9 * k] = (float)(i + 3 * j + 9 * k);
    for (m = 0; m < 27; m++) {
        table[4 * m + 0] = (float)m / 32.0f;
        table[4 * m + 1] = 1.0f - (float)m / 32.0f;
        table[4 * m + 2] = 0.5f;
        table[4 * m + 3] = (float)(m + 1) / 64.0f;
    }
    s->vol = mk_f32(ctx, 3, 3, 3, vals);
    assert_int_equal(ec_pyramid_build(ctx, s->vol, 2, &s->pyr), EC_OK);
    assert_int_equal(ec_tf_create(ctx, table, 27, 0.0f, 26.0f, 0.5f, &s->tf),
                     EC_OK);
    s->r = mk_render(ctx, s->pyr, s->tf, 1, 1,
                     EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP);
    memset(cam, 0, sizeof *cam);
    cam->eye[0] = 0.0f;
    cam->eye[1] = 0.5f;
    cam->eye[2] = 1.5f;
    cam->forward[0] = 1.0f;
    cam->up[1] = 1.0f;
    cam->fov_deg = 90.0f;
}

static void test_nearest_values(void **state)
{
    ec_ctx *ctx = *state;
    static const int32_t seq[5] = {21, 22, 22, 23, 23};
    /* nearest voxel of each sample, by hand: (x, y, z) per sample */
    static const int32_t vox[5][3] = {{0, 1, 2}, {1, 1, 2}, {1, 1, 2},
                                      {2, 1, 2}, {2, 1, 2}};
    float vals[27], table[27 * 4], acc[4] = {0, 0, 0, 0};
    scene s;
    ec_camera cam;
    ec_settings st;
    ec_frame_stats fs;
    const float *o;
    int32_t q, m;
    nearest_scene(ctx, &s, vals, table, &cam);
    for (q = 0; q < 5; q++)
        assert_int_equal(seq[q], vox[q][0] + 3 * vox[q][1] + 9 * vox[q][2]);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    st.step = 0.5f;
    st.ert_eps = 0.0f;
    st.shade = 0;
    st.interp = EC_INTERP_NEAREST;
    /* SPEC 5 over the five hand-picked voxels, in float */
    for (q = 0; q < 5; q++) {
        const float *e = table + 4 * seq[q];
        float w = (1.0f - acc[3]) * e[3];
        acc[0] += w * e[0];
        acc[1] += w * e[1];
        acc[2] += w * e[2];
        acc[3] += w;
    }
    for (m = 0; m <= EC_PROGRESSIVE; m++) {
        st.method = m;
        run_ok(s.r, &cam, &st, &fs);
        o = ec_render_output(s.r, EC_OUT_RGBA);
        assert_memory_equal(o, acc, sizeof acc);
        assert_true(ec_render_output(s.r, EC_OUT_DEPTH)[0] == 0.0f);
    }
    st.method = EC_BRUTE;
    run_ok(s.r, &cam, &st, &fs);
    assert_int_equal(fs.samples, 5);

    /* trilinear reads other values (21.5, 22, ...) here: not the same */
    st.interp = EC_INTERP_TRILINEAR;
    run_ok(s.r, &cam, &st, NULL);
    assert_memory_not_equal(ec_render_output(s.r, EC_OUT_RGBA), acc,
                            sizeof acc);

    /* shading with the voxel-lattice gradient: at voxel (i, 1, 2),
     * g = ((v(i+1) - v(i-1)) / 2 clamped, (v(j=2) - v(j=0)) / 2,
     * (v(k=2) - v(k=1)) / 2) = (gx, 3, 4.5) with gx 0.5, 1, 0.5 for
     * i = 0, 1, 2; d = +x, so c = gx / |g|. shininess 1: spec = ks c. */
    {
        static const float gx[5] = {0.5f, 1.0f, 1.0f, 0.5f, 0.5f};
        float ref[4] = {0, 0, 0, 0};
        st.interp = EC_INTERP_NEAREST;
        st.shade = 1;
        st.shininess = 1.0f;
        for (q = 0; q < 5; q++) {
            const float *e = table + 4 * seq[q];
            float g[3] = {gx[q], 3.0f, 4.5f}, rgb[3], w, c, gl;
            int a;
            gl = sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
            c = fabsf(g[0] * 1.0f + g[1] * 0.0f + g[2] * 0.0f) / gl;
            for (a = 0; a < 3; a++)
                rgb[a] = e[a] * (st.ka + st.kd * c) + st.ks * c;
            w = (1.0f - ref[3]) * e[3];
            for (a = 0; a < 3; a++) ref[a] += w * rgb[a];
            ref[3] += w;
        }
        for (m = 0; m <= EC_PROGRESSIVE; m++) {
            st.method = m;
            run_ok(s.r, &cam, &st, NULL);
            assert_memory_equal(ec_render_output(s.r, EC_OUT_RGBA), ref,
                                sizeof ref);
        }
    }
    scene_free(&s);
}

/* ------------------------------------------------------------ double */

/* Constant volume (every voxel 22) of 4 voxels along x, one pixel along
 * +x from x = 0: samples at t = k dt, all reading entry 22 exactly
 * (lookup weight 0) in float and in double, shading off, no early
 * termination. Returns the number of samples. */
static uint64_t const_ray(ec_ctx *ctx, float alpha, const float rgb[3],
                          int32_t precision, float out[4])
{
    float vals[4 * 2 * 2], table[27 * 4];
    scene s;
    ec_camera cam;
    ec_settings st;
    ec_frame_stats fs;
    int32_t i;
    for (i = 0; i < 16; i++) vals[i] = 22.0f;
    memset(table, 0, sizeof table);
    table[4 * 22 + 0] = rgb[0];
    table[4 * 22 + 1] = rgb[1];
    table[4 * 22 + 2] = rgb[2];
    table[4 * 22 + 3] = alpha;
    s.vol = mk_f32(ctx, 4, 2, 2, vals);
    assert_int_equal(ec_pyramid_build(ctx, s.vol, 2, &s.pyr), EC_OK);
    assert_int_equal(ec_tf_create(ctx, table, 27, 0.0f, 26.0f, 0.25f, &s.tf),
                     EC_OK);
    s.r = mk_render(ctx, s.pyr, s.tf, 1, 1, EC_OUT_RGBA);
    memset(&cam, 0, sizeof cam);
    cam.eye[1] = 0.5f;
    cam.eye[2] = 0.5f;
    cam.forward[0] = 1.0f;
    cam.up[1] = 1.0f;
    cam.fov_deg = 90.0f;
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    st.step = 0.25f;        /* = l_ref: the corrected table is the raw one */
    st.ert_eps = 0.0f;
    st.shade = 0;
    st.precision = precision;
    run_ok(s.r, &cam, &st, &fs);
    memcpy(out, ec_render_output(s.r, EC_OUT_RGBA), 16);
    scene_free(&s);
    return fs.samples;
}

static void test_double_exact(void **state)
{
    /* alpha 1/2, dyadic colour: A_k = 1 - 2^-k and C = rgb A_k are exact
     * in float for k < 24, so float and double give the same bits */
    static const float rgb[3] = {1.0f, 0.5f, 0.25f};
    float f[4], d[4], a = 0.0f;
    uint64_t n = const_ray(*state, 0.5f, rgb, EC_PRECISION_FLOAT, f), k;
    assert_int_equal(n, 13);      /* u = 0, 0.25, ..., 3 */
    assert_int_equal(const_ray(*state, 0.5f, rgb, EC_PRECISION_DOUBLE, d), n);
    for (k = 0; k < n; k++) a += (1.0f - a) * 0.5f;
    assert_true(f[3] == a && a == 1.0f - ldexpf(1.0f, -(int)n));
    assert_true(f[1] == 0.5f * a);
    assert_memory_equal(f, d, sizeof f);
}

/* With an inexact alpha the two differ, by at most the float rounding of
 * the compositing recurrence. With u = 2^-24 and every quantity in [0, 1]
 * each float operation errs by at most u; the error e of A obeys
 * |e'| <= (1 - alpha)|e| + 3u (1 - A, (1-A) alpha, A + w), so
 * |e_n| <= 3 n u; the weight w errs by alpha |e| + 2u and C by at most
 * |E'| <= |E| + alpha |e| + 4u, so |E_n| <= 4 n u + 1.5 alpha n (n-1) u.
 * Double's own error (about 2^-50 n) and its final rounding to float
 * (u) are added. */
static void test_double_bound(void **state)
{
    static const float rgb[3] = {0.7f, 0.9f, 0.3f};
    const double u = ldexp(1.0, -24);
    float f[4], d[4];
    uint64_t n = const_ray(*state, 0.3f, rgb, EC_PRECISION_FLOAT, f);
    double nn = (double)n, ba, bc;
    int c, differ = 0;
    assert_int_equal(const_ray(*state, 0.3f, rgb, EC_PRECISION_DOUBLE, d), n);
    ba = 3.0 * nn * u + u + nn * ldexp(1.0, -50);
    bc = 4.0 * nn * u + 1.5 * 0.3 * nn * (nn - 1.0) * u + u +
         nn * ldexp(1.0, -50);
    assert_true(fabs((double)f[3] - (double)d[3]) <= ba);
    for (c = 0; c < 3; c++)
        assert_true(fabs((double)f[c] - (double)d[c]) <= bc);
    for (c = 0; c < 4; c++) differ |= f[c] != d[c];
    /* the double path really runs in double here */
    assert_true(differ);
    /* the exact value 1 - 0.7^n (alpha as stored, 0.3f) is closer to
     * double's A than the bound */
    {
        double ex = 1.0 - pow(1.0 - (double)0.3f, nn);
        assert_true(fabs((double)d[3] - ex) <= u);
    }
}

/* --------------------------------------------- a scene with structure */

/* 24^3 f32 volume: two blobs in an empty box (a lumen with walls), the
 * camera inside looking at them. */
static void blob_scene(ec_ctx *ctx, scene *s, float *vals, int32_t leaf)
{
    const int32_t n = 24;
    int32_t i, j, k;
    static const float nodes[5 * 4] = {0.0f, 0, 0, 0, 0,      30.0f, 0, 0, 0, 0,
                                       60.0f, 1.0f, 0.6f, 0.4f, 0.3f,
                                       100.0f, 1.0f, 0.9f, 0.8f, 0.9f};
    for (k = 0; k < n; k++)
        for (j = 0; j < n; j++)
            for (i = 0; i < n; i++) {
                double a = (i - 7.0) * (i - 7.0) + (j - 12.0) * (j - 12.0) +
                           (k - 16.0) * (k - 16.0);
                double b = (i - 17.0) * (i - 17.0) + (j - 9.0) * (j - 9.0) +
                           (k - 14.0) * (k - 14.0);
                double v = 100.0 * exp(-a / 18.0) + 80.0 * exp(-b / 8.0);
                if (i == 0 || j == 0 || k == n - 1) v = 90.0; /* walls */
                vals[i + n * (j + n * k)] = (float)v;
            }
    s->vol = mk_f32(ctx, n, n, n, vals);
    assert_int_equal(ec_pyramid_build(ctx, s->vol, leaf, &s->pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 4, 512, 0.0f, &s->tf),
                     EC_OK);
    s->r = NULL;
}

static void blob_camera(ec_camera *cam)
{
    memset(cam, 0, sizeof *cam);
    cam->eye[0] = 12.3f;
    cam->eye[1] = 11.7f;
    cam->eye[2] = 2.2f;
    cam->forward[0] = -0.05f;
    cam->forward[1] = 0.03f;
    cam->forward[2] = 1.0f;
    cam->up[1] = 1.0f;
    cam->fov_deg = 80.0f;
}

/* depth-only and alpha-only renders against the full render */
static void test_only_depth_alpha(void **state)
{
    ec_ctx *ctx = *state;
    enum { W = 29, H = 23 };
    static float vals[24 * 24 * 24];
    static const int32_t interps[2] = {EC_INTERP_TRILINEAR, EC_INTERP_NEAREST};
    static const int32_t precs[2] = {EC_PRECISION_FLOAT, EC_PRECISION_DOUBLE};
    scene s;
    ec_render *full, *zonly, *aonly, *both;
    ec_camera cam;
    ec_settings st;
    float *A = malloc(W * H * 4), *Z = malloc(W * H * 4);
    int32_t m, q, ii, pp, sh;
    size_t p;
    assert_non_null(A);
    assert_non_null(Z);
    blob_scene(ctx, &s, vals, 4);
    blob_camera(&cam);
    full = mk_render(ctx, s.pyr, s.tf, W, H, EC_OUT_RGBA | EC_OUT_DEPTH);
    zonly = mk_render(ctx, s.pyr, s.tf, W, H, EC_OUT_DEPTH);
    aonly = mk_render(ctx, s.pyr, s.tf, W, H, EC_OUT_ALPHA);
    both = mk_render(ctx, s.pyr, s.tf, W, H, EC_OUT_ALPHA | EC_OUT_RGBA);
    assert_null(ec_render_output(zonly, EC_OUT_RGBA));
    assert_null(ec_render_output(aonly, EC_OUT_RGBA));
    assert_null(ec_render_output(aonly, EC_OUT_DEPTH));
    assert_null(ec_render_output(full, EC_OUT_ALPHA));
    ec_settings_init(&st);
    for (ii = 0; ii < 2; ii++)
        for (pp = 0; pp < 2; pp++)
            for (sh = 0; sh < 2; sh++)
                for (m = 0; m <= EC_PROGRESSIVE; m++) {
                    ec_frame_stats ff, fz, fa, fb;
                    const float *rgba, *z;
                    uint64_t hits = 0;
                    st.method = m;
                    st.interp = interps[ii];
                    st.precision = precs[pp];
                    st.shade = sh;
                    st.ns = 4;
                    run_ok(full, &cam, &st, &ff);
                    rgba = ec_render_output(full, EC_OUT_RGBA);
                    z = ec_render_output(full, EC_OUT_DEPTH);
                    for (p = 0; p < (size_t)W * H; p++) {
                        A[p] = rgba[4 * p + 3];
                        Z[p] = z[p];
                        hits += isfinite(z[p]) != 0;
                    }
                    assert_true(hits > W * H / 2 && hits < (uint64_t)W * H);
                    run_ok(zonly, &cam, &st, &fz);
                    assert_memory_equal(ec_render_output(zonly, EC_OUT_DEPTH),
                                        Z, W * H * 4);
                    /* every hit ray stops at its first non-empty sample */
                    assert_true(fz.samples < ff.samples);
                    if (m == EC_BRUTE) {
                        /* brute: all samples before the hit plus the hit */
                        assert_int_equal(fz.skipped, 0);
                    }
                    run_ok(aonly, &cam, &st, &fa);
                    assert_memory_equal(ec_render_output(aonly, EC_OUT_ALPHA),
                                        A, W * H * 4);
                    assert_int_equal(fa.samples, ff.samples);
                    run_ok(both, &cam, &st, &fb);
                    assert_memory_equal(ec_render_output(both, EC_OUT_ALPHA),
                                        A, W * H * 4);
                    assert_memory_equal(ec_render_output(both, EC_OUT_RGBA),
                                        rgba, W * H * 16);
                }
    /* depth-only equals for every method (a lossless comparison of Z) */
    st.interp = EC_INTERP_TRILINEAR;
    st.precision = EC_PRECISION_FLOAT;
    st.method = EC_BRUTE;
    run_ok(zonly, &cam, &st, NULL);
    memcpy(Z, ec_render_output(zonly, EC_OUT_DEPTH), W * H * 4);
    for (q = EC_BLOCK; q <= EC_PROGRESSIVE; q++) {
        if (q == EC_PROGRESSIVE_PAPER) continue;
        st.method = q;
        run_ok(zonly, &cam, &st, NULL);
        assert_memory_equal(ec_render_output(zonly, EC_OUT_DEPTH), Z, W * H * 4);
    }
    ec_render_destroy(full);
    ec_render_destroy(zonly);
    ec_render_destroy(aonly);
    ec_render_destroy(both);
    scene_free(&s);
    free(A);
    free(Z);
}

/* --------------------------------------------------------- max_level */

typedef struct keep {
    int32_t want, calls, n_levels, interval;
    float *rgba, *z, *a;
    size_t np;
} keep;

static int32_t keep_level(void *user, const ec_level_info *info)
{
    keep *k = user;
    k->calls++;
    k->n_levels = info->n_levels;
    if (info->level == k->want) {
        k->interval = info->interval;
        memcpy(k->rgba, info->rgba, k->np * 16);
        memcpy(k->z, info->depth, k->np * 4);
        memcpy(k->a, info->alpha, k->np * 4);
    }
    return 0;
}

static void test_max_level(void **state)
{
    ec_ctx *ctx = *state;
    enum { W = 37, H = 30 };
    static float vals[24 * 24 * 24];
    scene s;
    ec_render *r, *rb;
    ec_camera cam;
    ec_settings st;
    keep k;
    int32_t mi, L, x, y;
    static const int32_t methods[2] = {EC_PROGRESSIVE, EC_PROGRESSIVE_PAPER};
    float *brute = malloc(W * H * 16);
    assert_non_null(brute);
    k.np = W * H;
    k.rgba = malloc(k.np * 16);
    k.z = malloc(k.np * 4);
    k.a = malloc(k.np * 4);
    assert_non_null(k.rgba);
    assert_non_null(k.z);
    assert_non_null(k.a);
    blob_scene(ctx, &s, vals, 4);
    blob_camera(&cam);
    r = mk_render(ctx, s.pyr, s.tf, W, H,
                  EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_ALPHA);
    rb = mk_render(ctx, s.pyr, s.tf, W, H, EC_OUT_RGBA);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    run_ok(rb, &cam, &st, NULL);
    memcpy(brute, ec_render_output(rb, EC_OUT_RGBA), W * H * 16);
    st.ns = 8;                  /* levels: intervals 8, 4, 2, 1 */
    for (mi = 0; mi < 2; mi++)
        for (L = 0; L <= 4; L++) {
            ec_frame_stats fs;
            int32_t want_levels = L < 3 ? L + 1 : 4, iv = 8 >> (want_levels - 1);
            st.method = methods[mi];
            st.max_level = L;
            /* with a callback: it is called for levels 0..L only */
            k.want = want_levels - 1;
            k.calls = 0;
            memset(&fs, 0, sizeof fs);
            fs.struct_size = sizeof fs;
            assert_int_equal(ec_render_run(r, &cam, &st, keep_level, &k, &fs),
                             EC_OK);
            assert_int_equal(k.calls, want_levels);
            assert_int_equal(k.n_levels, want_levels);
            assert_int_equal(k.interval, iv);
            assert_int_equal(fs.n_levels, want_levels);
            assert_int_equal(fs.levels[want_levels - 1].interval, iv);
            /* without: the buffers are the callback's of level L */
            run_ok(r, &cam, &st, &fs);
            assert_int_equal(fs.n_levels, want_levels);
            assert_memory_equal(ec_render_output(r, EC_OUT_RGBA), k.rgba,
                                k.np * 16);
            assert_memory_equal(ec_render_output(r, EC_OUT_DEPTH), k.z,
                                k.np * 4);
            assert_memory_equal(ec_render_output(r, EC_OUT_ALPHA), k.a,
                                k.np * 4);
            for (y = 0; y < H; y++)
                for (x = 0; x < W; x++) {
                    size_t i = (size_t)y * W + x;
                    size_t j = (size_t)(y - y % iv) * W + (size_t)(x - x % iv);
                    const float *o = ec_render_output(r, EC_OUT_RGBA);
                    assert_memory_equal(o + 4 * i, o + 4 * j, 16);
                    assert_true(ec_render_output(r, EC_OUT_ALPHA)[i] ==
                                o[4 * i + 3]);
                    /* the lossless method's cast pixels are final */
                    if (methods[mi] == EC_PROGRESSIVE)
                        assert_memory_equal(o + 4 * j, brute + 4 * j, 16);
                }
            if (want_levels == 4 && methods[mi] == EC_PROGRESSIVE)
                assert_memory_equal(ec_render_output(r, EC_OUT_RGBA), brute,
                                    k.np * 16);
        }
    /* ignored by single-level methods; below -1 is an error */
    st.method = EC_BRUTE;
    st.max_level = 0;
    run_ok(r, &cam, &st, NULL);
    assert_memory_equal(ec_render_output(r, EC_OUT_RGBA), brute, W * H * 16);
    st.max_level = -2;
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
    ec_render_destroy(r);
    ec_render_destroy(rb);
    scene_free(&s);
    free(k.rgba);
    free(k.z);
    free(k.a);
    free(brute);
}

/* ------------------------------------------------------ classification */

static double frame_classify_ms(ec_render *r, const ec_camera *cam,
                                const ec_settings *st)
{
    ec_frame_stats fs;
    run_ok(r, cam, st, &fs);
    return fs.classify_ms;
}

static void test_classify_once(void **state)
{
    ec_ctx *ctx = *state;
    static float vals[24 * 24 * 24];
    scene s;
    ec_camera cam;
    ec_settings st;
    ec_tf *tiny = NULL;
    /* entry opacity 1e-12 at 50..60 per l_ref = 1e4 mm: corrected for a
     * step dt it is 1 - (1 - 1e-12)^(dt/1e4) in double, about 2e-16 for
     * dt = 2 but exactly 0 for dt = 0.05 ((1 - 1e-12)^(5e-6) rounds to 1) */
    static const float nodes[5 * 5] = {0.0f, 0, 0, 0, 0,
                                       50.0f, 1, 1, 1, 1e-12f,
                                       60.0f, 1, 1, 1, 1e-12f,
                                       61.0f, 1, 1, 1, 0.5f,
                                       100.0f, 1, 1, 1, 0.9f};
    float ref[16 * 16 * 4];
    blob_scene(ctx, &s, vals, 4);
    blob_camera(&cam);
    s.r = mk_render(ctx, s.pyr, s.tf, 16, 16, EC_OUT_RGBA);
    ec_settings_init(&st);
    st.method = EC_PROGRESSIVE;
    assert_true(frame_classify_ms(s.r, &cam, &st) > 0.0);
    assert_true(frame_classify_ms(s.r, &cam, &st) == 0.0);
    cam.eye[2] += 1.0f;                   /* another camera: nothing to redo */
    assert_true(frame_classify_ms(s.r, &cam, &st) == 0.0);
    st.step = 0.3f;                       /* same zero set: not redone */
    assert_true(frame_classify_ms(s.r, &cam, &st) == 0.0);
    memcpy(ref, ec_render_output(s.r, EC_OUT_RGBA), sizeof ref);
    st.method = EC_BRUTE;
    run_ok(s.r, &cam, &st, NULL);
    assert_memory_equal(ec_render_output(s.r, EC_OUT_RGBA), ref, sizeof ref);
    st.method = EC_PROGRESSIVE;
    st.interp = EC_INTERP_NEAREST;        /* settings that keep the TF */
    st.precision = EC_PRECISION_DOUBLE;
    st.shade = 0;
    assert_true(frame_classify_ms(s.r, &cam, &st) == 0.0);
    assert_int_equal(ec_render_set_tf(s.r, s.tf), EC_OK);
    assert_true(frame_classify_ms(s.r, &cam, &st) > 0.0);
    assert_true(frame_classify_ms(s.r, &cam, &st) == 0.0);

    /* a step that changes the zero set is reclassified, and the images
     * stay those of brute force on either side */
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes, 5, 1024, 1e4f, &tiny),
                     EC_OK);
    assert_int_equal(ec_render_set_tf(s.r, tiny), EC_OK);
    st.step = 2.0f;
    assert_true(frame_classify_ms(s.r, &cam, &st) > 0.0);
    st.step = 0.05f;
    assert_true(frame_classify_ms(s.r, &cam, &st) > 0.0);
    memcpy(ref, ec_render_output(s.r, EC_OUT_RGBA), sizeof ref);
    st.method = EC_BRUTE;
    assert_true(frame_classify_ms(s.r, &cam, &st) == 0.0);
    assert_memory_equal(ec_render_output(s.r, EC_OUT_RGBA), ref, sizeof ref);
    ec_tf_destroy(tiny);
    scene_free(&s);
}

/* ------------------------------------------------------------- errors */

static void test_knob_errors(void **state)
{
    ec_ctx *ctx = *state;
    static float vals[24 * 24 * 24];
    scene s;
    ec_camera cam;
    ec_settings st;
    ec_render_desc rd;
    ec_render *bad = NULL;
    blob_scene(ctx, &s, vals, 4);
    blob_camera(&cam);
    s.r = mk_render(ctx, s.pyr, s.tf, 8, 8, EC_OUT_ALPHA);
    ec_settings_init(&st);
    st.interp = 2;
    assert_int_equal(ec_render_run(s.r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
    assert_non_null(strstr(ec_render_last_error(s.r), "interp"));
    st.interp = -1;
    assert_int_equal(ec_render_run(s.r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
    ec_settings_init(&st);
    st.precision = 2;
    assert_int_equal(ec_render_run(s.r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
    assert_non_null(strstr(ec_render_last_error(s.r), "precision"));
    ec_render_desc_init(&rd);
    rd.outputs = EC_OUT_ALPHA << 1;
    assert_int_equal(ec_render_create(ctx, s.pyr, &rd, &bad), EC_EINVAL);
    assert_null(bad);
    scene_free(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_nearest_values, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_double_exact, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_double_bound, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_only_depth_alpha, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_max_level, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_classify_once, setup_ctx, teardown_ctx),
        cmocka_unit_test_setup_teardown(test_knob_errors, setup_ctx, teardown_ctx),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
