/* SPDX-License-Identifier: MIT */
/*
 * Misuse and limits of the core: destroying a volume or pyramid that
 * another object still uses, the renderer memory limit of the ctx, the
 * deepest pyramids (an axis of 2^24 + 3 voxels with leaf 2 needs 25
 * levels), transfer functions with denormal bounds, the ISA reported
 * for a volume beyond the SIMD kernels' 32-bit offsets, and
 * ec_render_check agreeing with ec_render_run.
 */
#define _DEFAULT_SOURCE /* MAP_ANONYMOUS, MAP_NORESERVE */
#include "ec_test.h"
#include "camera.h"
#include "pyramid.h"
#if defined(__unix__) || defined(__APPLE__)
#include <sys/mman.h>
#define HAVE_MMAP 1
#endif

static const float nodes3[] = {0.0f,   0.0f, 0.0f, 0.0f, 0.0f,
                               100.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                               255.0f, 1.0f, 0.8f, 0.6f, 0.9f};

static void cam_at(ec_camera *c, float ex, float ey, float ez)
{
    memset(c, 0, sizeof *c);
    c->eye[0] = ex;
    c->eye[1] = ey;
    c->eye[2] = ez;
    c->forward[2] = 1.0f;
    c->up[1] = 1.0f;
    c->fov_deg = 60.0f;
}

static void u8_desc(ec_volume_desc *d, const uint8_t *v, int32_t nx,
                    int32_t ny, int32_t nz)
{
    ec_volume_desc_init(d);
    d->nx = nx;
    d->ny = ny;
    d->nz = nz;
    d->type = EC_U8;
    d->spacing[0] = d->spacing[1] = d->spacing[2] = 1.0f;
    d->data = v;
}

/* A small scene: ctx, u8 volume, pyramid, TF and a renderer with its TF
 * set; scene_close destroys it in order, checking every status. */
typedef struct scene {
    ec_ctx *ctx;
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
    ec_render *r;
} scene;

static void scene_open(scene *sc, const uint8_t *v, int32_t n, int32_t w,
                       int32_t h, uint32_t outputs)
{
    ec_volume_desc d;
    ec_render_desc rd;
    memset(sc, 0, sizeof *sc);
    assert_int_equal(ec_ctx_create(NULL, &sc->ctx), EC_OK);
    u8_desc(&d, v, n, n, n);
    assert_int_equal(ec_volume_create(sc->ctx, &d, &sc->vol), EC_OK);
    assert_int_equal(ec_pyramid_build(sc->ctx, sc->vol, 0, &sc->pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(sc->ctx, nodes3, 3, 0, 0.0f, &sc->tf),
                     EC_OK);
    ec_render_desc_init(&rd);
    rd.width = w;
    rd.height = h;
    rd.outputs = outputs;
    assert_int_equal(ec_render_create(sc->ctx, sc->pyr, &rd, &sc->r), EC_OK);
    assert_int_equal(ec_render_set_tf(sc->r, sc->tf), EC_OK);
}

static void scene_close(scene *sc)
{
    assert_int_equal(ec_render_destroy(sc->r), EC_OK);
    ec_tf_destroy(sc->tf);
    assert_int_equal(ec_pyramid_destroy(sc->pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(sc->vol), EC_OK);
    ec_ctx_destroy(sc->ctx);
}

/* A volume used by a pyramid, a pyramid used by a renderer: their destroy
 * calls return EC_EBADSTATE and leave them working. */
static void test_destroy_in_use(void **state)
{
    static uint8_t v[8 * 8 * 8];
    ec_ctx *ctx = NULL;
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL, *pyr2 = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_camera cam;
    size_t i;
    float before[4 * 6 * 5];
    (void)state;
    for (i = 0; i < sizeof v; i++) v[i] = (uint8_t)(i * 37u);
    assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
    u8_desc(&d, v, 8, 8, 8);
    assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 2, &pyr), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 4, &pyr2), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes3, 3, 0, 0.0f, &tf),
                     EC_OK);
    ec_render_desc_init(&rd);
    rd.width = 6;
    rd.height = 5;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    cam_at(&cam, 3.5f, 3.5f, -6.0f);
    assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, NULL), EC_OK);
    memcpy(before, ec_render_output(r, EC_OUT_RGBA), sizeof before);

    assert_int_equal(ec_volume_destroy(vol), EC_EBADSTATE);
    assert_non_null(strstr(ec_ctx_last_error(ctx), "2 pyramids"));
    assert_int_equal(ec_pyramid_destroy(pyr), EC_EBADSTATE);
    assert_non_null(strstr(ec_ctx_last_error(ctx), "1 renderer"));
    /* still intact: the same frame again */
    assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, NULL), EC_OK);
    assert_memory_equal(before, ec_render_output(r, EC_OUT_RGBA),
                        sizeof before);

    assert_int_equal(ec_pyramid_destroy(pyr2), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_EBADSTATE); /* pyr left */
    assert_int_equal(ec_render_destroy(r), EC_OK);
    assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_OK);
    assert_int_equal(ec_render_destroy(NULL), EC_OK);
    assert_int_equal(ec_pyramid_destroy(NULL), EC_OK);
    assert_int_equal(ec_volume_destroy(NULL), EC_OK);
    ec_tf_destroy(tf);
    ec_ctx_destroy(ctx);
}

/* Counting allocator: live and peak bytes. */
typedef struct peak_alloc {
    size_t live, peak;
} peak_alloc;

static void *pa_alloc(void *user, size_t size, size_t align)
{
    peak_alloc *p = user;
    unsigned char *b;
    if (align > 64) return NULL;
    b = malloc(size + 64);
    if (!b) return NULL;
    memcpy(b, &size, sizeof size);
    p->live += size;
    if (p->live > p->peak) p->peak = p->live;
    return b + 64;
}

static void pa_free(void *user, void *ptr)
{
    peak_alloc *p = user;
    size_t size;
    if (!ptr) return;
    memcpy(&size, (unsigned char *)ptr - 64, sizeof size);
    p->live -= size;
    free((unsigned char *)ptr - 64);
}

/* The ctx's max_render_bytes: a renderer that would need more fails with
 * EC_EOVERFLOW before it allocates past the limit; one within it works. */
static void test_render_memory_limit(void **state)
{
    static uint8_t v[16 * 16 * 16];
    peak_alloc pa;
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    size_t base, i;
    const uint64_t limit = 200000;
    (void)state;
    for (i = 0; i < sizeof v; i++) v[i] = (uint8_t)(i * 13u);
    memset(&pa, 0, sizeof pa);
    ec_ctx_desc_init(&cd);
    cd.allocator.alloc = pa_alloc;
    cd.allocator.free = pa_free;
    cd.allocator.user = &pa;
    cd.max_render_bytes = limit;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_OK);
    u8_desc(&d, v, 16, 16, 16);
    assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes3, 3, 256, 0.0f, &tf),
                     EC_OK);
    base = pa.live;

    /* 256x256 RGBA alone is 1 MiB: refused, without passing the limit */
    pa.peak = pa.live;
    ec_render_desc_init(&rd);
    rd.width = 256;
    rd.height = 256;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_EOVERFLOW);
    assert_null(r);
    assert_non_null(strstr(ec_ctx_last_error(ctx), "max_render_bytes"));
    assert_true(pa.peak - base <= limit);
    assert_int_equal(pa.live, base);

    /* 32x32 fits: buffers, classification and TF tables within it */
    pa.peak = pa.live;
    rd.width = 32;
    rd.height = 32;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    {
        ec_camera cam;
        cam_at(&cam, 7.5f, 7.5f, -10.0f);
        assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, NULL),
                         EC_OK);
    }
    assert_true(pa.peak - base <= limit);
    assert_int_equal(ec_render_destroy(r), EC_OK);
    r = NULL;

    /* a TF whose tables would pass the limit: EC_EOVERFLOW, and the
     * renderer keeps rendering with its previous TF */
    {
        ec_tf *big = NULL;
        ec_camera cam;
        assert_int_equal(
            ec_tf_create_from_nodes(ctx, nodes3, 3, 1 << 16, 0.0f, &big),
            EC_OK);
        assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
        assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
        assert_int_equal(ec_render_set_tf(r, big), EC_EOVERFLOW);
        assert_non_null(strstr(ec_render_last_error(r), "max_render_bytes"));
        cam_at(&cam, 7.5f, 7.5f, -10.0f);
        assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, NULL),
                         EC_OK);
        assert_int_equal(ec_render_destroy(r), EC_OK);
        /* a shared classification within the limit works; one whose
         * tables would pass it: EC_EOVERFLOW, nothing left allocated */
        {
            ec_class *cl = NULL;
            size_t before = pa.live;
            pa.peak = pa.live;
            assert_int_equal(ec_class_create(ctx, pyr, tf, 0.0f, 0, &cl), EC_OK);
            assert_int_equal(ec_class_destroy(cl), EC_OK);
            cl = NULL;
            assert_int_equal(ec_class_create(ctx, pyr, big, 0.0f, 0, &cl),
                             EC_EOVERFLOW);
            assert_null(cl);
            assert_non_null(strstr(ec_ctx_last_error(ctx), "max_render_bytes"));
            assert_true(pa.peak - before <= limit);
            assert_int_equal(pa.live, before);
        }
        ec_tf_destroy(big);
    }
    ec_tf_destroy(tf);
    assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_OK);
    ec_ctx_destroy(ctx);
    assert_int_equal(pa.live, 0);
}

/* An axis of 2^24 + 3 voxels with leaf 2 has 2^23 + 1 leaf blocks along
 * it: 25 levels. The pyramid builds, and block skipping over it gives
 * brute force's image. */
static void test_deep_pyramid(void **state)
{
    const int32_t nx = (1 << 24) + 3;
    uint8_t *v = calloc((size_t)nx * 4, 1);
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_camera cam;
    ec_settings st;
    float ref[4 * 4 * 3];
    int32_t i;
    (void)state;
    assert_non_null(v);
    /* a wall across the axis near its far end */
    for (i = 0; i < 4; i++) v[(size_t)i * (size_t)nx + (size_t)nx - 5] = 255;
    ec_ctx_desc_init(&cd);
    cd.max_dim = nx;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_OK);
    u8_desc(&d, v, nx, 2, 2);
    d.flags = EC_VOLUME_BORROW;
    assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 2, &pyr), EC_OK);
    assert_true(pyr->n_levels == 25);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes3, 3, 0, 0.0f, &tf),
                     EC_OK);
    ec_render_desc_init(&rd);
    rd.width = 4;
    rd.height = 3;
    rd.methods = EC_METHOD_BIT(EC_BRUTE) | EC_METHOD_BIT(EC_BLOCK);
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
    /* from just past the middle of the axis, looking along +x */
    memset(&cam, 0, sizeof cam);
    cam.eye[0] = (float)(nx - 400);
    cam.eye[1] = 0.5f;
    cam.eye[2] = 0.5f;
    cam.forward[0] = 1.0f;
    cam.up[2] = 1.0f;
    cam.fov_deg = 0.1f;
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    st.step = 0.5f;
    st.t_max = 1000.0f; /* the far end of the axis is 2^24 mm away */
    st.shade = 0;
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    memcpy(ref, ec_render_output(r, EC_OUT_RGBA), sizeof ref);
    for (i = 0; i < 4 * 4 * 3; i += 4)
        if (ref[i + 3] > 0.0f) break;
    assert_true(i < 4 * 4 * 3); /* the wall is seen */
    st.method = EC_BLOCK;
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    assert_memory_equal(ref, ec_render_output(r, EC_OUT_RGBA), sizeof ref);
    assert_int_equal(ec_render_destroy(r), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_OK);
    ec_ctx_destroy(ctx);
    free(v);
}

/* Rendering reads denormals as zero, so a denormal TF bound is refused
 * where the TF is made; the smallest normal bounds are accepted and
 * render. */
static void test_tf_denormal_bounds(void **state)
{
    static const float tab[8] = {1, 1, 1, 0, 1, 1, 1, 1};
    ec_ctx *ctx = NULL;
    ec_tf *tf = NULL;
    (void)state;
    assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, 1e-40f, 0.0f, &tf),
                     EC_EINVAL);
    assert_non_null(strstr(ec_ctx_last_error(ctx), "denormal"));
    assert_int_equal(ec_tf_create(ctx, tab, 2, -1e-42f, 1.0f, 0.0f, &tf),
                     EC_EINVAL);
    assert_int_equal(ec_tf_create(ctx, tab, 2, -3e-39f, -1e-39f, 0.0f, &tf),
                     EC_EINVAL);
    assert_null(tf);
    assert_int_equal(ec_tf_create(ctx, tab, 2, 0.0f, FLT_MIN, 0.0f, &tf),
                     EC_OK);
    {
        /* f32 volume of 0 and FLT_MIN: the TF maps FLT_MIN to opacity 1 */
        static float v[4 * 4 * 4];
        ec_volume_desc d;
        ec_volume *vol = NULL;
        ec_pyramid *pyr = NULL;
        ec_render *r = NULL;
        ec_render_desc rd;
        ec_camera cam;
        int i;
        for (i = 0; i < 64; i++) v[i] = (i % 4 == 3) ? FLT_MIN : 0.0f;
        ec_volume_desc_init(&d);
        d.nx = d.ny = d.nz = 4;
        d.type = EC_F32;
        d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
        d.data = v;
        assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
        assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
        ec_render_desc_init(&rd);
        rd.width = rd.height = 4;
        assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
        assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
        cam_at(&cam, 1.5f, 1.5f, -4.0f);
        assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, NULL),
                         EC_OK);
        assert_int_equal(ec_render_destroy(r), EC_OK);
        assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
        assert_int_equal(ec_volume_destroy(vol), EC_OK);
    }
    ec_tf_destroy(tf);
    ec_ctx_destroy(ctx);
}

#if HAVE_MMAP && EC_HAVE_SIMD && (SIZE_MAX > 0xffffffffu)
/* A borrowed 2x2x2 volume whose slices lie 2^31 bytes apart: its last
 * voxel is beyond the SIMD kernels' 32-bit offsets, so it runs on the
 * scalar kernels, and the frame statistics say so; the same voxels packed
 * run on the best ISA. Both give the same image. */
static void test_isa_reported(void **state)
{
    const size_t stride = (size_t)1 << 31;
    const size_t len = stride + 4096;
    unsigned char *m = mmap(NULL, len, PROT_READ | PROT_WRITE,
                            MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    static uint8_t packed[8] = {0, 50, 100, 150, 200, 250, 255, 30};
    ec_ctx *ctx = NULL;
    ec_volume *vol[2] = {NULL, NULL};
    ec_pyramid *pyr[2] = {NULL, NULL};
    ec_tf *tf = NULL;
    float img[2][4 * 3 * 3];
    int k, i;
    (void)state;
    if (m == MAP_FAILED) {
        skip(); /* no address space for the test */
        return;
    }
    for (i = 0; i < 8; i++) m[(size_t)(i & 1) + 2u * (size_t)((i >> 1) & 1) +
                             stride * (size_t)(i >> 2)] = packed[i];
    assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes3, 3, 0, 0.0f, &tf),
                     EC_OK);
    for (k = 0; k < 2; k++) {
        ec_volume_desc d;
        ec_render_desc rd;
        ec_render *r = NULL;
        ec_camera cam;
        ec_frame_stats fs;
        u8_desc(&d, k ? m : packed, 2, 2, 2);
        if (k) {
            d.row_stride = 2;
            d.slice_stride = stride;
            d.flags = EC_VOLUME_BORROW;
        }
        assert_int_equal(ec_volume_create(ctx, &d, &vol[k]), EC_OK);
        assert_int_equal(ec_pyramid_build(ctx, vol[k], 0, &pyr[k]), EC_OK);
        ec_render_desc_init(&rd);
        rd.width = rd.height = 3;
        assert_int_equal(ec_render_create(ctx, pyr[k], &rd, &r), EC_OK);
        assert_int_equal(ec_render_set_tf(r, tf), EC_OK);
        cam_at(&cam, 0.5f, 0.5f, -3.0f);
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        assert_int_equal(ec_render_run(r, &cam, NULL, NULL, NULL, &fs), EC_OK);
        if (k) assert_int_equal(fs.isa, EC_ISA_SCALAR);
        else assert_int_equal(fs.isa, ec_isa_best());
        memcpy(img[k], ec_render_output(r, EC_OUT_RGBA), sizeof img[k]);
        assert_int_equal(ec_render_destroy(r), EC_OK);
    }
    assert_memory_equal(img[0], img[1], sizeof img[0]);
    for (k = 0; k < 2; k++) {
        assert_int_equal(ec_pyramid_destroy(pyr[k]), EC_OK);
        assert_int_equal(ec_volume_destroy(vol[k]), EC_OK);
    }
    ec_tf_destroy(tf);
    ec_ctx_destroy(ctx);
    munmap(m, len);
}
#endif

/* ec_render_check gives ec_render_run's status, also where the frame's
 * FPU mode matters (denormal step and fov read as 0 there). */
static void test_check_agrees_with_run(void **state)
{
    static uint8_t v[8] = {0, 50, 100, 150, 200, 250, 30, 90};
    scene sc;
    int k;
    (void)state;
    scene_open(&sc, v, 2, 2, 2, 0);
    for (k = 0; k < 6; k++) {
        ec_camera cam;
        ec_settings st;
        ec_status c, run;
        cam_at(&cam, 0.5f, 0.5f, -3.0f);
        ec_settings_init(&st);
        if (k == 1) st.step = 1e-38f;           /* denormal: the default */
        if (k == 2) cam.fov_deg = 1e-39f;       /* denormal: 0, refused */
        if (k == 3) st.step = 1e-6f;            /* too small */
        if (k == 4) cam.forward[2] = 0.0f;      /* zero forward */
        if (k == 5) st.t_max = 1e-40f;          /* denormal: no limit */
        c = ec_render_check(sc.r, &cam, &st);
        run = ec_render_run(sc.r, &cam, &st, NULL, NULL, NULL);
        if (c != run)
            fail_msg("case %d: check %d, run %d", k, (int)c, (int)run);
    }
    scene_close(&sc);
}

/* ec_camera_ray gives the renderer's ray directions (ec__camera_dir after
 * the frame's camera setup) bit for bit, and refuses pixels outside the
 * image and bad cameras. */
static void test_camera_ray(void **state)
{
    ec_camera cam;
    ec__camera c;
    const char *why;
    float d[3], ref[3];
    int32_t x, y;
    (void)state;
    cam_at(&cam, 1.0f, 2.0f, -3.0f);
    cam.forward[0] = 0.3f;
    cam.up[2] = 0.2f;
    cam.fov_deg = 75.0f;
    assert_int_equal(ec__camera_setup(&c, &cam, 7, 5, &why), EC_OK);
    for (y = 0; y < 5; y++)
        for (x = 0; x < 7; x++) {
            assert_int_equal(ec_camera_ray(&cam, 7, 5, x, y, d), EC_OK);
            ec__camera_dir(&c, x, y, ref);
            assert_memory_equal(d, ref, sizeof d);
        }
    assert_int_equal(ec_camera_ray(&cam, 7, 5, 7, 0, d), EC_EINVAL);
    assert_int_equal(ec_camera_ray(&cam, 7, 5, 0, -1, d), EC_EINVAL);
    assert_int_equal(ec_camera_ray(NULL, 7, 5, 0, 0, d), EC_EINVAL);
    cam.fov_deg = 180.0f;
    assert_int_equal(ec_camera_ray(&cam, 7, 5, 0, 0, d), EC_EINVAL);
    cam.fov_deg = NAN;
    assert_int_equal(ec_camera_ray(&cam, 7, 5, 0, 0, d), EC_ENONFINITE);
}

/* ec_param_bounds: each bound is accepted by the call that checks it and
 * the next float or integer past it is refused. */
static void test_param_bounds(void **state)
{
    static uint8_t v[8];
    ec_ctx *ctx = NULL;
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL, *p2 = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_camera cam;
    ec_settings st;
    double lo, hi;
    float dir[3];
    (void)state;
    assert_int_equal(ec_param_bounds("bogus", &lo, &hi), EC_EINVAL);
    assert_int_equal(ec_param_bounds(NULL, &lo, &hi), EC_EINVAL);
    assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
    u8_desc(&d, v, 2, 2, 2);
    assert_int_equal(ec_volume_create(ctx, &d, &vol), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes3, 3, 0, 0.0f, &tf),
                     EC_OK);

    assert_int_equal(ec_param_bounds("leaf_size", &lo, &hi), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, (int32_t)hi, &p2), EC_OK);
    assert_int_equal(ec_pyramid_destroy(p2), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, (int32_t)hi + 1, &p2), EC_EINVAL);
    assert_int_equal(ec_pyramid_build(ctx, vol, (int32_t)lo, &pyr), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, (int32_t)lo - 1, &p2), EC_EINVAL);

    assert_int_equal(ec_param_bounds("tf_entries", &lo, &hi), EC_OK);
    {
        ec_tf *t2 = NULL;
        static const float tab[12] = {0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1};
        assert_int_equal(ec_tf_create(ctx, tab, (int32_t)lo, 0, 1, 0, &t2), EC_OK);
        ec_tf_destroy(t2);
        assert_int_equal(ec_tf_create(ctx, tab, (int32_t)lo - 1, 0, 1, 0, &t2),
                         EC_EINVAL);
        assert_int_equal(ec_tf_create(ctx, tab, (int32_t)hi + 1, 0, 1, 0, &t2),
                         EC_EINVAL);
    }

    ec_render_desc_init(&rd);
    assert_int_equal(ec_param_bounds("width", &lo, &hi), EC_OK);
    rd.width = (int32_t)hi + 1;
    rd.height = 1;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_EINVAL);
    rd.width = (int32_t)hi;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_destroy(r), EC_OK);
    assert_int_equal(ec_param_bounds("n_threads", &lo, &hi), EC_OK);
    rd.width = 4;
    rd.height = 4;
    rd.n_threads = (int32_t)hi + 1;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_EINVAL);
    rd.n_threads = (int32_t)lo - 1;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_EINVAL);
    rd.n_threads = 1;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    assert_int_equal(ec_render_set_tf(r, tf), EC_OK);

    cam_at(&cam, 0.5f, 0.5f, -3.0f);
    ec_settings_init(&st);
    assert_int_equal(ec_param_bounds("fov_deg", &lo, &hi), EC_OK);
    cam.fov_deg = (float)hi;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_OK);
    cam.fov_deg = nextafterf((float)hi, 200.0f);
    assert_int_equal(ec_render_check(r, &cam, &st), EC_EINVAL);
    cam.fov_deg = (float)lo;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_OK);
    cam.fov_deg = nextafterf((float)lo, 0.0f);
    assert_int_equal(ec_render_check(r, &cam, &st), EC_EINVAL);
    cam.fov_deg = 60.0f;
    assert_int_equal(ec_param_bounds("ns", &lo, &hi), EC_OK);
    st.ns = (int32_t)hi;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_OK);
    st.ns = (int32_t)hi * 2;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_EINVAL);
    st.ns = 4;
    assert_int_equal(ec_param_bounds("ert_eps", &lo, &hi), EC_OK);
    st.ert_eps = (float)hi;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_OK);
    st.ert_eps = 1.0f;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_EINVAL);
    st.ert_eps = (float)lo;
    assert_int_equal(ec_render_check(r, &cam, &st), EC_OK);
    assert_int_equal(ec_param_bounds("eye", &lo, &hi), EC_OK);
    cam.eye[0] = (float)hi;
    assert_int_equal(ec_camera_ray(&cam, 4, 4, 0, 0, dir), EC_OK);
    cam.eye[0] = nextafterf((float)hi, INFINITY);
    assert_int_equal(ec_camera_ray(&cam, 4, 4, 0, 0, dir), EC_EINVAL);

    assert_int_equal(ec_param_bounds("origin", &lo, &hi), EC_OK);
    {
        ec_volume *v2 = NULL;
        d.origin[1] = (float)hi;
        assert_int_equal(ec_volume_create(ctx, &d, &v2), EC_OK);
        assert_int_equal(ec_volume_destroy(v2), EC_OK);
        d.origin[1] = nextafterf((float)hi, INFINITY);
        assert_int_equal(ec_volume_create(ctx, &d, &v2), EC_EINVAL);
        d.origin[1] = 0.0f;
        assert_int_equal(ec_param_bounds("spacing", &lo, &hi), EC_OK);
        d.spacing[2] = (float)hi;
        assert_int_equal(ec_volume_create(ctx, &d, &v2), EC_OK);
        assert_int_equal(ec_volume_destroy(v2), EC_OK);
        d.spacing[2] = nextafterf((float)hi, INFINITY);
        assert_int_equal(ec_volume_create(ctx, &d, &v2), EC_EINVAL);
        assert_int_equal(ec_param_bounds("nx", &lo, &hi), EC_OK);
        assert_true(lo == 2 && hi == EC_DIM_MAX_DEFAULT);
    }
    assert_int_equal(ec_render_destroy(r), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_pyramid_destroy(pyr), EC_OK);
    assert_int_equal(ec_volume_destroy(vol), EC_OK);
    ec_ctx_destroy(ctx);
}

/* A caller built against an older, smaller struct: the *_init_size
 * functions write no byte past the caller's size, record that size, and
 * the library reads no further (the fields it lacks keep their defaults). */
typedef struct padded_settings {
    ec_settings s;
    unsigned char guard[64];
} padded_settings;

static void check_guard(const unsigned char *p, size_t from, size_t to)
{
    size_t i;
    for (i = from; i < to; i++)
        if (p[i] != 0xab) fail_msg("byte %zu written past the caller's size", i);
}

static void test_old_structs(void **state)
{
    static uint8_t v[8] = {0, 50, 100, 150, 200, 250, 30, 90};
    padded_settings ps;
    const size_t old = offsetof(ec_settings, gradient); /* before gradient */
    ec_settings full;
    unsigned char buf[256];
    scene sc;
    ec_camera cam;
    float img[2][4 * 9];
    (void)state;

    memset(&ps, 0xab, sizeof ps);
    ec_settings_init_size(&ps.s, old);
    check_guard((const unsigned char *)&ps, old, sizeof ps);
    assert_int_equal(ps.s.struct_size, old);
    ec_settings_init(&full);
    assert_int_equal(full.struct_size, sizeof full);
    assert_memory_equal((const unsigned char *)&ps.s + sizeof(size_t),
                        (const unsigned char *)&full + sizeof(size_t),
                        old - sizeof(size_t));

    /* every init: no byte past the given size; nothing below size_t */
    {
        size_t sizes[3] = {sizeof(size_t), 20, 40}, k;
        for (k = 0; k < 3; k++) {
            memset(buf, 0xab, sizeof buf);
            ec_ctx_desc_init_size((ec_ctx_desc *)(void *)buf, sizes[k]);
            check_guard(buf, sizes[k], sizeof buf);
            memset(buf, 0xab, sizeof buf);
            ec_volume_desc_init_size((ec_volume_desc *)(void *)buf, sizes[k]);
            check_guard(buf, sizes[k], sizeof buf);
            memset(buf, 0xab, sizeof buf);
            ec_render_desc_init_size((ec_render_desc *)(void *)buf, sizes[k]);
            check_guard(buf, sizes[k], sizeof buf);
            memset(buf, 0xab, sizeof buf);
            ec_settings_init_size((ec_settings *)(void *)buf, sizes[k]);
            check_guard(buf, sizes[k], sizeof buf);
        }
        /* a size below sizeof(size_t) (struct_size does not fit): no
         * byte written, with a 32-bit size_t as with a 64-bit one */
        for (k = 0; k < sizeof(size_t); k++) {
            memset(buf, 0xab, sizeof buf);
            ec_ctx_desc_init_size((ec_ctx_desc *)(void *)buf, k);
            ec_volume_desc_init_size((ec_volume_desc *)(void *)buf, k);
            ec_render_desc_init_size((ec_render_desc *)(void *)buf, k);
            ec_settings_init_size((ec_settings *)(void *)buf, k);
            check_guard(buf, 0, sizeof buf);
        }
        /* a newer, larger struct: the rest is zeroed */
        memset(buf, 0xab, sizeof buf);
        ec_settings_init_size((ec_settings *)(void *)buf, sizeof(ec_settings) + 16);
        {
            size_t i;
            for (i = sizeof(ec_settings); i < sizeof(ec_settings) + 16; i++)
                assert_int_equal(buf[i], 0);
            check_guard(buf, sizeof(ec_settings) + 16, sizeof buf);
        }
    }

    /* the short settings render as the defaults do */
    scene_open(&sc, v, 2, 3, 3, 0);
    cam_at(&cam, 0.5f, 0.5f, -3.0f);
    memset(&ps.s.gradient, 0x7f, sizeof ps.s.gradient); /* not the caller's */
    assert_int_equal(ec_render_run(sc.r, &cam, &ps.s, NULL, NULL, NULL), EC_OK);
    memcpy(img[0], ec_render_output(sc.r, EC_OUT_RGBA), sizeof img[0]);
    assert_int_equal(ec_render_run(sc.r, &cam, &full, NULL, NULL, NULL), EC_OK);
    memcpy(img[1], ec_render_output(sc.r, EC_OUT_RGBA), sizeof img[1]);
    assert_memory_equal(img[0], img[1], sizeof img[0]);
    scene_close(&sc);
}

/* Caller-provided output buffers with a row stride: the image is the
 * renderer's own, bit for bit, the padding is untouched, the level
 * callback sees the caller's buffer and stride, and NULL goes back. */
typedef struct out_seen {
    const float *rgba;
    size_t stride;
    int calls;
} out_seen;

static int32_t out_cb(void *user, const ec_level_info *info)
{
    out_seen *o = user;
    o->rgba = info->rgba;
    o->stride = info->rgba_stride;
    o->calls++;
    return 0;
}

static void test_set_output(void **state)
{
    enum { N = 12, W = 9, H = 7, PADF = 3 };
    static uint8_t v[N * N * N];
    const size_t rs = 4 * W + PADF, zs = W + PADF; /* floats a row */
    float *rgba = malloc(sizeof(float) * rs * H);
    float *z = malloc(sizeof(float) * zs * H);
    float own_rgba[4 * W * H], own_z[W * H];
    scene sc;
    ec_render *r;
    ec_camera cam;
    ec_settings st;
    out_seen seen;
    int i, x, y;
    (void)state;
    assert_non_null(rgba);
    assert_non_null(z);
    for (i = 0; i < N * N * N; i++) v[i] = (uint8_t)((i * 2654435761u) >> 24);
    scene_open(&sc, v, N, W, H, EC_OUT_RGBA | EC_OUT_DEPTH);
    r = sc.r;
    cam_at(&cam, 5.5f, 5.5f, -8.0f);
    ec_settings_init(&st);
    st.ns = 4;
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    memcpy(own_rgba, ec_render_output(r, EC_OUT_RGBA), sizeof own_rgba);
    memcpy(own_z, ec_render_output(r, EC_OUT_DEPTH), sizeof own_z);

    for (i = 0; i < (int)(rs * H); i++) rgba[i] = -7.0f;
    for (i = 0; i < (int)(zs * H); i++) z[i] = -7.0f;
    assert_int_equal(ec_render_set_output(r, EC_OUT_RGBA, rgba,
                                          rs * sizeof(float)), EC_OK);
    assert_int_equal(ec_render_set_output(r, EC_OUT_DEPTH, z,
                                          zs * sizeof(float)), EC_OK);
    memset(&seen, 0, sizeof seen);
    assert_int_equal(ec_render_run(r, &cam, &st, out_cb, &seen, NULL), EC_OK);
    assert_true(seen.calls == 3 && seen.rgba == rgba &&
                seen.stride == rs * sizeof(float));
    assert_ptr_equal(ec_render_output(r, EC_OUT_RGBA), rgba);
    for (y = 0; y < H; y++) {
        assert_memory_equal(rgba + (size_t)y * rs, own_rgba + 4 * W * y,
                            4 * W * sizeof(float));
        assert_memory_equal(z + (size_t)y * zs, own_z + W * y,
                            W * sizeof(float));
        for (x = 0; x < PADF; x++) {
            assert_true(rgba[(size_t)y * rs + 4 * W + (size_t)x] == -7.0f);
            assert_true(z[(size_t)y * zs + W + (size_t)x] == -7.0f);
        }
    }
    /* refusals */
    assert_int_equal(ec_render_set_output(r, EC_OUT_SKIP, z, 0), EC_EINVAL);
    assert_int_equal(ec_render_set_output(r, EC_OUT_RGBA | EC_OUT_DEPTH, z, 0),
                     EC_EINVAL);
    assert_int_equal(ec_render_set_output(r, EC_OUT_DEPTH, z,
                                          (W - 1) * sizeof(float)), EC_EINVAL);
    assert_int_equal(ec_render_set_output(r, EC_OUT_DEPTH, z, W * 4 + 2),
                     EC_EINVAL);
    assert_int_equal(ec_render_set_output(r, EC_OUT_DEPTH,
                                          (float *)(void *)((char *)z + 2), 0),
                     EC_EINVAL);
    /* back to the renderer's own buffers */
    assert_int_equal(ec_render_set_output(r, EC_OUT_RGBA, NULL, 0), EC_OK);
    assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    assert_true(ec_render_output(r, EC_OUT_RGBA) != rgba);
    assert_memory_equal(ec_render_output(r, EC_OUT_RGBA), own_rgba,
                        sizeof own_rgba);
    scene_close(&sc);
    free(rgba);
    free(z);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_destroy_in_use),
        cmocka_unit_test(test_render_memory_limit),
        cmocka_unit_test(test_deep_pyramid),
        cmocka_unit_test(test_tf_denormal_bounds),
        cmocka_unit_test(test_check_agrees_with_run),
        cmocka_unit_test(test_camera_ray),
        cmocka_unit_test(test_param_bounds),
        cmocka_unit_test(test_old_structs),
        cmocka_unit_test(test_set_output),
#if HAVE_MMAP && EC_HAVE_SIMD && (SIZE_MAX > 0xffffffffu)
        cmocka_unit_test(test_isa_reported),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
