/* SPDX-License-Identifier: MIT */
/*
 * Internal declarations shared by the core modules (and by the tests and
 * benchmarks, which link the static library). Non-static internal symbols
 * use the ec__ prefix; the shared object exports only ec_*.
 */
#ifndef EC_INTERNAL_H
#define EC_INTERNAL_H

#include "endocast.h"
#include "ec_deps.h"

#define EC_MSG_SIZE 256

/* SIMD kernels of the sampling loop (src/simd/): x86 with GCC or Clang,
 * unless built with -DEC_NO_SIMD (make SIMD=0). */
#if !defined(EC_NO_SIMD) && (defined(__x86_64__) || defined(__i386__)) && \
    defined(__GNUC__)
#define EC_HAVE_SIMD 1
#else
#define EC_HAVE_SIMD 0
#endif

/* ------------------------------------------------------------ atomics */

/* The in-use flag of a renderer and the user counts of volumes and
 * pyramids are touched from the threads that call the API. With GCC and
 * Clang they are atomic; another C99 compiler gets plain loads and stores
 * (misuse across threads is then not detected, misuse from a callback
 * still is). */
#if defined(__GNUC__) || defined(__clang__)
static inline int ec__flag_try(int32_t *f)
{
    return __atomic_exchange_n(f, 1, __ATOMIC_ACQUIRE) == 0;
}
static inline void ec__flag_clear(int32_t *f)
{
    __atomic_store_n(f, 0, __ATOMIC_RELEASE);
}
static inline void ec__count_add(int32_t *c, int32_t d)
{
    (void)__atomic_add_fetch(c, d, __ATOMIC_ACQ_REL);
}
static inline int32_t ec__count_get(const int32_t *c)
{
    return __atomic_load_n(c, __ATOMIC_ACQUIRE);
}
#else
static inline int ec__flag_try(int32_t *f)
{
    if (*f) return 0;
    *f = 1;
    return 1;
}
static inline void ec__flag_clear(int32_t *f) { *f = 0; }
static inline void ec__count_add(int32_t *c, int32_t d) { *c += d; }
static inline int32_t ec__count_get(const int32_t *c) { return *c; }
#endif

/* ---------------------------------------------------------------- ctx */

struct ec_ctx {
    ec_allocator alloc;
    ec_error_fn error_fn;
    void *error_user;
    uint64_t max_volume_bytes;
    uint64_t max_render_bytes;
    int32_t max_dim;
    char msg[EC_MSG_SIZE];
};

/* The end of every *_init_size: copies the defaults in full (full_size
 * bytes) into the caller's struct of size bytes, zeroing what the caller
 * has beyond full_size, and sets its struct_size (the first field) to
 * size. Nothing is written when size < sizeof(size_t). */
void ec__init_copy(void *dst, size_t size, const void *full, size_t full_size);

/* The default allocator: posix_memalign and free. */
void ec__libc_allocator(ec_allocator *a);
/* For the I/O part: the ctx's allocator, and a failure reported to the
 * ctx (last error and hook). */
void ec__ctx_allocator(const ec_ctx *ctx, ec_allocator *a);
void ec__ctx_report(ec_ctx *ctx, ec_status s, const char *msg);

void *ec__alloc(const ec_ctx *ctx, size_t size);
void *ec__calloc(const ec_ctx *ctx, size_t n, size_t size);
void ec__free(const ec_ctx *ctx, void *p);
/* Checked size_t multiply: 0 on overflow, else 1 and *out = a*b. */
int ec__mul_ok(size_t a, size_t b, size_t *out);

/* Records msg (printf-style) in buf and calls the ctx hook; returns s. */
ec_status ec__fail(const ec_ctx *ctx, char *buf, ec_status s, const char *fmt,
                   ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
#define EC_CTX_FAIL(ctx, s, ...) ec__fail((ctx), (ctx)->msg, (s), __VA_ARGS__)

/* ------------------------------------------------------------- volume */

struct ec_volume {
    ec_ctx *ctx;
    int32_t n[3];
    int32_t type;
    size_t elem;             /* bytes a voxel */
    float s[3];              /* spacing */
    float o[3];              /* origin */
    const unsigned char *data;
    size_t row, slice;       /* byte strides */
    void *owned;             /* copy, or NULL when borrowed */
    float vmin, vmax;        /* value range of all voxels */
    int32_t users;           /* pyramids built on it (atomic) */
};

#if defined(__GNUC__)
#define EC_INLINE static inline __attribute__((always_inline))
#else
#define EC_INLINE static inline
#endif

/* The voxel of a type at p as float (exact for u8/u16/i16/f32). */
EC_INLINE float ec__vox_ty(const unsigned char *p, int32_t type)
{
    switch (type) {
    case EC_U8: return (float)*p;
    case EC_U16: { uint16_t x; ec_memcpy(&x, p, 2); return (float)x; }
    case EC_I16: { int16_t x; ec_memcpy(&x, p, 2); return (float)x; }
    default: { float x; ec_memcpy(&x, p, 4); return x; }
    }
}

/* Voxel value as float (exact for u8/u16/i16/f32). */
static inline float ec__voxel(const ec_volume *v, int32_t i, int32_t j,
                              int32_t k)
{
    return ec__vox_ty(v->data + (size_t)i * v->elem + (size_t)j * v->row +
                      (size_t)k * v->slice, v->type);
}

/* Cell index along one axis of a domain coordinate (u >= 0). */
static inline int32_t ec__cell(float u, int32_t n)
{
    int32_t i = (int32_t)u;       /* u >= 0: truncation is floor */
    return i > n - 2 ? n - 2 : i;
}

#define EC__LERP(a, b, f) ((a) + (f) * ((b) - (a)))

/* The 8 corners of cell (i, j, k) as floats: c[x + 2y + 4z] (x neighbours
 * are adjacent in memory in every layout). type is v->type, passed
 * separately so that a caller with a constant type gets a loop specialized
 * for it. */
EC_INLINE void ec__corners_ty(const ec_volume *v, int32_t type, int32_t i,
                              int32_t j, int32_t k, float c[8])
{
    const unsigned char *p = v->data + (size_t)i * v->elem +
                             (size_t)j * v->row + (size_t)k * v->slice;
    const size_t dy = v->row, dz = v->slice;
    const unsigned char *q0 = p, *q1 = p + dy, *q2 = p + dz, *q3 = p + dz + dy;
    switch (type) {
    case EC_U8:
        c[0] = (float)q0[0]; c[1] = (float)q0[1];
        c[2] = (float)q1[0]; c[3] = (float)q1[1];
        c[4] = (float)q2[0]; c[5] = (float)q2[1];
        c[6] = (float)q3[0]; c[7] = (float)q3[1];
        break;
#define EC__LOAD16(T)                                                   \
    do {                                                                \
        T x[8];                                                         \
        int q;                                                          \
        ec_memcpy(x + 0, q0, 4); ec_memcpy(x + 2, q1, 4);               \
        ec_memcpy(x + 4, q2, 4); ec_memcpy(x + 6, q3, 4);               \
        for (q = 0; q < 8; q++) c[q] = (float)x[q];                     \
    } while (0)
    case EC_U16: EC__LOAD16(uint16_t); break;
    case EC_I16: EC__LOAD16(int16_t); break;
#undef EC__LOAD16
    default:
        ec_memcpy(c + 0, q0, 8); ec_memcpy(c + 2, q1, 8);
        ec_memcpy(c + 4, q2, 8); ec_memcpy(c + 6, q3, 8);
        break;
    }
}

static inline void ec__corners(const ec_volume *v, int32_t i, int32_t j,
                               int32_t k, float c[8])
{
    ec__corners_ty(v, v->type, i, j, k, c);
}

/* SPEC 1 trilinear interpolation at a domain point (each 0 <= u <= n-1):
 * a + f*(b - a), x, then y, then z. The one definition every method uses. */
EC_INLINE float ec__sample_ty(const ec_volume *v, int32_t type, float ux,
                              float uy, float uz)
{
    int32_t i = ec__cell(ux, v->n[0]);
    int32_t j = ec__cell(uy, v->n[1]);
    int32_t k = ec__cell(uz, v->n[2]);
    float fx = ux - (float)i, fy = uy - (float)j, fz = uz - (float)k;
    float c[8], x00, x10, x01, x11, y0, y1;
    ec__corners_ty(v, type, i, j, k, c);
    x00 = EC__LERP(c[0], c[1], fx);
    x10 = EC__LERP(c[2], c[3], fx);
    x01 = EC__LERP(c[4], c[5], fx);
    x11 = EC__LERP(c[6], c[7], fx);
    y0 = EC__LERP(x00, x10, fy);
    y1 = EC__LERP(x01, x11, fy);
    return EC__LERP(y0, y1, fz);
}

static inline float ec__sample(const ec_volume *v, float ux, float uy, float uz)
{
    return ec__sample_ty(v, v->type, ux, uy, uz);
}

/* SPEC 1 trilinear interpolation at voxel coordinate u, which must lie in
 * the domain [0, n-1]^3. Lerp is a + f*(b - a); x, then y, then z. */
float ec__trilinear(const ec_volume *v, const float u[3]);

/* ------------------------------------------------------------ pyramid */

/* Levels of the largest pyramid: an axis of INT32_MAX voxels with leaf 2
 * has 2^30 leaf blocks, 31 levels; the classification's AND pyramid over
 * the padded block grid (2^30 + 2 blocks) takes one more. */
#define EC_PYR_MAX_LEVELS 34

struct ec_pyramid {
    ec_ctx *ctx;
    const ec_volume *vol;
    int32_t leaf;                 /* leaf block edge, cells */
    int32_t nc[3];                /* cells per axis: n-1 */
    int32_t n_levels;             /* level 0 = leaves .. last = root */
    int32_t nb[EC_PYR_MAX_LEVELS][3]; /* blocks per axis per level */
    size_t off[EC_PYR_MAX_LEVELS];    /* first block of each level */
    size_t n_blocks;              /* all levels */
    float *mm;                    /* min, max per block (2 floats) */
    int32_t users;                /* renderers created on it (atomic) */
};

/* ----------------------------------------------------------------- tf */

struct ec_tf {
    ec_ctx *ctx;
    int32_t m;
    float lo, hi, l_ref;
    float *rgba;                  /* m*4, uncorrected */
};

/* Opacity-corrected table (SPEC 2) for step dt and reference length l_ref:
 * 1 - (1-a)^(dt/l_ref) in double, stored as float; results below FLT_MIN
 * are stored as 0 so that classification and sampling agree whatever the
 * denormal mode. out holds m*4 floats. */
void ec__tf_correct(const float *rgba, int32_t m, double dt, double l_ref,
                    float *out);

/* The opacity pairs of a corrected table (ec__tfmap.alpha2): out[2i] =
 * table[4i+3], out[2i+1] = table[4i+7] for i < m-1; out holds 2m floats. */
void ec__tf_alpha_pairs(const float *table, int32_t m, float *out);

/* The mapping parameters used by every method: x = (v - lo) * scale,
 * scale = (float)((m-1) / (hi-lo)) computed in double. */
typedef struct ec__tfmap {
    const float *table;           /* corrected, m*4 */
    const float *alpha2;          /* [2m], [2m+1]: opacities of entries m
                                     and m+1 (m <= M-2), the pair one
                                     lookup reads */
    int32_t m;
    float lo, scale, xmax;        /* xmax = m-1 */
} ec__tfmap;

static inline float ec__tf_x(const ec__tfmap *t, float v)
{
    float x = (v - t->lo) * t->scale;
    if (!(x > 0.0f)) x = 0.0f;    /* also maps -0 to 0 */
    if (x > t->xmax) x = t->xmax;
    return x;
}

static inline int32_t ec__tf_index(const ec__tfmap *t, float x)
{
    int32_t mi = (int32_t)x;      /* x >= 0: truncation is floor */
    if (mi > t->m - 2) mi = t->m - 2;
    return mi;
}

/* Interpolated corrected RGBA of scalar v (SPEC 2). */
static inline void ec__tf_eval(const ec__tfmap *t, float v, float out[4])
{
    float x = ec__tf_x(t, v);
    int32_t mi = ec__tf_index(t, x);
    float w = x - (float)mi, w1 = 1.0f - w;
    const float *e0 = t->table + 4 * (size_t)mi, *e1 = e0 + 4;
    out[0] = w1 * e0[0] + w * e1[0];
    out[1] = w1 * e0[1] + w * e1[1];
    out[2] = w1 * e0[2] + w * e1[2];
    out[3] = w1 * e0[3] + w * e1[3];
}

/* The corrected opacity of scalar v alone: channel 3 of ec__tf_eval, by
 * the same operations. */
static inline float ec__tf_alpha(const ec__tfmap *t, float v)
{
    float x = ec__tf_x(t, v);
    int32_t mi = ec__tf_index(t, x);
    float w = x - (float)mi, w1 = 1.0f - w;
    const float *e0 = t->table + 4 * (size_t)mi;
    return w1 * e0[3] + w * e0[7];
}

/* ------------------------------------------------------------- camera */

typedef struct ec__camera {
    float e[3], f[3], r[3], u[3];  /* eye, forward, right, true up */
    float t, a;                    /* tan(fov/2), W/H */
    int32_t w, h;
} ec__camera;

/* Validates and sets up the camera basis (SPEC 3). msg gets the reason. */
ec_status ec__camera_setup(ec__camera *c, const ec_camera *cam, int32_t w,
                           int32_t h, const char **why);
/* Unit ray direction of pixel (x, y). */
void ec__camera_dir(const ec__camera *c, int32_t x, int32_t y, float d[3]);

/* ---------------------------------------------------------- shading */

typedef struct ec__shade {
    int32_t on;
    float ka, kd, ks, shininess, k1, k2;
    int32_t ipow;          /* shininess as an integer 0..256 for powers by
                              squaring, -1 if it is not one */
    int32_t att;           /* 1: distance attenuation (k1 or k2 not 0) */
} ec__shade;

/* Sets the choices derived from the parameters: ipow, the shininess as an
 * exponent for powers by squaring (an integer 0..256) or -1 for powf, and
 * att. One choice for every ISA and precision, so that they give the same
 * bits; made once a frame. */
static inline void ec__shade_derive(ec__shade *sh)
{
    const float e = sh->shininess;
    /* the range test first: casting a float beyond int32 is undefined */
    sh->ipow = e >= 0.0f && e <= 256.0f && e == (float)(int32_t)e
               ? (int32_t)e : -1;
    sh->att = sh->k1 != 0.0f || sh->k2 != 0.0f;
}

/* SPEC 4: shaded colour of a sample with TF colour rgb at voxel coordinate
 * u (in the domain), ray direction d (world), distance t. sh's ipow and
 * att are not read: they are derived from its parameters. */
void ec__shade_sample(const ec_volume *v, const ec__shade *sh, const float u[3],
                      const float d[3], float t, const float rgb[3],
                      float out[3]);

/* SPEC 5: one front-to-back compositing step (premultiplied). */
static inline void ec__composite(float acc[4], float alpha, const float rgb[3])
{
    float w = (1.0f - acc[3]) * alpha;
    acc[0] += w * rgb[0];
    acc[1] += w * rgb[1];
    acc[2] += w * rgb[2];
    acc[3] += w;
}

#endif /* EC_INTERNAL_H */
