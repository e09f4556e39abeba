/* SPDX-License-Identifier: MIT */
/*
 * Public API contract: every error path returns its status code (NULL
 * arguments, bad dims and limits, bad types and spacings, non-finite data,
 * bad strides, bad leaf sizes, bad transfer functions, cameras and
 * settings, call order), error messages and the error hook, status and
 * method names, versions, destroy(NULL), option-struct sizes, and
 * allocation: a test allocator that fails the Nth call (EC_ENOMEM, no
 * leak, clean destruction) and proof that a frame allocates nothing.
 */
#include "ec_test.h"
#include "pyramid.h"
#include "tf.h"

/* ---------------------------------------------------------- error hook */

typedef struct hook {
    int calls;
    ec_status last;
    char msg[512];
} hook;

static void hook_fn(void *user, ec_status s, const char *msg)
{
    hook *h = user;
    h->calls++;
    h->last = s;
    snprintf(h->msg, sizeof h->msg, "%s", msg ? msg : "(null)");
}

typedef struct fx {
    ec_ctx *ctx;
    hook h;
} fx;

static int setup(void **state)
{
    fx *f = calloc(1, sizeof *f);
    ec_ctx_desc d;
    if (!f) return -1;
    ec_ctx_desc_init(&d);
    d.error_fn = hook_fn;
    d.error_user = &f->h;
    if (ec_ctx_create(&d, &f->ctx) != EC_OK) return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fx *f = *state;
    ec_ctx_destroy(f->ctx);
    free(f);
    return 0;
}

static int is_code(ec_status s, ec_status a, ec_status b) { return s == a || s == b; }

/* Checks a failed setup call: the code, and that the ctx message and the
 * hook agree (when the call could reach the ctx). */
#define EXPECT_CTX(f, call, code)                                                     \
    do {                                                                              \
        int calls0_ = (f)->h.calls;                                                   \
        ec_status rc_ = (call);                                                       \
        if (rc_ != (code))                                                            \
            fail_msg("%s: got %d (%s), want %d (%s)", #call, (int)rc_,                \
                     ec_status_str(rc_), (int)(code), ec_status_str(code));           \
        if ((f)->h.calls != calls0_ + 1 || (f)->h.last != rc_)                        \
            fail_msg("%s: error hook called %d times, status %d", #call,              \
                     (f)->h.calls - calls0_, (int)(f)->h.last);                       \
        if (strcmp((f)->h.msg, ec_ctx_last_error((f)->ctx)) != 0 ||                   \
            ec_ctx_last_error((f)->ctx)[0] == 0)                                      \
            fail_msg("%s: hook message '%s' vs last error '%s'", #call, (f)->h.msg,   \
                     ec_ctx_last_error((f)->ctx));                                    \
    } while (0)

/* For non-finite inputs the header allows EC_ENONFINITE or EC_EINVAL. */
#define EXPECT_CTX2(f, call, code1, code2)                                            \
    do {                                                                              \
        int calls0_ = (f)->h.calls;                                                   \
        ec_status rc_ = (call);                                                       \
        if (!is_code(rc_, (code1), (code2)))                                          \
            fail_msg("%s: got %d (%s), want %d or %d", #call, (int)rc_,               \
                     ec_status_str(rc_), (int)(code1), (int)(code2));                 \
        if ((f)->h.calls != calls0_ + 1 || (f)->h.last != rc_)                        \
            fail_msg("%s: error hook not called", #call);                             \
    } while (0)

/* ------------------------------------------------------------ helpers */

static uint8_t vox8[6 * 5 * 4];

static void vdesc(ec_volume_desc *d)
{
    size_t i;
    for (i = 0; i < sizeof vox8; i++) vox8[i] = (uint8_t)(i * 7);
    ec_volume_desc_init(d);
    d->nx = 6;
    d->ny = 5;
    d->nz = 4;
    d->type = EC_U8;
    d->spacing[0] = d->spacing[1] = d->spacing[2] = 1.0f;
    d->data = vox8;
}

static const float nodes4[] = {
    0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
    50.0f, 0.0f, 0.0f, 0.0f, 0.0f,
    120.0f, 1.0f, 0.5f, 0.2f, 0.6f,
    255.0f, 1.0f, 1.0f, 1.0f, 1.0f};

typedef struct objs {
    ec_volume *vol;
    ec_pyramid *pyr;
    ec_tf *tf;
    ec_render *r;
} objs;

static void make_objs(fx *f, objs *o, uint32_t outputs, uint32_t methods)
{
    ec_volume_desc d;
    ec_render_desc rd;
    memset(o, 0, sizeof *o);
    vdesc(&d);
    assert_int_equal(ec_volume_create(f->ctx, &d, &o->vol), EC_OK);
    assert_int_equal(ec_pyramid_build(f->ctx, o->vol, 0, &o->pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(f->ctx, nodes4, 4, 64, 0.0f, &o->tf), EC_OK);
    ec_render_desc_init(&rd);
    rd.width = 5;
    rd.height = 3;
    rd.outputs = outputs;
    rd.methods = methods;
    assert_int_equal(ec_render_create(f->ctx, o->pyr, &rd, &o->r), EC_OK);
}

static void free_objs(objs *o)
{
    ec_render_destroy(o->r);
    ec_tf_destroy(o->tf);
    ec_pyramid_destroy(o->pyr);
    ec_volume_destroy(o->vol);
}

static void good_cam(ec_camera *c)
{
    c->eye[0] = 2.5f; c->eye[1] = 2.0f; c->eye[2] = -5.0f;
    c->forward[0] = 0.0f; c->forward[1] = 0.0f; c->forward[2] = 1.0f;
    c->up[0] = 0.0f; c->up[1] = 1.0f; c->up[2] = 0.0f;
    c->fov_deg = 60.0f;
}

/* -------------------------------------------------------------- tests */

static void test_version(void **state)
{
    char buf[32];
    (void)state;
    assert_int_equal(ec_version_number(), EC_VERSION_NUMBER);
    assert_int_equal(EC_VERSION_NUMBER,
                     EC_VERSION_MAJOR * 10000 + EC_VERSION_MINOR * 100 + EC_VERSION_PATCH);
    snprintf(buf, sizeof buf, "%d.%d.%d", EC_VERSION_MAJOR, EC_VERSION_MINOR, EC_VERSION_PATCH);
    assert_non_null(ec_version_string());
    assert_string_equal(ec_version_string(), buf);
}

static void test_status_str(void **state)
{
    static const ec_status unknown[] = {-1, 12, 13, 100, 1000, INT32_MIN, INT32_MAX};
    ec_status a, b;
    size_t i;
    (void)state;
    for (a = EC_OK; a <= EC_ETHREAD; a++) {
        const char *s = ec_status_str(a);
        assert_non_null(s);
        assert_true(s[0] != 0);
        assert_string_not_equal(s, "unknown status");
        for (b = EC_OK; b < a; b++) assert_string_not_equal(s, ec_status_str(b));
    }
    for (i = 0; i < sizeof unknown / sizeof unknown[0]; i++) {
        assert_non_null(ec_status_str(unknown[i]));
        assert_string_equal(ec_status_str(unknown[i]), "unknown status");
    }
}

static void test_method_names(void **state)
{
    static const char *const names[6] = {"brute", "block", "ideal", "progressive_paper",
                                         "progressive", "distance"};
    int32_t m, got;
    (void)state;
    assert_int_equal(EC_BRUTE, 0);
    assert_int_equal(EC_PROGRESSIVE, 4);
    assert_int_equal(EC_DISTANCE, 5);
    assert_int_equal(EC_N_METHODS, 6);
    for (m = EC_BRUTE; m < EC_N_METHODS; m++) {
        assert_non_null(ec_method_name(m));
        assert_string_equal(ec_method_name(m), names[m]);
        got = -7;
        assert_int_equal(ec_method_from_name(ec_method_name(m), &got), EC_OK);
        assert_int_equal(got, m);
    }
    assert_null(ec_method_name(-1));
    assert_null(ec_method_name(EC_N_METHODS));
    assert_null(ec_method_name(INT32_MAX));
    assert_int_equal(ec_method_from_name("bogus", &got), EC_EINVAL);
    assert_int_equal(ec_method_from_name("", &got), EC_EINVAL);
    assert_int_equal(ec_method_from_name("brute ", &got), EC_EINVAL);
    assert_int_equal(ec_method_from_name("progressive_", &got), EC_EINVAL);
    assert_int_equal(ec_method_from_name("distanc", &got), EC_EINVAL);
    assert_int_equal(ec_method_from_name(NULL, &got), EC_EINVAL);
    assert_int_equal(ec_method_from_name("brute", NULL), EC_EINVAL);
}

/* ISA names both ways, and which ISAs this build and CPU run: AArch64
 * builds with SIMD always have NEON (and auto picks it), x86 never. */
static void test_isa_names(void **state)
{
    static const char *const names[5] = {"auto", "scalar", "sse41", "avx2", "neon"};
    int32_t i, got;
    (void)state;
    assert_int_equal(EC_ISA_NEON, 4);
    for (i = EC_ISA_AUTO; i <= EC_ISA_NEON; i++) {
        assert_non_null(ec_isa_name(i));
        assert_string_equal(ec_isa_name(i), names[i]);
        got = -7;
        assert_int_equal(ec_isa_from_name(names[i], &got), EC_OK);
        assert_int_equal(got, i);
    }
    assert_null(ec_isa_name(-1));
    assert_null(ec_isa_name(EC_ISA_NEON + 1));
    assert_int_equal(ec_isa_from_name("neo", &got), EC_EINVAL);
    assert_int_equal(ec_isa_from_name("neon ", &got), EC_EINVAL);
    assert_int_equal(ec_isa_from_name(NULL, &got), EC_EINVAL);
    assert_true(ec_isa_supported(EC_ISA_SCALAR));
    assert_false(ec_isa_supported(EC_ISA_NEON + 1));
    assert_true(ec_isa_supported(ec_isa_best()));
#if defined(__aarch64__) && !defined(EC_NO_SIMD)
    assert_true(ec_isa_supported(EC_ISA_NEON));
    assert_int_equal(ec_isa_best(), EC_ISA_NEON);
#else
    assert_false(ec_isa_supported(EC_ISA_NEON));
#endif
#if !defined(__x86_64__) && !defined(__i386__)
    assert_false(ec_isa_supported(EC_ISA_SSE41));
    assert_false(ec_isa_supported(EC_ISA_AVX2));
#endif
}

static void test_destroy_null(void **state)
{
    (void)state;
    ec_ctx_destroy(NULL);
    ec_volume_destroy(NULL);
    ec_pyramid_destroy(NULL);
    ec_tf_destroy(NULL);
    ec_render_destroy(NULL);
}

static void test_ctx(void **state)
{
    ec_ctx_desc d;
    ec_ctx *ctx = NULL;
    (void)state;
    assert_int_equal(ec_ctx_create(NULL, NULL), EC_EINVAL);
    assert_int_equal(ec_ctx_create(NULL, &ctx), EC_OK);
    assert_non_null(ctx);
    assert_non_null(ec_ctx_last_error(ctx));
    assert_string_equal(ec_ctx_last_error(ctx), "");
    ec_ctx_destroy(ctx);
    ec_ctx_desc_init(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_null(d.allocator.alloc);
    assert_int_equal(d.max_volume_bytes, 0);
    assert_int_equal(d.max_dim, 0);
    assert_int_equal(ec_ctx_create(&d, NULL), EC_EINVAL);
    d.struct_size = 0;
    assert_int_equal(ec_ctx_create(&d, &ctx), EC_EINVAL);
}

static void test_volume_errors(void **state)
{
    fx *f = *state;
    ec_volume_desc d;
    ec_volume *v = NULL;
    int a;
    vdesc(&d);
    assert_string_equal(ec_ctx_last_error(f->ctx), "");
    assert_int_equal(ec_volume_create(NULL, &d, &v), EC_EINVAL);
    EXPECT_CTX(f, ec_volume_create(f->ctx, NULL, &v), EC_EINVAL);
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, NULL), EC_EINVAL);
    d.data = NULL;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.data = vox8;
    d.struct_size = 0;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.struct_size = sizeof d;
    /* dims: zero, negative, one */
    for (a = 0; a < 3; a++) {
        static const int32_t bad[3] = {0, -1, 1};
        int i;
        for (i = 0; i < 3; i++) {
            int32_t *p = a == 0 ? &d.nx : a == 1 ? &d.ny : &d.nz, keep = *p;
            *p = bad[i];
            EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
            *p = keep;
        }
    }
    /* bad types */
    {
        static const int32_t bad[4] = {0, 5, -1, 99};
        int i;
        for (i = 0; i < 4; i++) {
            d.type = bad[i];
            EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
        }
        d.type = EC_U8;
    }
    /* spacing */
    for (a = 0; a < 3; a++) {
        static const float bad[] = {0.0f, -0.0f, -1.0f, 0.99e-4f, 1.01e4f, 1e30f};
        size_t i;
        for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            d.spacing[a] = bad[i];
            EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
        }
        d.spacing[a] = NAN;
        EXPECT_CTX2(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE, EC_EINVAL);
        d.spacing[a] = INFINITY;
        EXPECT_CTX2(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE, EC_EINVAL);
        d.spacing[a] = -INFINITY;
        EXPECT_CTX2(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE, EC_EINVAL);
        /* the range ends are accepted */
        d.spacing[a] = EC_SPACING_MIN;
        assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
        ec_volume_destroy(v);
        d.spacing[a] = EC_SPACING_MAX;
        assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
        ec_volume_destroy(v);
        d.spacing[a] = 1.0f;
        /* a non-finite origin can't place the volume */
        d.origin[a] = NAN;
        EXPECT_CTX2(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE, EC_EINVAL);
        d.origin[a] = INFINITY;
        EXPECT_CTX2(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE, EC_EINVAL);
        d.origin[a] = 0.0f;
    }
    /* unknown flags */
    d.flags = 1u << 5;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.flags = 0;
    /* the valid descriptor still works, and out is written */
    v = NULL;
    assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
    assert_non_null(v);
    ec_volume_destroy(v);
}

static void test_volume_limits(void **state)
{
    fx *f = *state;
    ec_volume_desc d;
    ec_volume *v = NULL;
    ec_ctx_desc cd;
    ec_ctx *c2 = NULL;
    fx f2;
    static uint16_t big[10 * 10 * 10];
    /* dims > default max_dim (32768) */
    vdesc(&d);
    d.flags = EC_VOLUME_BORROW;
    d.nx = 32769;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EOVERFLOW);
    d.nx = 6;
    d.nz = 40000;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EOVERFLOW);
    /* a ctx with max_dim 8 and max_volume_bytes 1000 */
    memset(&f2, 0, sizeof f2);
    ec_ctx_desc_init(&cd);
    cd.error_fn = hook_fn;
    cd.error_user = &f2.h;
    cd.max_dim = 8;
    cd.max_volume_bytes = 1000;
    assert_int_equal(ec_ctx_create(&cd, &c2), EC_OK);
    f2.ctx = c2;
    vdesc(&d);
    d.ny = 9;
    EXPECT_CTX(&f2, ec_volume_create(c2, &d, &v), EC_EOVERFLOW);
    d.ny = 5;
    d.nx = 8; /* 8*5*4 = 160 bytes: fine */
    d.data = big;
    assert_int_equal(ec_volume_create(c2, &d, &v), EC_OK);
    ec_volume_destroy(v);
    ec_ctx_destroy(c2);
    /* 10x10x10 u8 = 1000 bytes: at the limit; u16 = 2000: over */
    ec_ctx_desc_init(&cd);
    cd.error_fn = hook_fn;
    cd.error_user = &f2.h;
    cd.max_volume_bytes = 1000;
    assert_int_equal(ec_ctx_create(&cd, &c2), EC_OK);
    f2.ctx = c2;
    d.nx = d.ny = d.nz = 10;
    d.type = EC_U8;
    assert_int_equal(ec_volume_create(c2, &d, &v), EC_OK);
    ec_volume_destroy(v);
    d.type = EC_U16;
    EXPECT_CTX(&f2, ec_volume_create(c2, &d, &v), EC_EOVERFLOW);
    d.flags = EC_VOLUME_BORROW;
    EXPECT_CTX(&f2, ec_volume_create(c2, &d, &v), EC_EOVERFLOW);
    ec_ctx_destroy(c2);
    /* nx*ny*nz*elem overflowing size_t (max_dim raised) */
    ec_ctx_desc_init(&cd);
    cd.error_fn = hook_fn;
    cd.error_user = &f2.h;
    cd.max_dim = INT32_MAX;
    assert_int_equal(ec_ctx_create(&cd, &c2), EC_OK);
    f2.ctx = c2;
    d.nx = d.ny = d.nz = 1 << 21; /* 2^63 voxels */
    d.type = EC_F32;
    d.data = big;
    d.flags = EC_VOLUME_BORROW;
    EXPECT_CTX(&f2, ec_volume_create(c2, &d, &v), EC_EOVERFLOW);
    d.flags = 0;
    EXPECT_CTX(&f2, ec_volume_create(c2, &d, &v), EC_EOVERFLOW);
    d.nx = d.ny = d.nz = INT32_MAX;
    d.type = EC_U8;
    EXPECT_CTX(&f2, ec_volume_create(c2, &d, &v), EC_EOVERFLOW);
    /* strides that overflow: a quarter of size_t's range a row, so that
     * the 4 rows of a slice pass SIZE_MAX (2^62 with a 64-bit size_t,
     * 2^30 with a 32-bit one) */
    d.nx = 4;
    d.ny = 4;
    d.nz = 4;
    d.flags = EC_VOLUME_BORROW;
    d.row_stride = (SIZE_MAX >> 2) + 1;
    assert_true(!is_code(ec_volume_create(c2, &d, &v), EC_OK, EC_OK));
    d.row_stride = 0;
    d.slice_stride = (SIZE_MAX >> 2) + 1;
    assert_true(!is_code(ec_volume_create(c2, &d, &v), EC_OK, EC_OK));
    d.slice_stride = 0;
    ec_ctx_destroy(c2);
}

static void test_volume_f32_values(void **state)
{
    fx *f = *state;
    ec_volume_desc d;
    ec_volume *v = NULL;
    float vals[4 * 3 * 2];
    static const float bad_nf[3] = {NAN, INFINITY, -INFINITY};
    static const float bad_big[2] = {2e15f, -1.5e15f};
    int i, where, borrow;
    for (borrow = 0; borrow < 2; borrow++)
        for (where = 0; where < 24; where += 23) {
            ec_volume_desc_init(&d);
            d.nx = 4;
            d.ny = 3;
            d.nz = 2;
            d.type = EC_F32;
            d.spacing[0] = d.spacing[1] = d.spacing[2] = 0.5f;
            d.data = vals;
            d.flags = borrow ? EC_VOLUME_BORROW : 0;
            for (i = 0; i < 3; i++) {
                memset(vals, 0, sizeof vals);
                vals[where] = bad_nf[i];
                EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE);
            }
            for (i = 0; i < 2; i++) {
                memset(vals, 0, sizeof vals);
                vals[where] = bad_big[i];
                EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
            }
            memset(vals, 0, sizeof vals);
            vals[where] = EC_F32_MAX_ABS;
            vals[1] = -EC_F32_MAX_ABS;
            vals[2] = 1e-42f; /* denormals are finite */
            assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
            ec_volume_destroy(v);
        }
    {
        /* strided f32: padding bytes between rows are not voxels and are
         * not scanned */
        float buf[6 * 3 * 2];
        for (i = 0; i < 36; i++) buf[i] = (i % 6) >= 4 ? NAN : 1.0f;
        ec_volume_desc_init(&d);
        d.nx = 4;
        d.ny = 3;
        d.nz = 2;
        d.type = EC_F32;
        d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
        d.data = buf;
        d.row_stride = 6 * sizeof(float);
        for (borrow = 0; borrow < 2; borrow++) {
            d.flags = borrow ? EC_VOLUME_BORROW : 0;
            assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
            ec_volume_destroy(v);
        }
        buf[6 * 3 + 6 + 3] = NAN; /* a voxel: (3, 1, 1) */
        for (borrow = 0; borrow < 2; borrow++) {
            d.flags = borrow ? EC_VOLUME_BORROW : 0;
            EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_ENONFINITE);
        }
    }
}

static void test_volume_strides(void **state)
{
    fx *f = *state;
    ec_volume_desc d;
    ec_volume *v = NULL;
    static uint16_t buf[64 * 64];
    unsigned char *raw = (unsigned char *)buf;
    ec_volume_desc_init(&d);
    d.nx = 5;
    d.ny = 4;
    d.nz = 3;
    d.type = EC_U16;
    d.spacing[0] = d.spacing[1] = d.spacing[2] = 1.0f;
    d.data = buf;
    d.flags = EC_VOLUME_BORROW;
    /* packed, and explicit valid strides */
    assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
    ec_volume_destroy(v);
    d.row_stride = 10;
    d.slice_stride = 40;
    assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
    ec_volume_destroy(v);
    d.row_stride = 16;
    d.slice_stride = 0; /* ny * row_stride */
    assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
    ec_volume_destroy(v);
    /* row stride smaller than a row */
    d.row_stride = 8;
    d.slice_stride = 0;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.row_stride = 2;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    /* slice stride smaller than its rows */
    d.row_stride = 10;
    d.slice_stride = 38;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.row_stride = 16;
    d.slice_stride = 40;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    /* misaligned borrowed data and strides */
    d.row_stride = 0;
    d.slice_stride = 0;
    d.data = raw + 1;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.data = buf;
    d.row_stride = 11;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.row_stride = 10;
    d.slice_stride = 41;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.type = EC_F32;
    d.row_stride = 22; /* >= 20 but not a multiple of 4 */
    d.slice_stride = 0;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    d.row_stride = 0;
    d.data = raw + 2;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
    /* a copy may come from unaligned memory */
    d.flags = 0;
    memset(buf, 0, sizeof buf);
    assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
    ec_volume_destroy(v);
    /* a row stride smaller than a row is an error for copies too */
    d.data = buf;
    d.row_stride = 8;
    EXPECT_CTX(f, ec_volume_create(f->ctx, &d, &v), EC_EINVAL);
}

static void test_pyramid_errors(void **state)
{
    fx *f = *state;
    ec_volume_desc d;
    ec_volume *v = NULL;
    ec_pyramid *p = NULL;
    static const int32_t bad[] = {1, 33, -1, 64, INT32_MIN};
    static const int32_t good[] = {2, 3, 16, 31, 32};
    size_t i;
    vdesc(&d);
    assert_int_equal(ec_volume_create(f->ctx, &d, &v), EC_OK);
    assert_int_equal(ec_pyramid_build(NULL, v, 4, &p), EC_EINVAL);
    EXPECT_CTX(f, ec_pyramid_build(f->ctx, NULL, 4, &p), EC_EINVAL);
    EXPECT_CTX(f, ec_pyramid_build(f->ctx, v, 4, NULL), EC_EINVAL);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++)
        EXPECT_CTX(f, ec_pyramid_build(f->ctx, v, bad[i], &p), EC_EINVAL);
    for (i = 0; i < sizeof good / sizeof good[0]; i++) {
        assert_int_equal(ec_pyramid_build(f->ctx, v, good[i], &p), EC_OK);
        assert_int_equal(p->leaf, good[i]);
        ec_pyramid_destroy(p);
    }
    assert_int_equal(ec_pyramid_build(f->ctx, v, 0, &p), EC_OK);
    assert_int_equal(p->leaf, EC_LEAF_DEFAULT);
    ec_pyramid_destroy(p);
    ec_volume_destroy(v);
}

static void test_tf_errors(void **state)
{
    fx *f = *state;
    float t[4 * 4];
    ec_tf *tf = NULL;
    int i, c;
    for (i = 0; i < 16; i++) t[i] = 0.5f;
    assert_int_equal(ec_tf_create(NULL, t, 4, 0, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, NULL, 4, 0, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, 4, 0, 1, 0, NULL), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, 1, 0, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, 0, 0, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, -3, 0, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, 4, 1, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, 4, 2, 1, 0, &tf), EC_EINVAL);
    EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, NAN, 1, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, 0, NAN, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, -INFINITY, 1, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, 0, INFINITY, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, 0, 1, NAN, &tf), EC_ENONFINITE, EC_EINVAL);
    EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, 0, 1, INFINITY, &tf), EC_ENONFINITE, EC_EINVAL);
    for (c = 0; c < 4; c++) {
        t[4 * 2 + c] = NAN;
        EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, 0, 1, 0, &tf), EC_ENONFINITE, EC_EINVAL);
        t[4 * 2 + c] = INFINITY;
        EXPECT_CTX2(f, ec_tf_create(f->ctx, t, 4, 0, 1, 0, &tf), EC_ENONFINITE, EC_EINVAL);
        t[4 * 2 + c] = -0.25f; /* negative colour or opacity */
        EXPECT_CTX(f, ec_tf_create(f->ctx, t, 4, 0, 1, 0, &tf), EC_EINVAL);
        t[4 * 2 + c] = 0.5f;
    }
    t[4 * 3 + 3] = 1.0001f; /* opacity > 1 */
    EXPECT_CTX(f, ec_tf_create(f->ctx, t, 4, 0, 1, 0, &tf), EC_EINVAL);
    t[4 * 3 + 3] = 1.0f;
    t[4 * 3 + 0] = 7.0f; /* colour > 1 is allowed (finite, >= 0) */
    assert_int_equal(ec_tf_create(f->ctx, t, 4, 0, 1, 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    t[4 * 3 + 0] = 0.5f;
    assert_int_equal(ec_tf_create(f->ctx, t, 2, -1, 1, -5.0f, &tf), EC_OK); /* l_ref <= 0 */
    ec_tf_destroy(tf);
}

static void test_tf_nodes_errors(void **state)
{
    fx *f = *state;
    float n[5 * 4];
    ec_tf *tf = NULL;
    memcpy(n, nodes4, sizeof n);
    assert_int_equal(ec_tf_create_from_nodes(NULL, n, 4, 0, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, NULL, 4, 0, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, NULL), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 1, 0, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 0, 0, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, -2, 0, 0, &tf), EC_EINVAL);
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 1, 0, &tf), EC_EINVAL);
    /* unsorted */
    n[5] = 150.0f;
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_EINVAL);
    /* equal values (not strictly ascending) */
    n[5] = 120.0f;
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_EINVAL);
    n[5] = 0.0f;
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_EINVAL);
    n[5] = 50.0f;
    /* descending */
    {
        float dsc[10] = {10, 0, 0, 0, 0, 5, 1, 1, 1, 1};
        EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, dsc, 2, 0, 0, &tf), EC_EINVAL);
    }
    /* non-finite value or colour, opacity out of range */
    n[10] = NAN;
    EXPECT_CTX2(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    n[10] = 120.0f;
    n[15] = INFINITY;
    EXPECT_CTX2(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    n[15] = 255.0f;
    n[12] = NAN;
    EXPECT_CTX2(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_ENONFINITE, EC_EINVAL);
    n[12] = 0.5f;
    n[14] = 1.5f;
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_EINVAL);
    n[14] = -0.1f;
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_EINVAL);
    n[14] = 0.6f;
    n[11] = -1.0f;
    EXPECT_CTX(f, ec_tf_create_from_nodes(f->ctx, n, 4, 0, 0, &tf), EC_EINVAL);
    n[11] = 1.0f;
    assert_int_equal(ec_tf_create_from_nodes(f->ctx, n, 4, 2, 0, &tf), EC_OK);
    ec_tf_destroy(tf);
    assert_int_equal(ec_tf_create_from_nodes(f->ctx, n, 2, -1, 0, &tf), EC_OK);
    assert_int_equal(tf->m, 4096);
    ec_tf_destroy(tf);
}

static void test_render_create_errors(void **state)
{
    fx *f = *state;
    objs o;
    ec_render_desc rd;
    ec_render *r = NULL;
    make_objs(f, &o, 0, 0);
    ec_render_desc_init(&rd);
    assert_int_equal(rd.struct_size, sizeof rd);
    rd.width = 4;
    rd.height = 4;
    assert_int_equal(ec_render_create(NULL, o.pyr, &rd, &r), EC_EINVAL);
    EXPECT_CTX(f, ec_render_create(f->ctx, NULL, &rd, &r), EC_EINVAL);
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, NULL, &r), EC_EINVAL);
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, NULL), EC_EINVAL);
    rd.width = 0;
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    rd.width = -3;
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    rd.width = 4;
    rd.height = 0;
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    rd.height = INT32_MIN;
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    {
        /* an image too big to allocate or address */
        ec_status rc;
        rd.width = INT32_MAX;
        rd.height = INT32_MAX;
        rc = ec_render_create(f->ctx, o.pyr, &rd, &r);
        if (rc != EC_EINVAL && rc != EC_EOVERFLOW && rc != EC_ENOMEM)
            fail_msg("huge image: got %d", (int)rc);
    }
    rd.width = 4;
    rd.height = 4;
    rd.struct_size = 0;
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    rd.struct_size = sizeof rd;
    /* method bits: every one of the EC_N_METHODS, and no other */
    rd.methods = 1u << EC_N_METHODS;
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    rd.methods = 0x80000000u | EC_METHOD_BIT(EC_BRUTE);
    EXPECT_CTX(f, ec_render_create(f->ctx, o.pyr, &rd, &r), EC_EINVAL);
    rd.methods = EC_METHOD_BIT(EC_DISTANCE);
    assert_int_equal(ec_render_create(f->ctx, o.pyr, &rd, &r), EC_OK);
    ec_render_destroy(r);
    r = NULL;
    rd.methods = (1u << EC_N_METHODS) - 1u;
    assert_int_equal(ec_render_create(f->ctx, o.pyr, &rd, &r), EC_OK);
    ec_render_destroy(r);
    r = NULL;
    rd.methods = 0;
    assert_int_equal(ec_render_create(f->ctx, o.pyr, &rd, &r), EC_OK);
    /* outputs 0 means RGBA only */
    assert_non_null(ec_render_output(r, EC_OUT_RGBA));
    assert_null(ec_render_output(r, EC_OUT_DEPTH));
    assert_null(ec_render_output(r, EC_OUT_SKIP));
    assert_null(ec_render_output(r, 0));
    assert_string_equal(ec_render_last_error(r), "");
    {
        /* the default mask leaves out the distance map */
        ec_settings st;
        ec_camera cam = {{1, 1, 1}, {0, 0, 1}, {0, 1, 0}, 60.0f};
        ec_settings_init(&st);
        st.method = EC_DISTANCE;
        assert_int_equal(ec_render_set_tf(r, o.tf), EC_OK);
        assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
        st.method = EC_PROGRESSIVE;
        assert_int_equal(ec_render_run(r, &cam, &st, NULL, NULL, NULL), EC_OK);
    }
    ec_render_destroy(r);
    free_objs(&o);
}

static void test_render_run_errors(void **state)
{
    fx *f = *state;
    objs o;
    ec_camera cam, c;
    ec_settings st;
    int a;
    make_objs(f, &o, EC_OUT_RGBA | EC_OUT_DEPTH, 0);
    good_cam(&cam);
    ec_settings_init(&st);
    /* before a TF */
    assert_int_equal(ec_render_run(o.r, &cam, NULL, NULL, NULL, NULL), EC_ENOTF);
    assert_true(ec_render_last_error(o.r)[0] != 0);
    assert_int_equal(ec_render_set_tf(NULL, o.tf), EC_EINVAL);
    assert_int_equal(ec_render_set_tf(o.r, NULL), EC_EINVAL);
    assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
    /* the TF is copied: destroying it does not matter */
    ec_tf_destroy(o.tf);
    o.tf = NULL;
    assert_int_equal(ec_render_run(o.r, &cam, NULL, NULL, NULL, NULL), EC_OK);
    assert_int_equal(ec_render_run(NULL, &cam, &st, NULL, NULL, NULL), EC_EINVAL);

#define EXPECT_RUN(camp, stp, code)                                                      \
    do {                                                                                \
        int calls0_ = f->h.calls;                                                       \
        ec_status rc_ = ec_render_run(o.r, (camp), (stp), NULL, NULL, NULL);            \
        if (rc_ != (code))                                                              \
            fail_msg("line %d: run got %d (%s), want %d", __LINE__, (int)rc_,           \
                     ec_status_str(rc_), (int)(code));                                  \
        if (ec_render_last_error(o.r)[0] == 0)                                          \
            fail_msg("line %d: no renderer message", __LINE__);                         \
        if (f->h.calls != calls0_ + 1 || f->h.last != rc_ ||                            \
            strcmp(f->h.msg, ec_render_last_error(o.r)) != 0)                           \
            fail_msg("line %d: hook (%d calls, status %d, '%s') vs '%s'", __LINE__,     \
                     f->h.calls - calls0_, (int)f->h.last, f->h.msg,                    \
                     ec_render_last_error(o.r));                                        \
    } while (0)
#define EXPECT_RUN2(camp, stp)                                                           \
    do {                                                                                \
        ec_status rc_ = ec_render_run(o.r, (camp), (stp), NULL, NULL, NULL);            \
        if (rc_ != EC_EINVAL && rc_ != EC_ENONFINITE)                                   \
            fail_msg("line %d: run got %d (%s), want EINVAL or ENONFINITE", __LINE__,   \
                     (int)rc_, ec_status_str(rc_));                                     \
    } while (0)

    EXPECT_RUN(NULL, &st, EC_EINVAL);
    /* camera */
    c = cam;
    c.forward[0] = c.forward[1] = c.forward[2] = 0.0f;
    EXPECT_RUN(&c, &st, EC_EINVAL);
    c = cam;
    c.up[0] = c.up[1] = c.up[2] = 0.0f;
    EXPECT_RUN(&c, &st, EC_EINVAL);
    c = cam;
    c.up[0] = 0.0f; c.up[1] = 0.0f; c.up[2] = 3.0f; /* parallel */
    EXPECT_RUN(&c, &st, EC_EINVAL);
    c.up[2] = -0.5f; /* antiparallel */
    EXPECT_RUN(&c, &st, EC_EINVAL);
    {
        static const float fovs[] = {0.0f, 180.0f, -1.0f, 200.0f, -180.0f};
        size_t i;
        for (i = 0; i < sizeof fovs / sizeof fovs[0]; i++) {
            c = cam;
            c.fov_deg = fovs[i];
            EXPECT_RUN(&c, &st, EC_EINVAL);
        }
        c.fov_deg = NAN;
        EXPECT_RUN2(&c, &st);
        c.fov_deg = INFINITY;
        EXPECT_RUN2(&c, &st);
    }
    for (a = 0; a < 3; a++) {
        c = cam;
        c.eye[a] = NAN;
        EXPECT_RUN2(&c, &st);
        c.eye[a] = INFINITY;
        EXPECT_RUN2(&c, &st);
        c = cam;
        c.forward[a] = NAN;
        EXPECT_RUN2(&c, &st);
        c = cam;
        c.up[a] = -INFINITY;
        EXPECT_RUN2(&c, &st);
    }
    /* settings */
    {
        static const int32_t bad_ns[] = {3, 0, -4, 6, 12, 2 * EC_NS_MAX, INT32_MIN};
        size_t i;
        st.method = EC_PROGRESSIVE;
        for (i = 0; i < sizeof bad_ns / sizeof bad_ns[0]; i++) {
            st.ns = bad_ns[i];
            EXPECT_RUN(&cam, &st, EC_EINVAL);
        }
        st.ns = EC_NS_MAX;
        assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
        ec_settings_init(&st);
        st.step = -0.5f;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        st.step = NAN;
        EXPECT_RUN2(&cam, &st);
        st.step = INFINITY;
        EXPECT_RUN2(&cam, &st);
        ec_settings_init(&st);
        st.ert_eps = 1.0f;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        st.ert_eps = 1.5f;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        st.ert_eps = -0.01f;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        st.ert_eps = NAN;
        EXPECT_RUN2(&cam, &st);
        ec_settings_init(&st);
        st.method = EC_N_METHODS;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        st.method = -1;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        ec_settings_init(&st);
        st.struct_size = 0;
        EXPECT_RUN(&cam, &st, EC_EINVAL);
        ec_settings_init(&st);
        st.t_max = NAN;
        EXPECT_RUN2(&cam, &st);
        ec_settings_init(&st);
        st.shininess = NAN;
        EXPECT_RUN2(&cam, &st);
    }
    /* the renderer still works after all of that */
    ec_settings_init(&st);
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
    assert_non_null(ec_render_output(o.r, EC_OUT_DEPTH));
    assert_null(ec_render_output(o.r, EC_OUT_SKIP));
    free_objs(&o);
#undef EXPECT_RUN
#undef EXPECT_RUN2
}

/* A renderer made for some methods only refuses the others. */
static void test_render_method_mask(void **state)
{
    fx *f = *state;
    objs o;
    ec_camera cam;
    ec_settings st;
    ec_status rc;
    make_objs(f, &o, 0, EC_METHOD_BIT(EC_BRUTE) | EC_METHOD_BIT(EC_PROGRESSIVE));
    assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
    good_cam(&cam);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
    st.method = EC_PROGRESSIVE;
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
    st.method = EC_BLOCK;
    rc = ec_render_run(o.r, &cam, &st, NULL, NULL, NULL);
    assert_true(rc == EC_EINVAL || rc == EC_EBADSTATE);
    st.method = EC_PROGRESSIVE_PAPER;
    rc = ec_render_run(o.r, &cam, &st, NULL, NULL, NULL);
    assert_true(rc == EC_EINVAL || rc == EC_EBADSTATE);
    st.method = EC_DISTANCE;
    rc = ec_render_run(o.r, &cam, &st, NULL, NULL, NULL);
    assert_true(rc == EC_EINVAL || rc == EC_EBADSTATE);
    free_objs(&o);
    /* distance alone */
    make_objs(f, &o, 0, EC_METHOD_BIT(EC_DISTANCE));
    assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
    st.method = EC_DISTANCE;
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
    st.method = EC_BRUTE;
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
    free_objs(&o);
}

static void run_stats(objs *o, int32_t method, float step, ec_frame_stats *fs)
{
    ec_camera cam;
    ec_settings st;
    good_cam(&cam);
    ec_settings_init(&st);
    st.method = method;
    st.step = step;
    memset(fs, 0, sizeof *fs);
    fs->struct_size = sizeof *fs;
    assert_int_equal(ec_render_run(o->r, &cam, &st, NULL, NULL, fs), EC_OK);
}

/* classify_ms and distance_ms are > 0 exactly in the frame that redid the
 * classification or rebuilt the map; distance_bytes is the map's memory
 * whenever the renderer holds one. */
static void test_onetime_stats(void **state)
{
    static const float nodes_b[] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                    200.0f, 0.0f, 0.0f, 0.0f, 0.0f,
                                    255.0f, 1.0f, 1.0f, 1.0f, 1.0f};
    fx *f = *state;
    objs o;
    ec_tf *tf_b = NULL;
    ec_frame_stats fs;
    const uint64_t ncells = 5 * 4 * 3;
    uint64_t bytes;
    make_objs(f, &o, 0, EC_METHODS_ALL);
    assert_int_equal(ec_tf_create_from_nodes(f->ctx, nodes_b, 3, 64, 0.0f, &tf_b), EC_OK);
    assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
    /* the first frame classifies; the map waits for a distance frame */
    run_stats(&o, EC_BRUTE, 0.0f, &fs);
    assert_true(fs.classify_ms > 0.0);
    assert_true(fs.distance_ms == 0.0);
    bytes = fs.distance_bytes;
    assert_true(bytes >= ncells);
    run_stats(&o, EC_BLOCK, 0.0f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_ms == 0.0);
    run_stats(&o, EC_DISTANCE, 0.0f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_ms > 0.0);
    assert_true(fs.distance_bytes == bytes);
    run_stats(&o, EC_DISTANCE, 0.0f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_ms == 0.0);
    /* a new step that keeps the zero entries zero: nothing redone */
    run_stats(&o, EC_DISTANCE, 0.37f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_ms == 0.0);
    /* a new TF: both at the next distance frame */
    assert_int_equal(ec_render_set_tf(o.r, tf_b), EC_OK);
    run_stats(&o, EC_DISTANCE, 0.0f, &fs);
    assert_true(fs.classify_ms > 0.0);
    assert_true(fs.distance_ms > 0.0);
    assert_true(fs.distance_bytes == bytes);
    run_stats(&o, EC_PROGRESSIVE, 0.0f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_ms == 0.0);
    /* the same TF again is a new TF */
    assert_int_equal(ec_render_set_tf(o.r, tf_b), EC_OK);
    run_stats(&o, EC_PROGRESSIVE, 0.0f, &fs);
    assert_true(fs.classify_ms > 0.0);
    assert_true(fs.distance_ms == 0.0);
    run_stats(&o, EC_DISTANCE, 0.0f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_ms > 0.0);
    free_objs(&o);
    /* no distance in the mask: no map */
    make_objs(f, &o, 0, EC_METHOD_BIT(EC_BRUTE) | EC_METHOD_BIT(EC_PROGRESSIVE));
    assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
    run_stats(&o, EC_PROGRESSIVE, 0.0f, &fs);
    assert_true(fs.classify_ms > 0.0);
    assert_true(fs.distance_ms == 0.0);
    assert_true(fs.distance_bytes == 0);
    run_stats(&o, EC_BRUTE, 0.0f, &fs);
    assert_true(fs.classify_ms == 0.0);
    assert_true(fs.distance_bytes == 0);
    free_objs(&o);
    ec_tf_destroy(tf_b);
}

/* Option structs: fields past struct_size are defaulted, not read. */
static void test_struct_size(void **state)
{
    fx *f = *state;
    objs o;
    ec_camera cam;
    ec_settings st, small;
    float a[5 * 3 * 4], b[5 * 3 * 4];
    ec_frame_stats fs;
    make_objs(f, &o, 0, EC_METHODS_ALL);
    assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
    good_cam(&cam);
    ec_settings_init(&st);
    st.method = EC_BRUTE;
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
    memcpy(a, ec_render_output(o.r, EC_OUT_RGBA), sizeof a);
    memset(&small, 0xff, sizeof small); /* garbage past the size */
    small.struct_size = offsetof(ec_settings, ns);
    small.method = EC_BRUTE;
    assert_int_equal(ec_render_run(o.r, &cam, &small, NULL, NULL, NULL), EC_OK);
    memcpy(b, ec_render_output(o.r, EC_OUT_RGBA), sizeof b);
    assert_memory_equal(a, b, sizeof a);
    /* NULL settings are the defaults (progressive) */
    assert_int_equal(ec_render_run(o.r, &cam, NULL, NULL, NULL, NULL), EC_OK);
    assert_memory_equal(a, ec_render_output(o.r, EC_OUT_RGBA), sizeof a);
    /* frame stats: only struct_size bytes are written */
    memset(&fs, 0xab, sizeof fs);
    fs.struct_size = offsetof(ec_frame_stats, samples);
    assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, &fs), EC_OK);
    assert_int_equal(fs.rays, 15);
    {
        unsigned char *p = (unsigned char *)&fs + offsetof(ec_frame_stats, samples);
        size_t i;
        for (i = 0; i < sizeof fs - offsetof(ec_frame_stats, samples); i++)
            assert_int_equal(p[i], 0xab);
    }
    free_objs(&o);
}

/* Defaults documented in the header. */
static void test_defaults(void **state)
{
    ec_settings st;
    ec_render_desc rd;
    ec_volume_desc vd;
    (void)state;
    ec_settings_init(&st);
    assert_int_equal(st.struct_size, sizeof st);
    assert_int_equal(st.method, EC_PROGRESSIVE);
    assert_int_equal(st.ns, 4);
    assert_true(st.step == 0.0f);
    assert_true(st.ert_eps == 1.0f / 256.0f);
    assert_true(st.t_max == 0.0f);
    assert_true(st.ka == 0.2f && st.kd == 0.8f && st.ks == 0.2f && st.shininess == 20.0f);
    assert_true(st.k1 == 0.0f && st.k2 == 0.0f);
    ec_render_desc_init(&rd);
    assert_int_equal(rd.struct_size, sizeof rd);
    ec_volume_desc_init(&vd);
    assert_int_equal(vd.struct_size, sizeof vd);
    assert_int_equal(vd.flags, 0);
    assert_int_equal(vd.row_stride, 0);
    assert_int_equal(vd.slice_stride, 0);
    assert_true(vd.origin[0] == 0.0f && vd.origin[1] == 0.0f && vd.origin[2] == 0.0f);
}

/* ---------------------------------------------------------- allocator */

#define MAXPTR 4096

typedef struct talloc {
    long calls, fail_at, live;
    int bad_free, bad_align;
    void *ptr[MAXPTR];
    size_t n;
} talloc;

static void *ta_alloc(void *user, size_t size, size_t align)
{
    talloc *t = user;
    void *p = NULL;
    t->calls++;
    if (align == 0 || (align & (align - 1)) != 0 || align > 64) t->bad_align = 1;
    if (t->fail_at > 0 && t->calls == t->fail_at) return NULL;
    if (align < sizeof(void *)) align = sizeof(void *);
    if (posix_memalign(&p, align, size ? size : 1) != 0) return NULL;
    if (t->n < MAXPTR) t->ptr[t->n++] = p;
    t->live++;
    return p;
}

static void ta_free(void *user, void *p)
{
    talloc *t = user;
    size_t i;
    if (!p) return;
    for (i = 0; i < t->n; i++)
        if (t->ptr[i] == p) {
            t->ptr[i] = t->ptr[--t->n];
            t->live--;
            free(p);
            return;
        }
    t->bad_free = 1;
}

static const char *const step_names[] = {"ctx_create", "volume_create", "pyramid_build",
                                         "tf_create", "render_create", "set_tf",
                                         "render_run", "class_create", "set_class",
                                         "render_run_shared"};

/* Runs the whole set-up with the Nth allocation failing; returns the
 * failing step (-1: all succeeded). */
static int run_sequence(talloc *t, long fail_at, long *calls_used)
{
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_class *cl = NULL;
    ec_volume_desc vd;
    ec_render_desc rd;
    ec_camera cam;
    ec_settings st;
    ec_status rc = EC_OK;
    int step = -1;
    static uint16_t vox[12 * 10 * 9];
    size_t i;
    for (i = 0; i < sizeof vox / sizeof vox[0]; i++) vox[i] = (uint16_t)((i * 37) % 300);
    memset(t, 0, sizeof *t);
    t->fail_at = fail_at;
    ec_ctx_desc_init(&cd);
    cd.allocator.alloc = ta_alloc;
    cd.allocator.free = ta_free;
    cd.allocator.user = t;
    ec_volume_desc_init(&vd);
    vd.nx = 12;
    vd.ny = 10;
    vd.nz = 9;
    vd.type = EC_U16;
    vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
    vd.data = vox;
    ec_render_desc_init(&rd);
    rd.width = 9;
    rd.height = 7;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
    rd.methods = EC_METHODS_ALL;
    rd.n_threads = 2;
    good_cam(&cam);
    ec_settings_init(&st);
    st.ns = 4;
    if ((rc = ec_ctx_create(&cd, &ctx)) != EC_OK) { step = 0; goto out; }
    if ((rc = ec_volume_create(ctx, &vd, &vol)) != EC_OK) { step = 1; goto out; }
    if ((rc = ec_pyramid_build(ctx, vol, 2, &pyr)) != EC_OK) { step = 2; goto out; }
    if ((rc = ec_tf_create_from_nodes(ctx, nodes4, 4, 0, 0.0f, &tf)) != EC_OK) { step = 3; goto out; }
    if ((rc = ec_render_create(ctx, pyr, &rd, &r)) != EC_OK) { step = 4; goto out; }
    if ((rc = ec_render_set_tf(r, tf)) != EC_OK) { step = 5; goto out; }
    if ((rc = ec_render_run(r, &cam, &st, NULL, NULL, NULL)) != EC_OK) { step = 6; goto out; }
    if ((rc = ec_class_create(ctx, pyr, tf, 0.0f, rd.methods, &cl)) != EC_OK) { step = 7; goto out; }
    if ((rc = ec_render_set_class(r, cl)) != EC_OK) { step = 8; goto out; }
    if ((rc = ec_render_run(r, &cam, &st, NULL, NULL, NULL)) != EC_OK) { step = 9; goto out; }
out:
    if (step >= 0 && rc != EC_ENOMEM)
        fail_msg("allocation %ld failing: %s returned %d (%s), want EC_ENOMEM", fail_at,
                 step_names[step], (int)rc, ec_status_str(rc));
    *calls_used = t->calls;
    ec_render_destroy(r);
    ec_class_destroy(cl);
    ec_tf_destroy(tf);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_ctx_destroy(ctx);
    if (t->live != 0)
        fail_msg("allocation %ld failing (step %s): %ld allocations leaked", fail_at,
                 step >= 0 ? step_names[step] : "none", t->live);
    if (t->bad_free) fail_msg("allocation %ld failing: free of a foreign pointer", fail_at);
    if (t->bad_align) fail_msg("bad alignment requested");
    return step;
}

static void test_alloc_failures(void **state)
{
    talloc *t = malloc(sizeof *t);
    long n, used = 0, total;
    int step, seen[10] = {0};
    (void)state;
    assert_non_null(t);
    run_sequence(t, 0, &total);
    assert_true(total >= 6);
    if (getenv("EC_API_VERBOSE")) print_message("set-up makes %ld allocations\n", total);
    for (n = 1; n <= total + 1; n++) {
        step = run_sequence(t, n, &used);
        if (step < 0) {
            /* the failure was never reached: we are past the last call */
            assert_true(n > total);
            break;
        }
        seen[step] = 1;
    }
    assert_true(n == total + 1);
    /* every step but the frame allocates */
    assert_true(seen[0] && seen[1] && seen[2] && seen[3] && seen[4] && seen[5]);
    assert_false(seen[6]);
    /* the shared classification allocates at its creation only */
    assert_true(seen[7]);
    assert_false(seen[8] || seen[9]);
    free(t);
}

static int32_t count_cb(void *user, const ec_level_info *info)
{
    (void)info;
    ++*(int *)user;
    return 0;
}

/* ec_render_run allocates nothing, whatever the method. */
static void test_run_allocates_nothing(void **state)
{
    talloc *t = malloc(sizeof *t);
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL, *tf2 = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    static uint8_t vox[16 * 16 * 16];
    size_t i;
    int m, rep, calls = 0;
    long before;
    static const float nodes2[] = {0, 0, 0, 0, 0, 200, 0, 0, 0, 0, 255, 1, 1, 1, 1};
    (void)state;
    assert_non_null(t);
    memset(t, 0, sizeof *t);
    for (i = 0; i < sizeof vox; i++) vox[i] = (uint8_t)((i * 2654435761u) >> 24);
    ec_ctx_desc_init(&cd);
    cd.allocator.alloc = ta_alloc;
    cd.allocator.free = ta_free;
    cd.allocator.user = t;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_OK);
    ec_volume_desc_init(&vd);
    vd.nx = vd.ny = vd.nz = 16;
    vd.type = EC_U8;
    vd.spacing[0] = vd.spacing[1] = vd.spacing[2] = 1.0f;
    vd.data = vox;
    assert_int_equal(ec_volume_create(ctx, &vd, &vol), EC_OK);
    assert_int_equal(ec_pyramid_build(ctx, vol, 0, &pyr), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes4, 4, 0, 0.0f, &tf), EC_OK);
    assert_int_equal(ec_tf_create_from_nodes(ctx, nodes2, 3, 0, 0.0f, &tf2), EC_OK);
    ec_render_desc_init(&rd);
    rd.width = 13;
    rd.height = 11;
    rd.outputs = EC_OUT_RGBA | EC_OUT_DEPTH | EC_OUT_SKIP;
    rd.methods = EC_METHODS_ALL;
    rd.n_threads = 2;
    assert_int_equal(ec_render_create(ctx, pyr, &rd, &r), EC_OK);
    for (rep = 0; rep < 2; rep++) {
        assert_int_equal(ec_render_set_tf(r, rep ? tf2 : tf), EC_OK);
        before = t->calls;
        for (m = EC_BRUTE; m < EC_N_METHODS; m++) {
            ec_camera cam;
            ec_settings st;
            ec_frame_stats fs;
            int k;
            for (k = 0; k < 3; k++) {
                good_cam(&cam);
                cam.eye[0] += (float)k;
                cam.eye[2] = k == 2 ? 8.0f : -5.0f; /* also from inside */
                ec_settings_init(&st);
                st.method = m;
                st.ns = 8;
                st.step = k == 1 ? 0.3f : 0.0f; /* a new step re-corrects the table */
                memset(&fs, 0, sizeof fs);
                fs.struct_size = sizeof fs;
                assert_int_equal(ec_render_run(r, &cam, &st, k ? count_cb : NULL, &calls, &fs),
                                 EC_OK);
            }
        }
        if (t->calls != before)
            fail_msg("ec_render_run allocated %ld times", t->calls - before);
    }
    assert_true(calls > 0);
    ec_render_destroy(r);
    ec_tf_destroy(tf);
    ec_tf_destroy(tf2);
    ec_pyramid_destroy(pyr);
    ec_volume_destroy(vol);
    ec_ctx_destroy(ctx);
    assert_int_equal(t->live, 0);
    assert_false(t->bad_free);
    assert_false(t->bad_align);
    free(t);
}

/* A ctx with an allocator needs both functions. */
static void test_allocator_pair(void **state)
{
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    talloc t;
    (void)state;
    memset(&t, 0, sizeof t);
    ec_ctx_desc_init(&cd);
    cd.allocator.alloc = ta_alloc;
    cd.allocator.user = &t;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_EINVAL);
    cd.allocator.alloc = NULL;
    cd.allocator.free = ta_free;
    assert_int_equal(ec_ctx_create(&cd, &ctx), EC_EINVAL);
    assert_int_equal(t.live, 0);
}

/* The shared classification (ec_class): argument errors; a renderer
 * using one gives its own classification's images bit for bit in every
 * method, at the default step and at another; frames at a step the class
 * was not made for fail (run and check alike); it does not classify; the
 * life cycle (in use: not destroyed; the pyramid outlives it). */
static void test_class_api(void **state)
{
    fx *f = *state;
    objs o;
    ec_class *c = NULL, *c2 = NULL, *cb = NULL, *cx = NULL;
    ec_pyramid *pyr2 = NULL;
    ec_camera cam;
    ec_settings st;
    ec_frame_stats fs;
    float own_rgba[5 * 3 * 4], own_z[5 * 3];
    int32_t m, k;
    static const float steps[2] = {0.0f, 0.3f};
    make_objs(f, &o, EC_OUT_RGBA | EC_OUT_DEPTH, EC_METHODS_ALL);
    good_cam(&cam);
    assert_int_equal(ec_class_create(NULL, o.pyr, o.tf, 0.0f, 0, &c), EC_EINVAL);
    assert_int_equal(ec_class_create(f->ctx, NULL, o.tf, 0.0f, 0, &c), EC_EINVAL);
    assert_int_equal(ec_class_create(f->ctx, o.pyr, NULL, 0.0f, 0, &c), EC_EINVAL);
    assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, 0.0f, 0, NULL), EC_EINVAL);
    assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, NAN, 0, &c), EC_ENONFINITE);
    assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, -1.0f, 0, &c), EC_EINVAL);
    assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, 0.0f, 1u << EC_N_METHODS, &c),
                     EC_EINVAL);
    assert_null(c);
    assert_int_equal(ec_class_destroy(NULL), EC_OK);
    assert_int_equal(ec_render_set_class(NULL, NULL), EC_EINVAL);
    assert_int_equal(ec_render_set_class(o.r, NULL), EC_EINVAL);
    /* no cell bits for a renderer whose methods need them */
    assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, 0.0f,
                                     EC_METHOD_BIT(EC_BLOCK), &cb), EC_OK);
    assert_int_equal(ec_render_set_class(o.r, cb), EC_EINVAL);
    assert_non_null(strstr(ec_render_last_error(o.r), "cell bits"));
    /* another pyramid's */
    assert_int_equal(ec_pyramid_build(f->ctx, o.vol, 2, &pyr2), EC_OK);
    assert_int_equal(ec_class_create(f->ctx, pyr2, o.tf, 0.0f, 0, &cx), EC_OK);
    assert_int_equal(ec_render_set_class(o.r, cx), EC_EINVAL);
    assert_int_equal(ec_pyramid_destroy(pyr2), EC_EBADSTATE);
    assert_int_equal(ec_class_destroy(cx), EC_OK);
    assert_int_equal(ec_pyramid_destroy(pyr2), EC_OK);
    for (k = 0; k < 2; k++) {
        assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, steps[k], EC_METHODS_ALL, &c),
                         EC_OK);
        for (m = 0; m < EC_N_METHODS; m++) {
            ec_settings_init(&st);
            st.method = m;
            st.step = steps[k];
            assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
            assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_OK);
            memcpy(own_rgba, ec_render_output(o.r, EC_OUT_RGBA), sizeof own_rgba);
            memcpy(own_z, ec_render_output(o.r, EC_OUT_DEPTH), sizeof own_z);
            assert_int_equal(ec_render_set_class(o.r, c), EC_OK);
            memset(&fs, 0, sizeof fs);
            fs.struct_size = sizeof fs;
            assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, &fs), EC_OK);
            assert_true(fs.classify_ms == 0.0);
            /* the class's map: the renderer holds none, builds none */
            assert_true(fs.distance_ms == 0.0);
            assert_true(fs.distance_bytes == 0);
            assert_memory_equal(own_rgba, ec_render_output(o.r, EC_OUT_RGBA), sizeof own_rgba);
            assert_memory_equal(own_z, ec_render_output(o.r, EC_OUT_DEPTH), sizeof own_z);
            /* another step than the class's */
            st.step = steps[k] == 0.0f ? 0.25f : 0.0f;
            assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, NULL), EC_EINVAL);
            assert_non_null(strstr(ec_render_last_error(o.r), "ec_class_create"));
            assert_int_equal(ec_render_check(o.r, &cam, &st), EC_EINVAL);
        }
        /* in use: kept; the pyramid outlives it */
        assert_int_equal(ec_class_destroy(c), EC_EBADSTATE);
        assert_int_equal(ec_pyramid_destroy(o.pyr), EC_EBADSTATE);
        /* a class without the distance map, for a renderer with
         * distance in its mask: refused */
        assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, steps[k], 0, &c2), EC_OK);
        assert_int_equal(ec_render_set_class(o.r, c2), EC_EINVAL);
        assert_non_null(strstr(ec_render_last_error(o.r), "EC_DISTANCE"));
        assert_int_equal(ec_class_destroy(c2), EC_OK);
        /* a second class replaces the first (which is then free to go) */
        assert_int_equal(ec_class_create(f->ctx, o.pyr, o.tf, steps[k], EC_METHODS_ALL, &c2),
                         EC_OK);
        assert_int_equal(ec_render_set_class(o.r, c2), EC_OK);
        assert_int_equal(ec_class_destroy(c), EC_OK);
        /* back to the renderer's own: the class is let go, frames
         * classify again */
        assert_int_equal(ec_render_set_tf(o.r, o.tf), EC_OK);
        assert_int_equal(ec_class_destroy(c2), EC_OK);
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        assert_int_equal(ec_render_run(o.r, &cam, NULL, NULL, NULL, &fs), EC_OK);
        assert_true(fs.classify_ms > 0.0);
        /* with its own map again */
        assert_true(fs.distance_bytes > 0);
        ec_settings_init(&st);
        st.method = EC_DISTANCE;
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        assert_int_equal(ec_render_run(o.r, &cam, &st, NULL, NULL, &fs), EC_OK);
        assert_true(fs.distance_ms > 0.0);
        c = c2 = NULL;
    }
    /* a renderer that never had a TF renders with a class alone */
    {
        ec_render *r2 = NULL;
        ec_render_desc rd;
        ec_render_desc_init(&rd);
        rd.width = 5;
        rd.height = 3;
        rd.methods = EC_METHOD_BIT(EC_BLOCK);
        assert_int_equal(ec_render_create(f->ctx, o.pyr, &rd, &r2), EC_OK);
        ec_settings_init(&st);
        st.method = EC_BLOCK;
        assert_int_equal(ec_render_run(r2, &cam, &st, NULL, NULL, NULL), EC_ENOTF);
        assert_int_equal(ec_render_set_class(r2, cb), EC_OK);
        assert_int_equal(ec_render_run(r2, &cam, &st, NULL, NULL, NULL), EC_OK);
        assert_int_equal(ec_render_destroy(r2), EC_OK);
    }
    assert_int_equal(ec_class_destroy(cb), EC_OK);
    free_objs(&o);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_version),
        cmocka_unit_test(test_status_str),
        cmocka_unit_test(test_method_names),
        cmocka_unit_test(test_isa_names),
        cmocka_unit_test(test_destroy_null),
        cmocka_unit_test(test_ctx),
        cmocka_unit_test(test_defaults),
        cmocka_unit_test_setup_teardown(test_volume_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_volume_limits, setup, teardown),
        cmocka_unit_test_setup_teardown(test_volume_f32_values, setup, teardown),
        cmocka_unit_test_setup_teardown(test_volume_strides, setup, teardown),
        cmocka_unit_test_setup_teardown(test_pyramid_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_tf_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_tf_nodes_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_render_create_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_render_run_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_render_method_mask, setup, teardown),
        cmocka_unit_test_setup_teardown(test_onetime_stats, setup, teardown),
        cmocka_unit_test_setup_teardown(test_struct_size, setup, teardown),
        cmocka_unit_test_setup_teardown(test_class_api, setup, teardown),
        cmocka_unit_test(test_alloc_failures),
        cmocka_unit_test(test_run_allocates_nothing),
        cmocka_unit_test(test_allocator_pair),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
