/* SPDX-License-Identifier: MIT */
/*
 * Threads and progressive levels: the same image (RGBA, Z and S bitwise)
 * for 1, 2 and 7 threads, with and without a level callback; the level
 * callback's contract (levels in order, intervals Ns, Ns/2, ..., 1, rays
 * per level, preview fill of pixels not cast yet, statistics); cancelling
 * from the callback and rendering again; two renderers running at once on
 * one pyramid; the caller's floating-point control state restored; calls
 * on a renderer from its own callback or from a second thread while it
 * renders refused with EC_EBADSTATE. Also
 * built with -fsanitize=thread (make check-tsan): kept small.
 */
#include "ec_test.h"
#if EC_TEST_FPU
#define HAVE_CSR 1
#endif
#if EC_THREADS
#include <pthread.h>
#endif

#define W 29
#define H 23
#define NPX (W * H)

typedef struct fixture {
    ec_ctx *ctx;
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
} fixture;

typedef struct img {
    float rgba[NPX * 4], z[NPX], s[NPX];
} img;

/* A hollow shell with a tube through it, anisotropic spacing. */
static int setup_fixture(void **state)
{
    enum { NX = 26, NY = 22, NZ = 20 };
    static const float nodes[] = {
        0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        60.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        120.0f, 0.9f, 0.6f, 0.5f, 0.5f,
        255.0f, 1.0f, 1.0f, 1.0f, 1.0f};
    fixture *fx = calloc(1, sizeof *fx);
    uint8_t *v = malloc(NX * NY * NZ);
    ec_volume_desc d;
    int32_t i, j, k;
    if (!fx || !v) return -1;
    for (k = 0; k < NZ; k++)
        for (j = 0; j < NY; j++)
            for (i = 0; i < NX; i++) {
                double x = (i - 12.5) * 0.8, y = (j - 10.0) * 1.0, z = (k - 9.5) * 1.3;
                double r = sqrt(x * x + y * y + z * z), val = 10.0;
                if (fabs(r - 8.0) < 1.2) val = 200.0;
                if (fabs(y - 3.0) < 0.6 && fabs(z + 2.0) < 0.7) val = 230.0; /* tube along x */
                if (i == 5 && j == 7 && k == 12) val = 255.0;               /* one voxel */
                v[i + NX * (j + NY * k)] = (uint8_t)val;
            }
    if (ec_ctx_create(NULL, &fx->ctx) != EC_OK) return -1;
    ec_volume_desc_init(&d);
    d.nx = NX;
    d.ny = NY;
    d.nz = NZ;
    d.type = EC_U8;
    d.spacing[0] = 0.8f;
    d.spacing[1] = 1.0f;
    d.spacing[2] = 1.3f;
    d.origin[0] = -10.0f;
    d.origin[1] = -10.0f;
    d.origin[2] = -12.35f;
    d.data = v;
    if (ec_volume_create(fx->ctx, &d, &fx->vol) != EC_OK) return -1;
    free(v);
    if (ec_pyramid_build(fx->ctx, fx->vol, 4, &fx->pyr) != EC_OK) return -1;
    if (ec_tf_create_from_nodes(fx->ctx, nodes, 4, 0, 0.0f, &fx->tf) != EC_OK) return -1;
    *state = fx;
    return 0;
}

static int teardown_fixture(void **state)
{
    fixture *fx = *state;
    ec_tf_destroy(fx->tf);
    ec_pyramid_destroy(fx->pyr);
    ec_volume_destroy(fx->vol);
    ec_ctx_destroy(fx->ctx);
    free(fx);
    return 0;
}

static ec_render *mk_render(const fixture *fx, int32_t threads)
{
    ec_render_desc rd;
    ec_render *r = NULL;
    ec_render_desc_init(&rd);
    rd.width = W;
    rd.height = H;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
    rd.n_threads = threads;
    rd.methods = EC_METHODS_ALL;
    assert_int_equal(ec_render_create(fx->ctx, fx->pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, fx->tf), EC_OK);
    return r;
}

static void grab(const ec_render *r, img *o)
{
    memcpy(o->rgba, ec_render_output(r, EC_OUT_RGBA), sizeof o->rgba);
    memcpy(o->z, ec_render_output(r, EC_OUT_DEPTH), sizeof o->z);
    memcpy(o->s, ec_render_output(r, EC_OUT_SKIP), sizeof o->s);
}

static int img_eq(const img *a, const img *b)
{
    return memcmp(a->rgba, b->rgba, sizeof a->rgba) == 0 &&
           memcmp(a->z, b->z, sizeof a->z) == 0 && memcmp(a->s, b->s, sizeof a->s) == 0;
}

static void cam_inside(ec_camera *c)
{
    c->eye[0] = 0.3f; c->eye[1] = -0.2f; c->eye[2] = 0.1f;
    c->forward[0] = 1.0f; c->forward[1] = 0.2f; c->forward[2] = -0.1f;
    c->up[0] = 0.0f; c->up[1] = 0.0f; c->up[2] = 1.0f;
    c->fov_deg = 100.0f;
}

static void cam_outside(ec_camera *c)
{
    c->eye[0] = -30.0f; c->eye[1] = 5.0f; c->eye[2] = 20.0f;
    c->forward[0] = 1.0f; c->forward[1] = -0.15f; c->forward[2] = -0.7f;
    c->up[0] = 0.0f; c->up[1] = 1.0f; c->up[2] = 0.0f;
    c->fov_deg = 40.0f;
}

/* ------------------------------------------------------ level checking */

#define MAXLV EC_MAX_LEVELS

typedef struct cbstate {
    int32_t ns, n_levels_want, calls, cancel_at, bad;
    char why[256];
    uint64_t rays_sum;
    ec_level_stats st[MAXLV];
    img *snap;     /* one image per level, may be NULL */
#ifdef HAVE_CSR
    uint32_t csr;  /* caller's control word at the callback */
#endif
} cbstate;

static int32_t ceil_div(int32_t a, int32_t b) { return (a + b - 1) / b; }

static int32_t log2i(int32_t v)
{
    int32_t l = 0;
    while ((1 << l) < v) l++;
    return l;
}

static void cb_fail(cbstate *cs, const char *msg, int32_t a, int32_t b)
{
    if (!cs->bad) snprintf(cs->why, sizeof cs->why, "%s (%d, %d)", msg, (int)a, (int)b);
    cs->bad = 1;
}

static int32_t level_cb(void *user, const ec_level_info *info)
{
    cbstate *cs = user;
    int32_t l = cs->calls, s, x, y;
    uint64_t want_rays;
    cs->calls++;
#ifdef HAVE_CSR
    cs->csr = test_fpu_ctl();
#endif
    if (info->struct_size != sizeof(ec_level_info)) cb_fail(cs, "struct_size", (int32_t)info->struct_size, 0);
    if (info->level != l) cb_fail(cs, "level out of order", info->level, l);
    if (info->n_levels != cs->n_levels_want) cb_fail(cs, "n_levels", info->n_levels, cs->n_levels_want);
    if (info->width != W || info->height != H) cb_fail(cs, "size", info->width, info->height);
    if (l >= MAXLV) return 1;
    s = cs->ns >> l;
    if (info->interval != s) cb_fail(cs, "interval", info->interval, s);
    if (info->stats.level != l || info->stats.interval != s)
        cb_fail(cs, "stats level/interval", info->stats.level, info->stats.interval);
    if (!info->rgba || !info->depth || !info->skip) {
        cb_fail(cs, "missing buffer", l, 0);
        return 1;
    }
    want_rays = (uint64_t)ceil_div(W, s) * (uint64_t)ceil_div(H, s);
    if (l > 0) want_rays -= (uint64_t)ceil_div(W, 2 * s) * (uint64_t)ceil_div(H, 2 * s);
    if (info->stats.rays != want_rays) cb_fail(cs, "rays in level", (int32_t)info->stats.rays, (int32_t)want_rays);
    cs->rays_sum += info->stats.rays;
    cs->st[l] = info->stats;
    /* pixels not cast yet show the cast pixel at (x - x%s, y - y%s) */
    if (s > 1)
        for (y = 0; y < H; y++)
            for (x = 0; x < W; x++) {
                size_t i = (size_t)y * W + x, j = (size_t)(y - y % s) * W + (x - x % s);
                if (x % s == 0 && y % s == 0) continue;
                if (memcmp(info->rgba + 4 * i, info->rgba + 4 * j, 16) ||
                    memcmp(info->depth + i, info->depth + j, 4) ||
                    memcmp(info->skip + i, info->skip + j, 4))
                    cb_fail(cs, "preview pixel differs from its lattice pixel", x, y);
            }
    if (cs->snap) {
        memcpy(cs->snap[l].rgba, info->rgba, sizeof cs->snap[l].rgba);
        memcpy(cs->snap[l].z, info->depth, sizeof cs->snap[l].z);
        memcpy(cs->snap[l].s, info->skip, sizeof cs->snap[l].s);
    }
    return l == cs->cancel_at ? 1 : 0;
}

static void cb_init(cbstate *cs, int32_t ns, int32_t cancel_at, img *snap)
{
    memset(cs, 0, sizeof *cs);
    cs->ns = ns;
    cs->n_levels_want = log2i(ns) + 1;
    cs->cancel_at = cancel_at;
    cs->snap = snap;
}

/* --------------------------------------------------------------- tests */

static const int32_t thread_counts[3] = {1, 2, 7};

static void test_same_image_all_thread_counts(void **state)
{
    fixture *fx = *state;
    ec_render *rs[3];
    img *ref = malloc(sizeof *ref), *got = malloc(sizeof *got);
    img *snap = malloc(sizeof(img) * 4);
    int ti, ci, m, cb;
    assert_non_null(ref);
    assert_non_null(got);
    assert_non_null(snap);
    for (ti = 0; ti < 3; ti++) rs[ti] = mk_render(fx, thread_counts[ti]);
    for (ci = 0; ci < 2; ci++) {
        ec_camera cam;
        if (ci == 0) cam_inside(&cam); else cam_outside(&cam);
        for (m = EC_BRUTE; m < EC_N_METHODS; m++) {
            ec_settings st;
            ec_frame_stats fs0;
            ec_settings_init(&st);
            st.method = m;
            st.ns = 8;
            memset(&fs0, 0, sizeof fs0);
            fs0.struct_size = sizeof fs0;
            assert_int_equal(ec_render_run(rs[0], &cam, &st, NULL, NULL, &fs0), EC_OK);
            grab(rs[0], ref);
            assert_int_equal(fs0.rays, NPX);
            if (m == EC_BRUTE) {
                /* a meaningful scene: most rays hit, not all are opaque */
                int32_t p, hit = 0, part = 0;
                for (p = 0; p < NPX; p++) {
                    hit += isfinite(ref->z[p]) ? 1 : 0;
                    part += ref->rgba[4 * p + 3] > 0.0f && ref->rgba[4 * p + 3] < 0.99f;
                }
                if (hit < NPX / 3 || part == 0)
                    fail_msg("camera %d: %d of %d pixels hit, %d partial", ci, (int)hit,
                             (int)NPX, (int)part);
            }
            for (ti = 0; ti < 3; ti++)
                for (cb = 0; cb < 2; cb++) {
                    cbstate cs;
                    ec_frame_stats fs;
                    ec_status rc;
                    if (ti == 0 && cb == 0) continue;
                    cb_init(&cs, (m == EC_PROGRESSIVE || m == EC_PROGRESSIVE_PAPER) ? 8 : 1, -1,
                            snap);
                    memset(&fs, 0, sizeof fs);
                    fs.struct_size = sizeof fs;
                    rc = ec_render_run(rs[ti], &cam, &st, cb ? level_cb : NULL, &cs, &fs);
                    assert_int_equal(rc, EC_OK);
                    grab(rs[ti], got);
                    if (!img_eq(ref, got))
                        fail_msg("%s, camera %d: image with %d threads%s differs from 1 thread",
                                 ec_method_name(m), ci, (int)thread_counts[ti],
                                 cb ? " and a callback" : "");
                    /* statistics do not depend on how a level is split */
                    if (fs.rays != fs0.rays || fs.samples != fs0.samples ||
                        fs.skipped != fs0.skipped)
                        fail_msg("%s: stats with %d threads (%llu rays %llu samples %llu skipped)"
                                 " differ from 1 thread (%llu %llu %llu)",
                                 ec_method_name(m), (int)thread_counts[ti],
                                 (unsigned long long)fs.rays, (unsigned long long)fs.samples,
                                 (unsigned long long)fs.skipped, (unsigned long long)fs0.rays,
                                 (unsigned long long)fs0.samples, (unsigned long long)fs0.skipped);
                    if (cb) {
                        if (cs.bad) fail_msg("%s: level callback: %s", ec_method_name(m), cs.why);
                        if (m == EC_PROGRESSIVE || m == EC_PROGRESSIVE_PAPER) {
                            assert_int_equal(cs.calls, 4);
                        } else {
                            /* one level of interval 1 */
                            assert_true(cs.calls >= 1);
                        }
                        assert_int_equal(cs.rays_sum, NPX);
                    }
                }
        }
    }
    for (ti = 0; ti < 3; ti++) ec_render_destroy(rs[ti]);
    free(ref);
    free(got);
    free(snap);
}

/* The level callback's contract, for several Ns (also larger than the
 * image), and lattice pixels that never change after they are cast. */
static void test_levels(void **state)
{
    fixture *fx = *state;
    static const int32_t nss[6] = {1, 2, 4, 8, 16, 64};
    ec_render *r = mk_render(fx, 2);
    img *fin = malloc(sizeof *fin), *snap = malloc(sizeof(img) * 7);
    int ni, m, ci;
    assert_non_null(fin);
    assert_non_null(snap);
    for (ci = 0; ci < 2; ci++)
        for (m = EC_PROGRESSIVE_PAPER; m <= EC_PROGRESSIVE; m++)
            for (ni = 0; ni < 6; ni++) {
                ec_camera cam;
                ec_settings st;
                ec_frame_stats fs;
                cbstate cs;
                int32_t l, x, y;
                uint64_t ssum = 0;
                if (ci == 0) cam_inside(&cam); else cam_outside(&cam);
                ec_settings_init(&st);
                st.method = m;
                st.ns = nss[ni];
                cb_init(&cs, nss[ni], -1, snap);
                memset(&fs, 0, sizeof fs);
                fs.struct_size = sizeof fs;
                assert_int_equal(ec_render_run(r, &cam, &st, level_cb, &cs, &fs), EC_OK);
                if (cs.bad) fail_msg("%s ns %d: %s", ec_method_name(m), (int)nss[ni], cs.why);
                assert_int_equal(cs.calls, cs.n_levels_want);
                assert_int_equal(cs.rays_sum, NPX);
                assert_int_equal(fs.n_levels, cs.n_levels_want);
                assert_int_equal(fs.rays, NPX);
                for (l = 0; l < fs.n_levels; l++) {
                    assert_int_equal(fs.levels[l].level, l);
                    assert_int_equal(fs.levels[l].interval, nss[ni] >> l);
                    assert_int_equal(fs.levels[l].rays, cs.st[l].rays);
                    assert_int_equal(fs.levels[l].samples, cs.st[l].samples);
                    assert_int_equal(fs.levels[l].skipped, cs.st[l].skipped);
                    ssum += fs.levels[l].samples;
                }
                assert_int_equal(ssum, fs.samples);
                grab(r, fin);
                /* the last level's image is the final image */
                assert_true(img_eq(&snap[fs.n_levels - 1], fin));
                /* a pixel cast at level l keeps its value */
                for (l = 0; l < fs.n_levels; l++) {
                    int32_t s = nss[ni] >> l;
                    for (y = 0; y < H; y += s)
                        for (x = 0; x < W; x += s) {
                            size_t i = (size_t)y * W + x;
                            if (memcmp(snap[l].rgba + 4 * i, fin->rgba + 4 * i, 16) ||
                                memcmp(snap[l].z + i, fin->z + i, 4) ||
                                memcmp(snap[l].s + i, fin->s + i, 4))
                                fail_msg("%s ns %d: pixel (%d,%d) cast at level %d changed later",
                                         ec_method_name(m), (int)nss[ni], (int)x, (int)y, (int)l);
                        }
                }
            }
    ec_render_destroy(r);
    free(fin);
    free(snap);
}

static void test_cancel(void **state)
{
    fixture *fx = *state;
    int ti, ca, m;
    img *ref = malloc(sizeof *ref), *got = malloc(sizeof *got), *snap = malloc(sizeof(img) * 4);
    assert_non_null(ref);
    assert_non_null(got);
    assert_non_null(snap);
    for (m = EC_PROGRESSIVE_PAPER; m <= EC_PROGRESSIVE; m++)
        for (ti = 0; ti < 3; ti++)
            for (ca = 0; ca <= 1; ca++) {
                ec_camera cam;
                ec_settings st;
                cbstate cs;
                ec_render *r = mk_render(fx, thread_counts[ti]), *fresh;
                ec_status rc;
                cam_inside(&cam);
                ec_settings_init(&st);
                st.method = m;
                st.ns = 8;
                /* a first full frame, so that the cancelled one is not the
                 * renderer's first */
                assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
                cam.eye[1] += 1.5f;
                cam.forward[2] = 0.3f;
                cb_init(&cs, 8, ca, snap);
                rc = ec_render_run(r, &cam, &st, level_cb, &cs, NULL);
                assert_int_equal(rc, EC_ECANCELLED);
                assert_int_equal(cs.calls, ca + 1);
                if (cs.bad) fail_msg("cancel: %s", cs.why);
                /* the buffers hold the levels done so far */
                grab(r, got);
                if (!img_eq(got, &snap[ca]))
                    fail_msg("%s, %d threads: buffers after cancelling at level %d differ from"
                             " the level image", ec_method_name(m), (int)thread_counts[ti], ca);
                /* a full render on the same renderer equals a fresh one */
                assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
                grab(r, got);
                fresh = mk_render(fx, thread_counts[ti]);
                assert_int_equal(ec_render_run(fresh, &cam, &st, NULL, NULL, NULL), EC_OK);
                grab(fresh, ref);
                if (!img_eq(got, ref))
                    fail_msg("%s, %d threads: render after a cancelled one differs from a fresh"
                             " renderer's", ec_method_name(m), (int)thread_counts[ti]);
                ec_render_destroy(fresh);
                /* and a cancelled renderer may be destroyed right away */
                cb_init(&cs, 8, 0, NULL);
                assert_int_equal(ec_render_run(r, &cam, &st, level_cb, &cs, NULL), EC_ECANCELLED);
                ec_render_destroy(r);
            }
    free(ref);
    free(got);
    free(snap);
}

/* Renderers are created and destroyed without running, repeatedly. */
static void test_pool_lifecycle(void **state)
{
    fixture *fx = *state;
    int i;
    for (i = 0; i < 6; i++) {
        ec_render *r = mk_render(fx, thread_counts[i % 3] + i);
        ec_render_destroy(r);
    }
}

#ifdef HAVE_CSR
/* The caller's floating-point control register (MXCSR, FPCR or FPSCR) is
 * the same after every kind of return, and the level callback runs with
 * the caller's floating-point state. */
static void test_fp_state_restored(void **state)
{
    fixture *fx = *state;
    ec_render *r = mk_render(fx, 2);
    ec_camera cam, bad;
    ec_settings st;
    cbstate cs;
    uint32_t before = test_fpu_ctl();
    cam_inside(&cam);
    ec_settings_init(&st);
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    assert_int_equal(test_fpu_ctl(), before);
    cb_init(&cs, st.ns, 1, NULL);
    assert_int_equal(ec_render_run(r, &cam, &st, level_cb, &cs, NULL), EC_ECANCELLED);
    assert_int_equal(test_fpu_ctl(), before);
    bad = cam;
    bad.fov_deg = 0.0f;
    assert_int_not_equal(ec_render_run(r, &bad, &st, NULL, NULL, NULL), EC_OK);
    assert_int_equal(test_fpu_ctl(), before);
    cb_init(&cs, st.ns, -1, NULL);
    assert_int_equal(ec_render_run(r, &cam, &st, level_cb, &cs, NULL), EC_OK);
    assert_int_equal(test_fpu_ctl(), before);
    assert_int_equal(cs.calls, 3);
    if (cs.csr != before)
        fail_msg("the level callback ran with FP control 0x%x, the caller's is 0x%x",
                 (unsigned)cs.csr, (unsigned)before);
    ec_render_destroy(r);
}
#endif

/* Denormal voxel values: the image must not depend on which thread casts
 * a ray (the floating-point mode of every rendering thread must agree). */
static void test_denormals(void **state)
{
    fixture *fx = *state;
    enum { N = 12 };
    float *v = malloc(sizeof(float) * N * N * N);
    static const float tab[8] = {1, 1, 1, 0, 1, 0.5f, 0.25f, 1};
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *rs[3];
    img *ref = malloc(sizeof *ref), *got = malloc(sizeof *got);
    int32_t i, ti, m;
    assert_non_null(v);
    assert_non_null(ref);
    assert_non_null(got);
    for (i = 0; i < N * N * N; i++) {
        uint32_t h = (uint32_t)i * 2654435761u;
        static const float vals[6] = {0.0f, 1e-41f, 3e-40f, 1e-39f, 1.2e-38f, 1e-38f};
        v[i] = vals[(h >> 20) % 6];
    }
    ec_volume_desc_init(&d);
    d.nx = d.ny = d.nz = N;
    d.type = EC_F32;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    d.data = v;
    assert_int_equal(ec_volume_create(fx->ctx, &d, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(fx->ctx, vol, 2, &pyr), EC_OK);
    /* opacity rises from 0 at 0 to 1 at 1e-36 */
    assert_int_equal(ec_tf_create(fx->ctx, tab, 2, 0.0f, 1e-36f, 0.0f, &tf), EC_OK);
    for (ti = 0; ti < 3; ti++) {
        ec_render_desc rd;
        rs[ti] = NULL;
        ec_render_desc_init(&rd);
        rd.width = W;
        rd.height = H;
        rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
        rd.n_threads = thread_counts[ti];
        rd.methods = EC_METHODS_ALL;
        assert_int_equal(ec_render_create(fx->ctx, pyr, &rd, &rs[ti]), EC_OK);
        assert_int_equal(ec_render_set_tf(rs[ti], tf), EC_OK);
    }
    for (m = EC_BRUTE; m < EC_N_METHODS; m++) {
        ec_camera cam = {{5.5f, 5.2f, -6.0f}, {0.05f, 0.02f, 1.0f}, {0, 1, 0}, 60.0f};
        ec_settings st;
        ec_settings_init(&st);
        st.method = m;
        st.shade = 1;
        for (ti = 0; ti < 3; ti++) {
            assert_int_equal(ec_render_run(rs[ti], &cam, &st, NULL, NULL, NULL), EC_OK);
            if (ti == 0) {
                if (m == EC_BRUTE) grab(rs[0], ref);
                grab(rs[0], got);
            } else {
                grab(rs[ti], got);
            }
            if (m == EC_PROGRESSIVE_PAPER) continue;
            if (memcmp(got->rgba, ref->rgba, sizeof got->rgba) || memcmp(got->z, ref->z, sizeof got->z))
                fail_msg("denormal volume: %s with %d threads differs from brute with 1 thread",
                         ec_method_name(m), (int)thread_counts[ti]);
        }
    }
    for (ti = 0; ti < 3; ti++) ec_render_destroy(rs[ti]);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    free(v);
    free(ref);
    free(got);
}

#if EC_THREADS
typedef struct job {
    ec_render *r;
    ec_camera cam[3];
    int32_t method[3];
    img out[3];
    ec_status rc;
} job;

static void *job_main(void *arg)
{
    job *j = arg;
    int rep, k;
    j->rc = EC_OK;
    for (rep = 0; rep < 3; rep++)
        for (k = 0; k < 3; k++) {
            ec_settings st;
            ec_status rc;
            ec_settings_init(&st);
            st.method = j->method[k];
            rc = ec_render_run(j->r, &j->cam[k], &st, NULL, NULL, NULL);
            if (rc != EC_OK) j->rc = rc;
            if (rep == 2) grab(j->r, &j->out[k]);
        }
    return NULL;
}

/* Two renderers on one pyramid and TF, run at once from two threads;
 * with shared set, both use one shared classification (ec_class). */
static void concurrent_renderers(fixture *fx, int shared)
{
    job *jobs = calloc(2, sizeof(job));
    pthread_t th[2];
    img *ref = malloc(sizeof *ref);
    ec_class *cl = NULL;
    int i, k;
    assert_non_null(jobs);
    assert_non_null(ref);
    if (shared)
        assert_int_equal(ec_class_create(fx->ctx, fx->pyr, fx->tf, 0.0f,
                                         EC_METHODS_ALL, &cl), EC_OK);
    for (i = 0; i < 2; i++) {
        jobs[i].r = mk_render(fx, i + 1);
        if (shared) assert_int_equal(ec_render_set_class(jobs[i].r, cl), EC_OK);
        cam_inside(&jobs[i].cam[0]);
        cam_outside(&jobs[i].cam[1]);
        cam_inside(&jobs[i].cam[2]);
        jobs[i].method[0] = i == 0 ? EC_PROGRESSIVE : EC_BLOCK;
        jobs[i].method[1] = i == 0 ? EC_IDEAL : EC_PROGRESSIVE;
        jobs[i].method[2] = i == 0 ? EC_BLOCK : EC_DISTANCE;
    }
    for (i = 0; i < 2; i++) assert_int_equal(pthread_create(&th[i], NULL, job_main, &jobs[i]), 0);
    for (i = 0; i < 2; i++) assert_int_equal(pthread_join(th[i], NULL), 0);
    for (i = 0; i < 2; i++) {
        assert_int_equal(jobs[i].rc, EC_OK);
        for (k = 0; k < 3; k++) {
            /* sequential brute reference */
            ec_settings st;
            ec_settings_init(&st);
            st.method = EC_BRUTE;
            assert_int_equal(ec_render_run(jobs[0].r, &jobs[i].cam[k], &st, NULL, NULL, NULL), EC_OK);
            grab(jobs[0].r, ref);
            if (memcmp(ref->rgba, jobs[i].out[k].rgba, sizeof ref->rgba) ||
                memcmp(ref->z, jobs[i].out[k].z, sizeof ref->z))
                fail_msg("concurrent renderer %d, frame %d (%s) differs from brute", i, k,
                         ec_method_name(jobs[i].method[k]));
        }
    }
    for (i = 0; i < 2; i++) ec_render_destroy(jobs[i].r);
    assert_int_equal(ec_class_destroy(cl), EC_OK);
    free(jobs);
    free(ref);
}

static void test_concurrent_renderers(void **state)
{
    concurrent_renderers(*state, 0);
    concurrent_renderers(*state, 1);
}
#endif

/* Calls on a renderer from inside its own level callback: each is refused
 * with EC_EBADSTATE and changes nothing (the frame finishes with brute's
 * image); the const getters work; after the frame the same calls work. */
typedef struct reenter {
    ec_render *r;
    const ec_tf *tf;
    const ec_camera *cam;
    int calls;
    ec_status run, set_tf, destroy;
    int output_ok;
} reenter;

static int32_t reenter_cb(void *user, const ec_level_info *info)
{
    reenter *re = user;
    (void)info;
    re->calls++;
    re->run = ec_render_run(re->r, re->cam, NULL, NULL, NULL, NULL);
    re->set_tf = ec_render_set_tf(re->r, re->tf);
    re->destroy = ec_render_destroy(re->r);
    re->output_ok = ec_render_output(re->r, EC_OUT_RGBA) == info->rgba &&
                    ec_render_last_error(re->r) != NULL;
    return 0;
}

static void test_reentry_refused(void **state)
{
    fixture *fx = *state;
    ec_render *r = mk_render(fx, 2);
    img *ref = malloc(sizeof *ref), *got = malloc(sizeof *got);
    ec_camera cam;
    ec_settings st;
    reenter re;
    assert_non_null(ref);
    assert_non_null(got);
    cam_inside(&cam);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    grab(r, ref);
    memset(&re, 0, sizeof re);
    re.r = r;
    re.tf = fx->tf;
    re.cam = &cam;
    st.method = EC_PROGRESSIVE;
    st.ns = 4;
    assert_int_equal(ec_render_run(r, &cam, &st, reenter_cb, &re, NULL), EC_OK);
    assert_int_equal(re.calls, 3);
    assert_int_equal(re.run, EC_EBADSTATE);
    assert_int_equal(re.set_tf, EC_EBADSTATE);
    assert_int_equal(re.destroy, EC_EBADSTATE);
    assert_true(re.output_ok);
    grab(r, got);
    assert_memory_equal(ref->rgba, got->rgba, sizeof ref->rgba);
    assert_memory_equal(ref->z, got->z, sizeof ref->z);
    /* the renderer is intact and usable */
    assert_int_equal(ec_render_set_tf(r, fx->tf), EC_OK);
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    grab(r, got);
    assert_memory_equal(ref->rgba, got->rgba, sizeof ref->rgba);
    assert_int_equal(ec_render_destroy(r), EC_OK);
    free(ref);
    free(got);
}

#if EC_THREADS
/* One renderer used from two threads: while thread A's frame waits in its
 * level callback, thread B's ec_render_run, ec_render_set_tf and
 * ec_render_destroy on the same renderer return EC_EBADSTATE; A's frame
 * is then bitwise brute's. */
typedef struct duel {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int a_waiting, b_done;
    ec_render *r;
    const ec_tf *tf;
    ec_camera cam;
    ec_status b_run, b_set_tf, b_destroy, a_rc;
} duel;

static int32_t duel_cb(void *user, const ec_level_info *info)
{
    duel *d = user;
    if (info->level != 0) return 0;
    pthread_mutex_lock(&d->mu);
    d->a_waiting = 1;
    pthread_cond_broadcast(&d->cv);
    while (!d->b_done) pthread_cond_wait(&d->cv, &d->mu);
    pthread_mutex_unlock(&d->mu);
    return 0;
}

static void *duel_a(void *arg)
{
    duel *d = arg;
    ec_settings st;
    ec_settings_init(&st);
    st.method = EC_PROGRESSIVE;
    d->a_rc = ec_render_run(d->r, &d->cam, &st, duel_cb, d, NULL);
    return NULL;
}

static void *duel_b(void *arg)
{
    duel *d = arg;
    pthread_mutex_lock(&d->mu);
    while (!d->a_waiting) pthread_cond_wait(&d->cv, &d->mu);
    pthread_mutex_unlock(&d->mu);
    d->b_run = ec_render_run(d->r, &d->cam, NULL, NULL, NULL, NULL);
    d->b_set_tf = ec_render_set_tf(d->r, d->tf);
    d->b_destroy = ec_render_destroy(d->r);
    pthread_mutex_lock(&d->mu);
    d->b_done = 1;
    pthread_cond_broadcast(&d->cv);
    pthread_mutex_unlock(&d->mu);
    return NULL;
}

static void test_second_thread_refused(void **state)
{
    fixture *fx = *state;
    duel *d = calloc(1, sizeof *d);
    img *ref = malloc(sizeof *ref), *got = malloc(sizeof *got);
    pthread_t ta, tb;
    ec_settings st;
    int rep;
    assert_non_null(d);
    assert_non_null(ref);
    assert_non_null(got);
    d->r = mk_render(fx, 2);
    d->tf = fx->tf;
    cam_outside(&d->cam);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    assert_int_equal(ec_render_run(d->r, &d->cam, &st, NULL, NULL, NULL), EC_OK);
    grab(d->r, ref);
    for (rep = 0; rep < 3; rep++) {
        pthread_mutex_init(&d->mu, NULL);
        pthread_cond_init(&d->cv, NULL);
        d->a_waiting = d->b_done = 0;
        assert_int_equal(pthread_create(&ta, NULL, duel_a, d), 0);
        assert_int_equal(pthread_create(&tb, NULL, duel_b, d), 0);
        assert_int_equal(pthread_join(ta, NULL), 0);
        assert_int_equal(pthread_join(tb, NULL), 0);
        pthread_cond_destroy(&d->cv);
        pthread_mutex_destroy(&d->mu);
        assert_int_equal(d->a_rc, EC_OK);
        assert_int_equal(d->b_run, EC_EBADSTATE);
        assert_int_equal(d->b_set_tf, EC_EBADSTATE);
        assert_int_equal(d->b_destroy, EC_EBADSTATE);
        grab(d->r, got);
        assert_memory_equal(ref->rgba, got->rgba, sizeof ref->rgba);
        assert_memory_equal(ref->z, got->z, sizeof ref->z);
    }
    assert_int_equal(ec_render_destroy(d->r), EC_OK);
    free(d);
    free(ref);
    free(got);
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_same_image_all_thread_counts, setup_fixture,
                                        teardown_fixture),
        cmocka_unit_test_setup_teardown(test_levels, setup_fixture, teardown_fixture),
        cmocka_unit_test_setup_teardown(test_cancel, setup_fixture, teardown_fixture),
        cmocka_unit_test_setup_teardown(test_pool_lifecycle, setup_fixture, teardown_fixture),
#ifdef HAVE_CSR
        cmocka_unit_test_setup_teardown(test_fp_state_restored, setup_fixture, teardown_fixture),
#endif
        cmocka_unit_test_setup_teardown(test_denormals, setup_fixture, teardown_fixture),
        cmocka_unit_test_setup_teardown(test_reentry_refused, setup_fixture, teardown_fixture),
#if EC_THREADS
        cmocka_unit_test_setup_teardown(test_second_thread_refused, setup_fixture,
                                        teardown_fixture),
        cmocka_unit_test_setup_teardown(test_concurrent_renderers, setup_fixture,
                                        teardown_fixture),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
