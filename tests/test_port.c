/* SPDX-License-Identifier: MIT */
/*
 * The porting hooks of ec_ctx_desc: the thread-start hook is called once
 * on each worker thread (worker indices 1 .. n_threads-1), before
 * ec_render_create returns, with the requested stack size applied; a
 * failing hook makes ec_render_create fail with EC_ETHREAD; the clock hook
 * gives the frame's timings; neither changes a bit of the image. A desc
 * from a caller built before these fields (a smaller struct_size) gets
 * none of them, whatever follows it in memory. In an EC_CLOCK=0 build
 * without a clock hook every timing is 0; in an EC_THREADS=0 build the
 * hook is never called.
 */
#define _GNU_SOURCE /* pthread_getattr_np, for the stack size check */
#include "ec_test.h"
#if EC_THREADS
#include <pthread.h>
#endif

#define W 31
#define H 19
#define NPX (W * H)

typedef struct world {
    ec_ctx *ctx;
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
} world;

typedef struct img {
    float rgba[NPX * 4], z[NPX];
} img;

/* A shell around a bright rod, anisotropic spacing (no libm: the voxels
 * are the same on every C library). */
static void world_open(world *w, const ec_ctx_desc *cd)
{
    enum { NX = 24, NY = 20, NZ = 18 };
    static const float nodes[] = {
        0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        60.0f, 0.0f, 0.0f, 0.0f, 0.0f,
        120.0f, 0.9f, 0.6f, 0.5f, 0.4f,
        255.0f, 1.0f, 1.0f, 1.0f, 1.0f};
    static uint8_t v[NX * NY * NZ];
    ec_volume_desc d;
    int32_t i, j, k;
    for (k = 0; k < NZ; k++)
        for (j = 0; j < NY; j++)
            for (i = 0; i < NX; i++) {
                int32_t x = 2 * i - NX, y = 2 * j - NY, z = 2 * k - NZ;
                int32_t r2 = x * x + y * y + z * z, val = 10;
                if (r2 > 220 && r2 < 330) val = 200;
                if (x > -4 && x < 4 && y > -3 && y < 3) val = 240;
                v[i + NX * (j + NY * k)] = (uint8_t)val;
            }
    memset(w, 0, sizeof *w);
    assert_int_equal(ec_ctx_create(cd, &w->ctx), EC_OK);
    ec_volume_desc_init(&d);
    d.nx = NX;
    d.ny = NY;
    d.nz = NZ;
    d.type = EC_U8;
    d.spacing[0] = 0.9f;
    d.spacing[1] = 1.0f;
    d.spacing[2] = 1.2f;
    d.origin[0] = -10.8f;
    d.origin[1] = -10.0f;
    d.origin[2] = -10.8f;
    d.data = v;
    assert_int_equal(ec_volume_create(w->ctx, &d, &w->vol), EC_OK);
    assert_int_equal(ec_pyramid_build(w->ctx, w->vol, 4, &w->pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(w->ctx, nodes, 4, 0, 0.0f, &w->tf),
                     EC_OK);
}

static void world_close(world *w)
{
    ec_tf_destroy(w->tf);
    ec_pyramid_destroy(w->pyr);
    ec_volume_destroy(w->vol);
    ec_ctx_destroy(w->ctx);
}

static ec_status mk_render(const world *w, int32_t threads, ec_render **r)
{
    ec_render_desc rd;
    ec_status s;
    ec_render_desc_init(&rd);
    rd.width = W;
    rd.height = H;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH;
    rd.n_threads = threads;
    rd.methods = EC_METHODS_ALL;
    *r = NULL;
    s = ec_render_create(w->ctx, w->pyr, &rd, r);
    if (s == EC_OK) assert_int_equal(ec_render_set_tf(*r, w->tf), EC_OK);
    return s;
}

/* One progressive frame from inside the shell; its stats in *fs. */
static void frame(ec_render *r, img *o, ec_frame_stats *fs)
{
    ec_camera cam;
    ec_settings st;
    memset(&cam, 0, sizeof cam);
    cam.eye[0] = -2.0f;
    cam.eye[1] = 1.0f;
    cam.eye[2] = -6.0f;
    cam.forward[0] = 0.2f;
    cam.forward[2] = 1.0f;
    cam.up[1] = 1.0f;
    cam.fov_deg = 80.0f;
    ec_settings_init(&st);
    st.method = EC_PROGRESSIVE;
    st.shininess = 7.5f; /* the non-integer exponent: powf */
    fs->struct_size = sizeof *fs;
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, fs), EC_OK);
    memcpy(o->rgba, ec_render_output(r, EC_OUT_RGBA), sizeof o->rgba);
    memcpy(o->z, ec_render_output(r, EC_OUT_DEPTH), sizeof o->z);
}

static int img_eq(const img *a, const img *b)
{
    return memcmp(a->rgba, b->rgba, sizeof a->rgba) == 0 &&
           memcmp(a->z, b->z, sizeof a->z) == 0;
}

static int img_lit(const img *a)
{
    int32_t i, n = 0;
    for (i = 0; i < NPX; i++) n += a->rgba[4 * i + 3] > 0.0f;
    return n;
}

/* ------------------------------------------------------------ threads */

typedef struct hook_rec {
    int32_t calls;     /* atomic */
    int32_t seen;      /* bit w: worker w called (atomic or) */
    int32_t fail_from; /* workers >= this return 1 */
    int32_t stack_ok;  /* atomic: calls whose stack was >= want_stack */
    size_t want_stack;
} hook_rec;

static int32_t hook(void *user, int32_t worker)
{
    hook_rec *h = (hook_rec *)user;
    __atomic_add_fetch(&h->calls, 1, __ATOMIC_ACQ_REL);
    if (worker >= 0 && worker < 31)
        __atomic_or_fetch(&h->seen, (int32_t)1 << worker, __ATOMIC_ACQ_REL);
#if EC_THREADS && defined(__GLIBC__)
    {
        pthread_attr_t at;
        size_t sz = 0;
        if (pthread_getattr_np(pthread_self(), &at) == 0) {
            pthread_attr_getstacksize(&at, &sz);
            pthread_attr_destroy(&at);
        }
        if (sz >= h->want_stack)
            __atomic_add_fetch(&h->stack_ok, 1, __ATOMIC_ACQ_REL);
    }
#else
    __atomic_add_fetch(&h->stack_ok, 1, __ATOMIC_ACQ_REL);
#endif
    return worker >= h->fail_from ? 1 : 0;
}

static void test_thread_hook(void **state)
{
    world plain, hooked;
    ec_ctx_desc cd;
    hook_rec h;
    ec_render *r0, *r1, *r2;
    ec_frame_stats fs;
    img a, b, c;
    (void)state;
    memset(&h, 0, sizeof h);
    h.fail_from = 1000;
    h.want_stack = (size_t)12 << 20; /* above every default we know (8 MiB) */
    world_open(&plain, NULL);
    ec_ctx_desc_init(&cd);
    cd.thread_start = hook;
    cd.thread_user = &h;
    cd.thread_stack_size = (uint64_t)h.want_stack;
    world_open(&hooked, &cd);

    assert_int_equal(mk_render(&plain, 1, &r0), EC_OK);
    frame(r0, &a, &fs);
    assert_true(img_lit(&a) > NPX / 4);

    assert_int_equal(mk_render(&hooked, 4, &r1), EC_OK);
#if EC_THREADS
    /* every worker has run its hook when create returns */
    assert_int_equal(h.calls, 3);
    assert_int_equal(h.seen, 0xe); /* workers 1, 2, 3 */
    assert_int_equal(h.stack_ok, 3);
#else
    assert_int_equal(h.calls, 0);
#endif
    frame(r1, &b, &fs);
    assert_true(img_eq(&a, &b));
    /* frames start no thread: the hook is not called again */
    frame(r1, &b, &fs);
    assert_int_equal(h.calls, EC_THREADS ? 3 : 0);
    ec_render_destroy(r1);

    /* one thread: no worker, no call */
    assert_int_equal(mk_render(&hooked, 1, &r2), EC_OK);
    frame(r2, &c, &fs);
    assert_true(img_eq(&a, &c));
    ec_render_destroy(r2);
    assert_int_equal(h.calls, EC_THREADS ? 3 : 0);

    /* a hook that refuses worker 2 and up: EC_ETHREAD, nothing left */
    h.calls = 0;
    h.fail_from = 2;
#if EC_THREADS
    assert_int_equal(mk_render(&hooked, 5, &r2), EC_ETHREAD);
    assert_null(r2);
    assert_int_equal(h.calls, 4);
    assert_non_null(strstr(ec_ctx_last_error(hooked.ctx), "thread_start"));
#endif
    /* and the ctx still makes working renderers */
    h.fail_from = 1000;
    assert_int_equal(mk_render(&hooked, 3, &r2), EC_OK);
    frame(r2, &c, &fs);
    assert_true(img_eq(&a, &c));
    ec_render_destroy(r2);

    /* small stacks, as an RTOS gives: 64 KiB workers render every
     * method */
    {
        world small;
        ec_render *r3, *r4;
        ec_camera cam;
        ec_settings st;
        int32_t m;
        ec_ctx_desc_init(&cd);
        cd.thread_stack_size = 65536;
        world_open(&small, &cd);
        assert_int_equal(mk_render(&small, 3, &r3), EC_OK);
        assert_int_equal(mk_render(&plain, 1, &r4), EC_OK);
        for (m = 0; m < EC_N_METHODS; m++) {
            memset(&cam, 0, sizeof cam);
            cam.eye[2] = -30.0f;
            cam.forward[2] = 1.0f;
            cam.up[1] = 1.0f;
            cam.fov_deg = 50.0f;
            ec_settings_init(&st);
            st.method = m;
            assert_int_equal(ec_render_run(r3, &cam, &st, NULL, NULL, NULL), EC_OK);
            assert_int_equal(ec_render_run(r4, &cam, &st, NULL, NULL, NULL), EC_OK);
            assert_memory_equal(ec_render_output(r3, EC_OUT_RGBA),
                                ec_render_output(r4, EC_OUT_RGBA),
                                sizeof(float) * 4 * NPX);
        }
        ec_render_destroy(r4);
        ec_render_destroy(r3);
        world_close(&small);
    }

    ec_render_destroy(r0);
    world_close(&hooked);
    world_close(&plain);
}

/* -------------------------------------------------------------- clock */

typedef struct clock_rec {
    int64_t calls;
} clock_rec;

/* 10 ms later at every call */
static double fake_clock(void *user)
{
    clock_rec *c = (clock_rec *)user;
    c->calls++;
    return 1000.0 + 10.0 * (double)c->calls;
}

static void test_clock_hook(void **state)
{
    world plain, timed;
    ec_ctx_desc cd;
    clock_rec ck;
    ec_render *r0, *r1;
    ec_frame_stats f0, f1;
    img a, b;
    int32_t l;
    (void)state;
    memset(&ck, 0, sizeof ck);
    world_open(&plain, NULL);
    ec_ctx_desc_init(&cd);
    cd.clock_fn = fake_clock;
    cd.clock_user = &ck;
    world_open(&timed, &cd);
    assert_int_equal(mk_render(&plain, 2, &r0), EC_OK);
    assert_int_equal(mk_render(&timed, 2, &r1), EC_OK);
    frame(r0, &a, &f0);
    frame(r1, &b, &f1);
    assert_true(img_eq(&a, &b));
    assert_true(f0.n_levels > 1);
    assert_int_equal(f1.n_levels, f0.n_levels);
    /* the clock was read twice a timing: every level took 10 ms (level
     * 0 also holds the start buffer's 10 ms when there is one), the
     * classification of the first frame too */
    assert_true(ck.calls >= 2 * f1.n_levels);
    {
        double sum = 0.0;
        assert_true(f1.levels[0].ms == 10.0 || f1.levels[0].ms == 20.0);
        for (l = 0; l < f1.n_levels; l++) {
            if (l > 0) assert_true(f1.levels[l].ms == 10.0);
            sum += f1.levels[l].ms;
        }
        assert_true(f1.ms == sum);
    }
    assert_true(f1.classify_ms == 10.0);
#if !EC_CLOCK
    /* no clock in this build: the plain ctx reports 0 everywhere */
    assert_true(f0.ms == 0.0);
    for (l = 0; l < f0.n_levels; l++) assert_true(f0.levels[l].ms == 0.0);
#else
    assert_true(f0.ms >= 0.0);
#endif
    ec_render_destroy(r1);
    ec_render_destroy(r0);
    world_close(&timed);
    world_close(&plain);
}

/* ------------------------------------------------------ old ctx desc */

static void test_old_ctx_desc(void **state)
{
    /* the struct as callers built before the hooks know it, followed by
     * bytes that would be a hook pointer in today's struct */
    unsigned char buf[sizeof(ec_ctx_desc) + 64];
    const size_t old = offsetof(ec_ctx_desc, thread_start);
    ec_ctx_desc *d = (ec_ctx_desc *)(void *)buf;
    world w;
    ec_render *r;
    ec_frame_stats fs;
    img a;
    (void)state;
    memset(buf, 0xab, sizeof buf);
    ec_ctx_desc_init_size(d, old);
    assert_int_equal(d->struct_size, old);
    assert_int_equal(buf[old], 0xab); /* nothing written past old */
    world_open(&w, d);                /* a junk hook would crash here */
    assert_int_equal(mk_render(&w, 3, &r), EC_OK);
    frame(r, &a, &fs);
    assert_true(img_lit(&a) > NPX / 4);
    ec_render_destroy(r);
    world_close(&w);

    /* a stack size no size_t can hold */
    {
        ec_ctx_desc cd;
        ec_ctx *ctx = NULL;
        ec_ctx_desc_init(&cd);
        cd.thread_stack_size = UINT64_MAX;
        assert_int_equal(ec_ctx_create(&cd, &ctx), EC_EINVAL);
        assert_null(ctx);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_thread_hook),
        cmocka_unit_test(test_clock_hook),
        cmocka_unit_test(test_old_ctx_desc),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
