/* SPDX-License-Identifier: MIT */
/*
 * libFuzzer target for the core API (`make fuzz`). The input bytes choose a
 * context (limits, an allocator that may fail), a volume (2..12 voxels a
 * side, every scalar type, contents, strides, copied or borrowed), a
 * pyramid (leaf 2..32), a transfer function (table or nodes), a renderer
 * (image up to 16x16, outputs, method mask, 1..3 threads) and a few frames
 * (camera, settings, level callbacks that may cancel). Every call must
 * return a known status, a failure must leave a message, and:
 *   - ec_render_check gives the status and message ec_render_run gives;
 *   - ec_camera_ray gives unit directions for the pixels of an accepted
 *     frame and refuses pixels outside the image;
 *   - an output rendered into the caller's buffer (ec_render_set_output,
 *     with row padding) has the bits of the renderer's own buffer and
 *     leaves the padding alone;
 *   - whenever a frame renders, brute force renders it again with the same
 *     settings, and every lossless method of the renderer's mask (block,
 *     ideal, progressive, distance) must give the same RGBA, A and Z bit
 *     for bit, end its rays where brute force does and keep S <= Z;
 *   - a strided or borrowed volume renders as its packed copy;
 *   - destroying a volume or pyramid still in use, and run / set_tf /
 *     destroy from inside a level callback, give EC_EBADSTATE and change
 *     nothing;
 *   - every byte taken from the ctx allocator is given back.
 * A failed check calls abort(). Invalid choices (out-of-range sizes,
 * non-finite numbers, unsupported ISAs, ...) are mixed in at low rates.
 */
#define _POSIX_C_SOURCE 200809L
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "endocast.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define CHECK(c)                                                           \
    do {                                                                   \
        if (!(c)) {                                                        \
            fprintf(stderr, "fuzz_api:%d: check failed: %s\n", __LINE__,   \
                    #c);                                                   \
            abort();                                                       \
        }                                                                  \
    } while (0)

#define N_OF(a) (sizeof(a) / sizeof((a)[0]))
#define MAX_SIDE 12
#define MAX_IMG 16
#define MAX_PIX (MAX_IMG * MAX_IMG)
/* Sample positions a render may cost (pixels times samples a ray). */
#define SAMPLE_BUDGET 24000.0

/* ----------------------------------------------------------- input bytes */

/* The input read front to back; once it is used up every read gives 0, so
 * index 0 of every choice table is the ordinary case. */
typedef struct src {
    const uint8_t *p;
    size_t n;
} src;

static uint32_t take8(src *s)
{
    if (s->n == 0) return 0;
    s->n--;
    return *s->p++;
}

static uint32_t take16(src *s)
{
    uint32_t a = take8(s);
    return a | take8(s) << 8;
}

static uint32_t take32(src *s)
{
    uint32_t a = take16(s);
    return a | take16(s) << 16;
}

/* 0 .. n-1 (n >= 1). */
static uint32_t below(src *s, uint32_t n)
{
    return n <= 256 ? take8(s) % n : take16(s) % n;
}

/* 1 with probability about k/256. */
static int chance(src *s, uint32_t k)
{
    return take8(s) < k;
}

static float pickf(src *s, const float *t, size_t n)
{
    return t[below(s, (uint32_t)n)];
}

static float bits_f32(uint32_t b)
{
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

/* -1 .. 1 in 255 steps. */
static float signed_unit(src *s)
{
    return ((float)take8(s) - 127.5f) / 127.5f;
}

/* Content noise when the input is short: splitmix64. */
static uint64_t mix(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double unit(uint64_t *x)
{
    return (double)(mix(x) >> 11) / 9007199254740992.0;
}

/* -------------------------------------------------------------- allocator */

typedef struct counting_alloc {
    long calls;
    long fail_at;   /* 0: never; else the call that fails */
    int fail_after; /* every call from fail_at on fails */
    long live;
} counting_alloc;

static void *ca_alloc(void *user, size_t size, size_t align)
{
    counting_alloc *a = (counting_alloc *)user;
    void *p = NULL;
    CHECK(align >= 1 && align <= 64 && (align & (align - 1)) == 0);
    a->calls++;
    if (a->fail_at > 0 &&
        (a->calls == a->fail_at || (a->fail_after && a->calls > a->fail_at)))
        return NULL;
    if (align < sizeof(void *)) align = sizeof(void *);
    if (posix_memalign(&p, align, size ? size : 1) != 0) return NULL;
    a->live++;
    return p;
}

static void ca_free(void *user, void *p)
{
    counting_alloc *a = (counting_alloc *)user;
    if (!p) return;
    a->live--;
    free(p);
}

typedef struct hook_state {
    long calls;
} hook_state;

static void error_hook(void *user, ec_status status, const char *msg)
{
    hook_state *h = (hook_state *)user;
    h->calls++;
    CHECK(status != EC_OK);
    CHECK(msg != NULL && msg[0] != '\0');
}

static void check_status(ec_status s)
{
    CHECK(s >= EC_OK && s <= EC_ETHREAD);
    CHECK(ec_status_str(s) != NULL);
}

static void check_ctx_status(const ec_ctx *ctx, ec_status s)
{
    check_status(s);
    if (s != EC_OK) {
        const char *m = ec_ctx_last_error(ctx);
        CHECK(m != NULL && m[0] != '\0');
    }
}

static void check_render_status(const ec_render *r, ec_status s)
{
    check_status(s);
    if (s != EC_OK) {
        const char *m = ec_render_last_error(r);
        CHECK(m != NULL && m[0] != '\0');
    }
}

/* ----------------------------------------------------------------- volume */

static size_t elem_of(int32_t type)
{
    return type == EC_U8 ? 1 : type == EC_F32 ? 4 : 2;
}

typedef struct vol_spec {
    int32_t n[3];
    int32_t type; /* may be invalid */
    float sp[3], org[3];
    double lo, hi; /* value domain of the content */
    size_t elem;
    unsigned char *packed; /* nx*ny*nz*elem bytes */
    unsigned char *buf;    /* the caller's buffer (strided) */
    size_t buf_bytes;
    size_t row_stride, slice_stride, offset;
    uint32_t flags;
    int strided; /* buf differs from a packed copy */
} vol_spec;

static void put_value(unsigned char *dst, int32_t type, double v)
{
    switch (type) {
    case EC_U8: {
        uint8_t x = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : floor(v + 0.5));
        memcpy(dst, &x, 1);
        break;
    }
    case EC_U16: {
        uint16_t x = (uint16_t)(v < 0 ? 0 : v > 65535 ? 65535 : floor(v + 0.5));
        memcpy(dst, &x, 2);
        break;
    }
    case EC_I16: {
        int16_t x = (int16_t)(v < -32768 ? -32768
                              : v > 32767 ? 32767
                                          : floor(v + 0.5));
        memcpy(dst, &x, 2);
        break;
    }
    default: {
        float x = (float)v;
        memcpy(dst, &x, 4);
        break;
    }
    }
}

/* Voxel values into v->packed from the chosen content. */
static void make_content(src *s, vol_spec *v)
{
    const int32_t nx = v->n[0], ny = v->n[1], nz = v->n[2];
    const size_t nv = (size_t)nx * ny * nz;
    uint64_t seed = take32(s);
    uint32_t mode = below(s, 7);
    /* an invalid type is filled as bytes */
    const int32_t type = v->elem == 1 ? EC_U8 : v->type;
    double bg, fg;
    size_t i;
    int32_t x, y, z;

    /* domain of the type */
    switch (type) {
    case EC_U8: v->lo = 0; v->hi = 255; break;
    case EC_U16: v->lo = 0; v->hi = 65535; break;
    case EC_I16: v->lo = -32768; v->hi = 32767; break;
    default: {
        static const float scale[] = {1.0f, 1000.0f, 1e-3f, 1e15f, 1e-40f,
                                      1e-30f, 4096.0f};
        float sc = pickf(s, scale, N_OF(scale));
        v->lo = chance(s, 96) ? -sc : 0.0;
        v->hi = sc;
        break;
    }
    }
    bg = v->lo + (v->hi - v->lo) * (double)take8(s) / 255.0;
    fg = v->lo + (v->hi - v->lo) * (double)take8(s) / 255.0;

    for (i = 0; i < nv; i++) put_value(v->packed + i * v->elem, type, bg);

    switch (mode) {
    case 0: { /* a few balls */
        uint32_t k, nb = 1 + below(s, 4);
        for (k = 0; k < nb; k++) {
            double cx = unit(&seed) * (nx - 1), cy = unit(&seed) * (ny - 1),
                   cz = unit(&seed) * (nz - 1);
            double r = 0.5 + unit(&seed) * 4.0;
            double val = v->lo + (v->hi - v->lo) * unit(&seed);
            for (z = 0; z < nz; z++)
                for (y = 0; y < ny; y++)
                    for (x = 0; x < nx; x++) {
                        double d = sqrt((x - cx) * (x - cx) +
                                        (y - cy) * (y - cy) +
                                        (z - cz) * (z - cz));
                        if (d <= r) {
                            double w = 1.0 - d / r;
                            size_t at = ((size_t)z * ny + y) * nx + x;
                            put_value(v->packed + at * v->elem, type,
                                      bg + (val - bg) * w);
                        }
                    }
        }
        break;
    }
    case 1: /* raw bytes of the input (f32: any bit pattern) */
        for (i = 0; i < nv * v->elem; i++) v->packed[i] = (unsigned char)take8(s);
        break;
    case 2: /* noise over the domain */
        for (i = 0; i < nv; i++)
            put_value(v->packed + i * v->elem, type,
                      v->lo + (v->hi - v->lo) * unit(&seed));
        break;
    case 3: /* constant */
        break;
    case 4: { /* single voxels on the background */
        uint32_t k, np = 1 + below(s, 6);
        for (k = 0; k < np; k++) {
            size_t at = (size_t)(mix(&seed) % nv);
            put_value(v->packed + at * v->elem, type, fg);
        }
        break;
    }
    case 5: /* the extremes of the domain, in planes */
        for (z = 0; z < nz; z++)
            for (y = 0; y < ny; y++)
                for (x = 0; x < nx; x++) {
                    size_t at = ((size_t)z * ny + y) * nx + x;
                    int which = (int)((x + 2 * y + 3 * z + (int)(seed & 7)) % 3);
                    put_value(v->packed + at * v->elem, type,
                              which == 0 ? v->lo : which == 1 ? v->hi : fg);
                }
        break;
    default: /* a slab along one axis */
    {
        int axis = (int)(seed % 3);
        int32_t at0 = (int32_t)(mix(&seed) % (uint64_t)v->n[axis]);
        for (z = 0; z < nz; z++)
            for (y = 0; y < ny; y++)
                for (x = 0; x < nx; x++) {
                    int32_t c = axis == 0 ? x : axis == 1 ? y : z;
                    if (c == at0) {
                        size_t at = ((size_t)z * ny + y) * nx + x;
                        put_value(v->packed + at * v->elem, type, fg);
                    }
                }
        break;
    }
    }
    /* a value range for the TF even when the bytes were raw */
    if (type == EC_F32 && mode == 1) {
        v->lo = -1000.0;
        v->hi = 1000.0;
    }
}

/* Chooses the volume, builds the packed voxels and the caller's buffer.
 * Returns 0 if out of memory (the input is then skipped). */
static int make_volume(src *s, vol_spec *v)
{
    static const int32_t types[] = {EC_U8, EC_U16, EC_I16, EC_F32, EC_U8,
                                    EC_U16, EC_I16, EC_F32, 0, 5};
    static const float base_sp[] = {1.0f, 0.5f, 2.0f, 0.3f, 3.7f, 1e-4f,
                                    1e4f, 0.0f, -1.0f, 9e-5f, 2e4f};
    static const float mul_sp[] = {1.0f, 1.0f, 0.5f, 2.0f, 0.75f, 4.0f};
    static const float orgs[] = {0.0f, -5.0f, 3.25f, 1e7f, -1e7f, 1.5e7f};
    float sp0;
    size_t row, slice, nv;
    uint32_t smode;
    int a;
    int32_t i, j, k;

    memset(v, 0, sizeof *v);
    for (a = 0; a < 3; a++) v->n[a] = 2 + (int32_t)below(s, MAX_SIDE - 1);
    if (chance(s, 4)) v->n[below(s, 3)] = (int32_t)below(s, 2); /* 0 or 1 */
    v->type = types[below(s, N_OF(types) - 2 * !chance(s, 8))];
    v->elem = (v->type >= EC_U8 && v->type <= EC_F32) ? elem_of(v->type) : 1;
    sp0 = chance(s, 32) ? pickf(s, base_sp, N_OF(base_sp))
                        : pickf(s, base_sp, 5);
    for (a = 0; a < 3; a++) {
        v->sp[a] = sp0 * pickf(s, mul_sp, N_OF(mul_sp));
        if (v->sp[a] > 1e4f) v->sp[a] = 1e4f * (chance(s, 16) ? 2.0f : 1.0f);
        if (v->sp[a] > 0.0f && v->sp[a] < 1e-4f && !chance(s, 16))
            v->sp[a] = 1e-4f;
        v->org[a] = chance(s, 16) ? pickf(s, orgs, N_OF(orgs))
                                  : (float)((int32_t)take8(s) - 128) * 0.25f;
    }
    if (chance(s, 3)) v->sp[below(s, 3)] = NAN;
    if (chance(s, 3)) v->org[below(s, 3)] = INFINITY;

    {
        int32_t vn[3];
        for (a = 0; a < 3; a++) vn[a] = v->n[a] < 2 ? 2 : v->n[a];
        nv = (size_t)vn[0] * vn[1] * vn[2];
        v->packed = (unsigned char *)calloc(nv, v->elem);
        if (!v->packed) return 0;
        {
            int32_t keep[3];
            memcpy(keep, v->n, sizeof keep);
            memcpy(v->n, vn, sizeof vn);
            make_content(s, v);
            memcpy(v->n, keep, sizeof keep);
        }
    }

    /* layout of the caller's buffer */
    row = (size_t)(v->n[0] < 2 ? 2 : v->n[0]) * v->elem;
    smode = below(s, 8);
    v->row_stride = 0;
    v->slice_stride = 0;
    v->offset = 0;
    v->flags = 0;
    switch (smode) {
    case 0: case 1: break;                 /* packed */
    case 2: v->row_stride = row + v->elem * (1 + below(s, 4)); break;
    case 3: v->slice_stride = row * (size_t)(v->n[1] < 2 ? 2 : v->n[1]) +
                              v->elem * (1 + below(s, 9)); break;
    case 4:                                /* both padded */
        v->row_stride = row + v->elem * (1 + below(s, 3));
        v->slice_stride = v->row_stride * (size_t)(v->n[1] < 2 ? 2 : v->n[1]) +
                          v->elem * below(s, 5);
        break;
    case 5: v->row_stride = row + 1 + below(s, 3); break; /* unaligned */
    case 6: v->offset = 1 + below(s, 3); break;           /* unaligned data */
    default:                                              /* too small */
        if (chance(s, 128)) v->row_stride = row - 1;
        else v->slice_stride = row;
        break;
    }
    if (chance(s, 128)) v->flags |= EC_VOLUME_BORROW;
    if (chance(s, 2)) v->flags |= 1u << (1 + below(s, 31));
    v->strided = v->row_stride != 0 || v->slice_stride != 0 || v->offset != 0;

    {
        size_t rs = v->row_stride ? v->row_stride : row;
        size_t ny = (size_t)(v->n[1] < 2 ? 2 : v->n[1]);
        size_t nz = (size_t)(v->n[2] < 2 ? 2 : v->n[2]);
        size_t ss = v->slice_stride ? v->slice_stride : rs * ny;
        /* exactly the extent of the last voxel, so that a read past it
         * shows under ASan */
        size_t need = v->offset + ss * (nz - 1) + rs * (ny - 1) + row;
        v->buf_bytes = need;
        v->buf = (unsigned char *)malloc(need);
        if (!v->buf) return 0;
        /* padding: a pattern that is NaN as f32, so a read of it shows */
        memset(v->buf, 0xFF, need);
        slice = ss;
        for (k = 0; k < (int32_t)nz; k++)
            for (j = 0; j < (int32_t)ny; j++)
                for (i = 0; i < (v->n[0] < 2 ? 2 : v->n[0]); i++) {
                    size_t from = (((size_t)k * ny + (size_t)j) *
                                       (size_t)(v->n[0] < 2 ? 2 : v->n[0]) +
                                   (size_t)i) * v->elem;
                    size_t to = v->offset + (size_t)k * slice +
                                (size_t)j * rs + (size_t)i * v->elem;
                    if (to + v->elem <= need)
                        memcpy(v->buf + to, v->packed + from, v->elem);
                }
    }
    return 1;
}

static void fill_desc(const vol_spec *v, int packed, ec_volume_desc *d)
{
    ec_volume_desc_init(d);
    d->nx = v->n[0];
    d->ny = v->n[1];
    d->nz = v->n[2];
    d->type = v->type;
    memcpy(d->spacing, v->sp, sizeof d->spacing);
    memcpy(d->origin, v->org, sizeof d->origin);
    if (packed) {
        d->data = v->packed;
    } else {
        d->data = v->buf + v->offset;
        d->row_stride = v->row_stride;
        d->slice_stride = v->slice_stride;
        d->flags = v->flags;
    }
}

/* ---------------------------------------------------------------- the TF */

/* A bound ec_tf_create accepts: 0 or a normal float. */
static int normal_or_zero(float x)
{
    return x == 0.0f || fabsf(x) >= FLT_MIN;
}

static ec_status make_tf(src *s, ec_ctx *ctx, const vol_spec *v,
                         ec_tf **out)
{
    static const float lrefs[] = {0.0f, 1.0f, 0.5f, 2.0f, -1.0f, 100.0f,
                                  1e-3f, NAN};
    double lo = v->lo, hi = v->hi, w = v->hi - v->lo;
    float l_ref = pickf(s, lrefs, N_OF(lrefs) - !chance(s, 8));
    uint32_t range = below(s, 8);
    ec_status st;

    if (!(w > 0)) w = 1.0;
    switch (range) {
    case 0: case 1: break; /* the content's domain */
    case 2:                /* a part of it */
        lo = v->lo + w * take8(s) / 512.0;
        hi = lo + w * (1 + take8(s)) / 256.0;
        break;
    case 3: lo -= w; hi += w; break;
    case 4: /* as narrow as float allows */
        lo = v->lo + w * take8(s) / 255.0;
        hi = nextafterf((float)lo, INFINITY);
        break;
    case 5: /* a value domain of its own */
        lo = (double)((int32_t)take16(s) - 32768);
        hi = lo + 1.0 + take16(s);
        break;
    case 6: /* invalid: empty or reversed */
        hi = lo - w * (chance(s, 128) ? 0.0 : 1.0);
        break;
    default: /* invalid: too wide or not finite */
        if (chance(s, 128)) { lo = -1e30; hi = 1e30; }
        else hi = INFINITY;
        break;
    }

    if (chance(s, 128)) {
        /* a table of m entries */
        int32_t m = 2 + (int32_t)below(s, 63), i;
        float *rgba;
        if (chance(s, 8)) m = chance(s, 128) ? 1 : 4096;
        rgba = (float *)malloc(sizeof(float) * 4 * (size_t)(m < 2 ? 2 : m));
        if (!rgba) return EC_ENOMEM;
        for (i = 0; i < (m < 2 ? 2 : m); i++) {
            uint32_t b = take8(s);
            rgba[4 * i + 0] = (float)take8(s) / 255.0f;
            rgba[4 * i + 1] = (float)take8(s) / 255.0f;
            rgba[4 * i + 2] = (float)take8(s) / 255.0f;
            /* opacity zero over runs, so that there are blocks to skip */
            rgba[4 * i + 3] = b < 128 ? 0.0f : b == 255 ? 1.0f
                                                       : (float)(b - 128) / 127.0f;
            if (b == 129) rgba[4 * i + 3] = 1e-30f;
        }
        if (chance(s, 4)) rgba[below(s, (uint32_t)(4 * (m < 2 ? 2 : m)))] = -0.5f;
        if (chance(s, 4)) rgba[4 * below(s, (uint32_t)(m < 2 ? 2 : m)) + 3] = 1.5f;
        if (chance(s, 4)) rgba[below(s, (uint32_t)(4 * (m < 2 ? 2 : m)))] = NAN;
        st = ec_tf_create(ctx, rgba, m, (float)lo, (float)hi, l_ref, out);
        free(rgba);
        if (st == EC_OK)
            CHECK(normal_or_zero((float)lo) && normal_or_zero((float)hi) &&
                  (float)lo < (float)hi);
    } else {
        /* 2..8 nodes */
        static const int32_t ms[] = {0, 256, 2, 16, 4096, 3, -7, (1 << 24) + 1};
        int32_t n = 2 + (int32_t)below(s, 7), i, m;
        float nodes[5 * 8];
        double at = lo, span = hi - lo;
        m = ms[below(s, N_OF(ms) - 2 * !chance(s, 8))];
        for (i = 0; i < n; i++) {
            uint32_t b = take8(s);
            nodes[5 * i] = (float)at;
            nodes[5 * i + 1] = (float)take8(s) / 255.0f;
            nodes[5 * i + 2] = (float)take8(s) / 255.0f;
            nodes[5 * i + 3] = (float)take8(s) / 255.0f;
            nodes[5 * i + 4] = b < 112 ? 0.0f : b >= 250 ? 1.0f
                                                        : (float)(b - 112) / 138.0f;
            at += span * (1 + take8(s)) / (256.0 * (n - 1)) * 2.0;
            if (i == n - 2) at = hi;
        }
        if (chance(s, 4)) nodes[5 * below(s, (uint32_t)n)] = nodes[0];
        if (chance(s, 4)) nodes[below(s, (uint32_t)(5 * n))] = INFINITY;
        st = ec_tf_create_from_nodes(ctx, nodes, n, m, l_ref, out);
        if (st == EC_OK)
            CHECK(normal_or_zero(nodes[0]) &&
                  normal_or_zero(nodes[5 * (n - 1)]));
    }
    return st;
}

/* ------------------------------------------------------------ the camera */

static void make_camera(src *s, const vol_spec *v, ec_camera *cam)
{
    static const float fovs[] = {60.0f, 90.0f, 30.0f, 120.0f, 1.0f, 179.0f,
                                 10.0f, 1e-3f, 179.99998f, 0.0f, 180.0f,
                                 -30.0f, NAN, 1e-38f, INFINITY};
    float c[3], ext[3], diag = 0.0f;
    uint32_t mode = below(s, 9);
    int a;
    for (a = 0; a < 3; a++) {
        ext[a] = (float)(v->n[a] - 1) * v->sp[a];
        c[a] = v->org[a] + 0.5f * ext[a];
        diag += ext[a] * ext[a];
    }
    diag = sqrtf(diag);
    if (!(diag > 0.0f) || !isfinite(diag)) diag = 1.0f;

    switch (mode) {
    case 0: case 1: { /* outside, looking at the volume */
        static const float dist[] = {1.5f, 0.8f, 3.0f, 10.0f, 0.55f};
        float d = pickf(s, dist, N_OF(dist)) * diag;
        float dir[3], l = 0.0f;
        for (a = 0; a < 3; a++) {
            dir[a] = signed_unit(s);
            l += dir[a] * dir[a];
        }
        l = sqrtf(l);
        if (!(l > 0.0f)) { dir[0] = 1.0f; l = 1.0f; }
        for (a = 0; a < 3; a++) {
            cam->eye[a] = c[a] + dir[a] / l * d;
            cam->forward[a] = c[a] - cam->eye[a] +
                              signed_unit(s) * 0.2f * diag;
        }
        break;
    }
    case 2: case 3: /* inside, any direction */
        for (a = 0; a < 3; a++) {
            cam->eye[a] = v->org[a] + ext[a] * (float)take8(s) / 255.0f;
            cam->forward[a] = signed_unit(s);
        }
        break;
    case 4: /* on a face, an edge or a corner, or on voxel planes */
        for (a = 0; a < 3; a++) {
            uint32_t b = below(s, 4);
            cam->eye[a] = b == 0   ? v->org[a]
                          : b == 1 ? v->org[a] + ext[a]
                          : b == 2 ? v->org[a] + v->sp[a] * (float)below(s, (uint32_t)v->n[a])
                                   : v->org[a] + ext[a] * (float)take8(s) / 255.0f;
            cam->forward[a] = (float)((int32_t)below(s, 3) - 1);
        }
        break;
    case 5: { /* far away */
        static const float far[] = {1e3f, 1e5f, 1e7f, 1e8f, 1.01e8f};
        float d = pickf(s, far, N_OF(far));
        for (a = 0; a < 3; a++) {
            cam->eye[a] = c[a] + (a == 0 ? d : signed_unit(s) * diag);
            cam->forward[a] = c[a] - cam->eye[a];
        }
        break;
    }
    case 6: /* axis-aligned through the middle */
        for (a = 0; a < 3; a++) {
            cam->eye[a] = c[a];
            cam->forward[a] = 0.0f;
        }
        a = (int)below(s, 3);
        cam->eye[a] = v->org[a] - diag;
        cam->forward[a] = 1.0f;
        break;
    case 7: /* any bits */
        for (a = 0; a < 3; a++) {
            cam->eye[a] = bits_f32(take32(s));
            cam->forward[a] = bits_f32(take32(s));
        }
        break;
    default: /* inside, with tiny or huge direction components */
        for (a = 0; a < 3; a++) {
            static const float mag[] = {1e-20f, 1e18f, 1e-10f, 2e18f, 0.0f};
            cam->eye[a] = c[a];
            cam->forward[a] = pickf(s, mag, N_OF(mag)) * signed_unit(s);
        }
        break;
    }

    switch (below(s, 8)) {
    case 0: case 1: case 2: /* a usual up */
        cam->up[0] = 0.0f;
        cam->up[1] = 0.0f;
        cam->up[2] = 1.0f;
        if (fabsf(cam->forward[2]) > 0.9f * (fabsf(cam->forward[0]) +
                                            fabsf(cam->forward[1]) +
                                            fabsf(cam->forward[2]))) {
            cam->up[1] = 1.0f;
            cam->up[2] = 0.0f;
        }
        break;
    case 3: case 4: /* any */
        for (a = 0; a < 3; a++) cam->up[a] = signed_unit(s);
        break;
    case 5: /* parallel to forward */
        for (a = 0; a < 3; a++) cam->up[a] = -2.0f * cam->forward[a];
        break;
    case 6: /* almost parallel */
        for (a = 0; a < 3; a++) cam->up[a] = cam->forward[a];
        cam->up[below(s, 3)] += 1e-4f * signed_unit(s) * (fabsf(cam->forward[0]) + 1e-30f);
        break;
    default:
        for (a = 0; a < 3; a++) cam->up[a] = bits_f32(take32(s));
        break;
    }
    cam->fov_deg = chance(s, 24) ? pickf(s, fovs, N_OF(fovs))
                                 : pickf(s, fovs, 7);
}

/* ----------------------------------------------------------- the settings */

static float smallest_spacing(const vol_spec *v)
{
    float m = v->sp[0];
    if (v->sp[1] < m) m = v->sp[1];
    if (v->sp[2] < m) m = v->sp[2];
    return m;
}

static void make_settings(src *s, const vol_spec *v, ec_settings *st)
{
    static const int32_t nss[] = {4, 1, 2, 8, 16, 64, 1024, 0, 3, 2048, -4};
    static const float steps[] = {0.0f, 0.5f, 1.0f, 0.25f, 0.7f, 1.5f,
                                  3.0f, 0.15f, 100.0f};
    static const float erts[] = {1.0f / 256.0f, 0.0f, 0.1f, 0.5f,
                                 0.99999994f, 1.0f, -0.1f, NAN};
    static const int32_t levels[] = {-1, 0, 1, 2, 5, 15, -2};
    ec_settings_init(st);
    st->ns = nss[below(s, N_OF(nss) - 4 * !chance(s, 16))];
    if (chance(s, 8)) {
        static const float odd[] = {-0.5f, NAN, 1e-20f, 1e-38f, FLT_MAX};
        st->step = pickf(s, odd, N_OF(odd));
    } else {
        st->step = pickf(s, steps, N_OF(steps)) * smallest_spacing(v);
    }
    st->ert_eps = pickf(s, erts, N_OF(erts) - 3 * !chance(s, 16));
    switch (below(s, 8)) {
    case 0: case 1: case 2: case 3: break;
    case 4: st->t_max = smallest_spacing(v) * (float)(1 + take8(s)) * 0.1f; break;
    case 5: st->t_max = FLT_MAX; break;
    case 6: st->t_max = 1e-38f; break;
    default: st->t_max = chance(s, 128) ? -1.0f : INFINITY; break;
    }
    st->shade = (int32_t)below(s, 2);
    if (chance(s, 48)) {
        st->ka = (float)take8(s) / 64.0f;
        st->kd = (float)take8(s) / 64.0f;
        st->ks = (float)take8(s) / 64.0f;
        st->shininess = (float)take8(s);
        st->k1 = (float)take8(s) / 32.0f;
        st->k2 = (float)take8(s) / 32.0f;
        if (chance(s, 16)) st->kd = -1.0f;
        if (chance(s, 16)) st->ks = NAN;
    }
    st->isa = (int32_t)below(s, 4);
    if (chance(s, 4)) st->isa = chance(s, 128) ? -1 : 4;
    st->interp = (int32_t)below(s, 2 + chance(s, 4));
    st->precision = (int32_t)below(s, 2 + chance(s, 4));
    st->gradient = (int32_t)below(s, EC_N_GRADIENTS + chance(s, 4));
    st->max_level = chance(s, 48) ? levels[below(s, N_OF(levels))] : -1;
    if (chance(s, 8)) st->struct_size = offsetof(ec_settings, gradient);
}

/* A render of w*h rays that would take longer than the budget is made
 * cheaper by a larger step (only a valid positive or default one). */
static void bound_cost(const vol_spec *v, const ec_camera *cam, int32_t w,
                       int32_t h, ec_settings *st)
{
    double diag = 0.0, dt, len;
    int a;
    (void)cam;
    for (a = 0; a < 3; a++) {
        double e = (double)(v->n[a] - 1) * v->sp[a];
        diag += e * e;
    }
    diag = sqrt(diag);
    if (!(st->step >= 0.0f) || !isfinite(st->step) || !isfinite(diag)) return;
    dt = st->step >= FLT_MIN ? st->step : 0.5 * smallest_spacing(v);
    if (!(dt > 0.0)) return;
    len = diag;
    if (st->t_max >= FLT_MIN && st->t_max < len) len = st->t_max;
    if ((double)w * h * (len / dt) > SAMPLE_BUDGET)
        st->step = (float)((double)w * h * len / SAMPLE_BUDGET);
}

/* --------------------------------------------------------------- frames */

typedef struct frame_ref {
    float rgba[4 * MAX_PIX];
    float alpha[MAX_PIX];
    float depth[MAX_PIX];
    float skip[MAX_PIX];
    uint64_t samples;
} frame_ref;

typedef struct cb_state {
    int32_t calls;
    int misuse; /* also call run / set_tf / destroy from the callback */
    const ec_camera *cam;
    const ec_tf *tf;
    int32_t cancel_at; /* level whose callback returns non-zero; -1 none */
    int32_t n_levels;
    int32_t width, height;
    uint32_t outputs;
    ec_render *r;
} cb_state;

static int32_t level_cb(void *user, const ec_level_info *info)
{
    cb_state *c = (cb_state *)user;
    CHECK(info != NULL);
    CHECK(info->level == c->calls);
    if (c->calls == 0) c->n_levels = info->n_levels;
    CHECK(info->n_levels == c->n_levels);
    CHECK(info->n_levels >= 1 && info->n_levels <= EC_MAX_LEVELS);
    CHECK(info->level < info->n_levels);
    CHECK(info->width == c->width && info->height == c->height);
    CHECK(info->interval >= 1);
    CHECK((info->rgba != NULL) == ((c->outputs & EC_OUT_RGBA) != 0));
    CHECK((info->depth != NULL) == ((c->outputs & EC_OUT_DEPTH) != 0));
    CHECK((info->skip != NULL) == ((c->outputs & EC_OUT_SKIP) != 0));
    CHECK((info->alpha != NULL) == ((c->outputs & EC_OUT_ALPHA) != 0));
    /* the const getters may be called from here */
    (void)ec_render_output(c->r, EC_OUT_RGBA);
    (void)ec_render_last_error(c->r);
    if (c->misuse) {
        /* the renderer is busy: refused, last error left alone */
        char before[256];
        snprintf(before, sizeof before, "%s", ec_render_last_error(c->r));
        switch ((c->calls + c->misuse) % 3) {
        case 0:
            CHECK(ec_render_run(c->r, c->cam, NULL, NULL, NULL, NULL) ==
                  EC_EBADSTATE);
            break;
        case 1: CHECK(ec_render_set_tf(c->r, c->tf) == EC_EBADSTATE); break;
        default: CHECK(ec_render_destroy(c->r) == EC_EBADSTATE); break;
        }
        CHECK(strcmp(before, ec_render_last_error(c->r)) == 0);
    }
    c->calls++;
    return info->level == c->cancel_at;
}

static int32_t random_isa(src *s)
{
    int32_t isa = (int32_t)below(s, 4);
    return ec_isa_supported(isa) ? isa : EC_ISA_SCALAR;
}

static size_t npix(int32_t w, int32_t h)
{
    return (size_t)w * (size_t)h;
}

/* Checks one image against the brute-force reference. */
static void compare_outputs(const ec_render *r, uint32_t outputs,
                            const frame_ref *ref, size_t np)
{
    if (outputs & EC_OUT_RGBA)
        CHECK(memcmp(ec_render_output(r, EC_OUT_RGBA), ref->rgba,
                     np * 4 * sizeof(float)) == 0);
    if (outputs & EC_OUT_ALPHA)
        CHECK(memcmp(ec_render_output(r, EC_OUT_ALPHA), ref->alpha,
                     np * sizeof(float)) == 0);
    if (outputs & EC_OUT_DEPTH)
        CHECK(memcmp(ec_render_output(r, EC_OUT_DEPTH), ref->depth,
                     np * sizeof(float)) == 0);
}

static void check_skip_before_depth(const ec_render *r, uint32_t outputs,
                                    size_t np)
{
    const float *z = ec_render_output(r, EC_OUT_DEPTH);
    const float *sk = ec_render_output(r, EC_OUT_SKIP);
    size_t p;
    if (!(outputs & EC_OUT_DEPTH) || !(outputs & EC_OUT_SKIP)) return;
    for (p = 0; p < np; p++) {
        CHECK(!isnan(z[p]) && z[p] >= 0.0f);
        if (isfinite(z[p])) CHECK(sk[p] <= z[p]);
    }
}

/* Sanity of a complete brute-force image. */
static void check_image(const ec_render *r, size_t np, int sane_shading)
{
    const float *rgba = ec_render_output(r, EC_OUT_RGBA);
    const float *al = ec_render_output(r, EC_OUT_ALPHA);
    const float *z = ec_render_output(r, EC_OUT_DEPTH);
    size_t p;
    for (p = 0; p < np; p++) {
        if (rgba) {
            const float *q = rgba + 4 * p;
            CHECK(q[3] >= 0.0f && q[3] <= 1.0f + 1e-6f);
            CHECK(!isnan(q[0]) && !isnan(q[1]) && !isnan(q[2]));
            if (sane_shading)
                CHECK(q[0] >= 0.0f && q[1] >= 0.0f && q[2] >= 0.0f &&
                      isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]));
            if (al) CHECK(memcmp(al + p, q + 3, sizeof(float)) == 0);
            if (z && !isfinite(z[p])) CHECK(q[3] == 0.0f);
        }
        if (al) CHECK(al[p] >= 0.0f && al[p] <= 1.0f + 1e-6f);
    }
}

static int complete_frame(const ec_settings *st, int32_t method)
{
    int32_t levels = 1, ns = st->ns;
    if (method != EC_PROGRESSIVE && method != EC_PROGRESSIVE_PAPER) return 1;
    while (ns > 1) {
        ns /= 2;
        levels++;
    }
    return st->max_level < 0 || st->max_level + 1 >= levels;
}

typedef struct scene {
    ec_ctx *ctx;
    const vol_spec *v;
    ec_render *r;
    int32_t w, h;
    uint32_t outputs, methods;
    int alloc_fails; /* the allocator may refuse: memory errors allowed */
} scene;

/* The rays of a few pixels of an accepted camera, and pixels outside. */
static void check_rays(src *s, const ec_camera *cam, int32_t w, int32_t h)
{
    int32_t k;
    float d[3];
    for (k = 0; k < 3; k++) {
        int32_t x = k == 0 ? 0 : k == 1 ? w - 1 : (int32_t)below(s, (uint32_t)w);
        int32_t y = k == 0 ? 0 : k == 1 ? h - 1 : (int32_t)below(s, (uint32_t)h);
        double len;
        CHECK(ec_camera_ray(cam, w, h, x, y, d) == EC_OK);
        CHECK(isfinite(d[0]) && isfinite(d[1]) && isfinite(d[2]));
        len = sqrt((double)d[0] * d[0] + (double)d[1] * d[1] + (double)d[2] * d[2]);
        CHECK(fabs(len - 1.0) < 1e-5);
    }
    CHECK(ec_camera_ray(cam, w, h, w, 0, d) == EC_EINVAL);
    CHECK(ec_camera_ray(cam, w, h, 0, -1, d) == EC_EINVAL);
}

/* Brute force again into a caller's buffer with padded rows for one of the
 * outputs: the same bits as ref, padding untouched; then back to the
 * renderer's own buffer. Invalid buffers are refused. */
static void check_caller_output(src *s, scene *sc, const ec_camera *cam,
                                const ec_settings *st0, const frame_ref *ref)
{
    static const uint32_t bits[4] = {EC_OUT_RGBA, EC_OUT_ALPHA, EC_OUT_DEPTH,
                                     EC_OUT_SKIP};
    const uint32_t which = bits[below(s, 4)];
    const size_t comps = which == EC_OUT_RGBA ? 4 : 1;
    const size_t packed = (size_t)sc->w * comps * sizeof(float);
    const size_t row_bytes = packed + 4 * below(s, 4);
    const float *want = which == EC_OUT_RGBA    ? ref->rgba
                        : which == EC_OUT_ALPHA ? ref->alpha
                        : which == EC_OUT_DEPTH ? ref->depth
                                                : ref->skip;
    ec_settings st = *st0;
    unsigned char *buf;
    size_t total = row_bytes * (size_t)sc->h, i;
    int32_t y;
    ec_status rc;

    if (!(sc->outputs & which)) {
        float dummy[4 * MAX_IMG];
        rc = ec_render_set_output(sc->r, which, dummy, 0);
        check_render_status(sc->r, rc);
        CHECK(rc != EC_OK);
        return;
    }
    buf = (unsigned char *)malloc(total + sizeof(float));
    if (!buf) return;
    memset(buf, 0xA5, total + sizeof(float));
    /* refused: a row shorter than the image, a length not of floats, a
     * buffer not float-aligned */
    if (packed > 4) /* (a row of 0 bytes means packed) */
        CHECK(ec_render_set_output(sc->r, which, (float *)(void *)buf, packed - 4) != EC_OK);
    CHECK(ec_render_set_output(sc->r, which, (float *)(void *)buf, packed + 2) != EC_OK);
    CHECK(ec_render_set_output(sc->r, which, (float *)(void *)(buf + 1), 0) != EC_OK);
    rc = ec_render_set_output(sc->r, which, (float *)(void *)buf,
                              row_bytes == packed && chance(s, 128) ? 0 : row_bytes);
    check_render_status(sc->r, rc);
    CHECK(rc == EC_OK);
    st.method = EC_BRUTE;
    st.isa = random_isa(s);
    rc = ec_render_run(sc->r, cam, &st, NULL, NULL, NULL);
    check_render_status(sc->r, rc);
    CHECK(rc == EC_OK);
    CHECK(ec_render_output(sc->r, which) == (const float *)(void *)buf);
    for (y = 0; y < sc->h; y++) {
        const unsigned char *row = buf + (size_t)y * row_bytes;
        CHECK(memcmp(row, want + (size_t)y * sc->w * comps, packed) == 0);
        for (i = packed; i < row_bytes; i++) CHECK(row[i] == 0xA5);
    }
    for (i = total; i < total + sizeof(float); i++) CHECK(buf[i] == 0xA5);
    CHECK(ec_render_set_output(sc->r, which, NULL, 0) == EC_OK);
    CHECK(ec_render_output(sc->r, which) != (const float *)(void *)buf);
    free(buf);
}

/* One frame: the chosen method, then brute force and every lossless method
 * on the same settings. Returns 1 if the frame rendered (ref filled). */
static int run_frame(src *s, scene *sc, const ec_camera *cam,
                     const ec_settings *st0, frame_ref *ref)
{
    static const int32_t lossless[] = {EC_BLOCK, EC_IDEAL, EC_PROGRESSIVE,
                                       EC_DISTANCE};
    const size_t np = npix(sc->w, sc->h);
    ec_settings st = *st0;
    ec_frame_stats fs;
    ec_status rc;
    size_t i;
    int sane_shading, with_stats = !chance(s, 16);
    char checked[256];

    st.method = (int32_t)below(s, EC_N_METHODS + chance(s, 4));
    rc = ec_render_check(sc->r, cam, &st);
    check_render_status(sc->r, rc);
    snprintf(checked, sizeof checked, "%s", ec_render_last_error(sc->r));
    memset(&fs, 0, sizeof fs);
    fs.struct_size = sizeof fs;
    i = (size_t)rc;
    rc = ec_render_run(sc->r, cam, &st, NULL, NULL, with_stats ? &fs : NULL);
    check_render_status(sc->r, rc);
    if ((size_t)rc != i)
        fprintf(stderr, "fuzz_api: ec_render_check %d (%s), ec_render_run %d (%s)\n",
                (int)i, checked, (int)rc, ec_render_last_error(sc->r));
    CHECK((size_t)rc == i);
    if (rc != EC_OK) {
        CHECK(strcmp(checked, ec_render_last_error(sc->r)) == 0);
        return 0;
    }

    /* what the header promises of an accepted frame */
    CHECK(st.method >= 0 && st.method < EC_N_METHODS);
    CHECK(sc->methods & EC_METHOD_BIT(st.method));
    CHECK(ec_isa_supported(st.isa));
    CHECK(cam->fov_deg > 0.0f && cam->fov_deg < 180.0f);
    CHECK(st.step >= 0.0f && st.t_max >= 0.0f);
    CHECK(st.ert_eps >= 0.0f && st.ert_eps < 1.0f);
    if (with_stats) {
        CHECK(fs.struct_size == sizeof fs);
        CHECK(fs.isa >= EC_ISA_SCALAR && fs.isa <= EC_ISA_NEON);
        CHECK(st.isa == EC_ISA_AUTO || fs.isa == st.isa ||
              st.precision == EC_PRECISION_DOUBLE ||
              st.interp == EC_INTERP_NEAREST);
        CHECK(fs.n_levels >= 1 && fs.n_levels <= EC_MAX_LEVELS);
        CHECK(fs.rays <= (uint64_t)np);
    }
    sane_shading = st.ka <= 16.0f && st.kd <= 16.0f && st.ks <= 16.0f &&
                   st.k1 <= 16.0f && st.k2 <= 16.0f;

    /* the reference: brute force on any ISA */
    if (!(sc->methods & EC_METHOD_BIT(EC_BRUTE))) return 0;
    st.method = EC_BRUTE;
    st.isa = random_isa(s);
    memset(&fs, 0, sizeof fs);
    fs.struct_size = sizeof fs;
    rc = ec_render_run(sc->r, cam, &st, NULL, NULL, &fs);
    check_render_status(sc->r, rc);
    CHECK(rc == EC_OK);
    CHECK(fs.rays == (uint64_t)np && fs.skipped == 0);
    check_image(sc->r, np, sane_shading);
    check_skip_before_depth(sc->r, sc->outputs, np);
    if (sc->outputs & EC_OUT_RGBA)
        memcpy(ref->rgba, ec_render_output(sc->r, EC_OUT_RGBA), np * 16);
    if (sc->outputs & EC_OUT_ALPHA)
        memcpy(ref->alpha, ec_render_output(sc->r, EC_OUT_ALPHA), np * 4);
    if (sc->outputs & EC_OUT_DEPTH)
        memcpy(ref->depth, ec_render_output(sc->r, EC_OUT_DEPTH), np * 4);
    if (sc->outputs & EC_OUT_SKIP)
        memcpy(ref->skip, ec_render_output(sc->r, EC_OUT_SKIP), np * 4);
    ref->samples = fs.samples;
    check_rays(s, cam, sc->w, sc->h);
    if (chance(s, 48)) check_caller_output(s, sc, cam, &st, ref);

    for (i = 0; i <= N_OF(lossless); i++) {
        int32_t m = i < N_OF(lossless) ? lossless[i] : EC_PROGRESSIVE_PAPER;
        if (!(sc->methods & EC_METHOD_BIT(m))) continue;
        st.method = m;
        st.isa = random_isa(s);
        memset(&fs, 0, sizeof fs);
        fs.struct_size = sizeof fs;
        rc = ec_render_run(sc->r, cam, &st, NULL, NULL, &fs);
        check_render_status(sc->r, rc);
        CHECK(rc == EC_OK);
        check_skip_before_depth(sc->r, sc->outputs, np);
        if (m == EC_PROGRESSIVE_PAPER || !complete_frame(&st, m)) continue;
        compare_outputs(sc->r, sc->outputs, ref, np);
        /* a lossless method stops every ray where brute force does */
        if (sc->outputs & EC_OUT_RGBA)
            CHECK(fs.rays == (uint64_t)np &&
                  fs.samples + fs.skipped == ref->samples);
    }
    return 1;
}

/* The frame again with a level callback that may stop it. */
static void run_cancelled(src *s, scene *sc, const ec_camera *cam,
                          const ec_settings *st0, const ec_tf *tf)
{
    ec_settings st = *st0;
    cb_state cb;
    ec_status rc;
    static const int32_t ms[] = {EC_PROGRESSIVE, EC_PROGRESSIVE_PAPER,
                                 EC_IDEAL, EC_BRUTE, EC_BLOCK, EC_DISTANCE};
    st.method = ms[below(s, N_OF(ms))];
    if (!(sc->methods & EC_METHOD_BIT(st.method))) return;
    memset(&cb, 0, sizeof cb);
    cb.cancel_at = (int32_t)below(s, 6) - 1;
    cb.width = sc->w;
    cb.height = sc->h;
    cb.outputs = sc->outputs;
    cb.r = sc->r;
    cb.cam = cam;
    cb.tf = tf;
    cb.misuse = (int)below(s, 4);
    rc = ec_render_run(sc->r, cam, &st, level_cb, &cb, NULL);
    check_render_status(sc->r, rc);
    CHECK(cb.calls >= 1);
    if (cb.cancel_at >= 0 && cb.cancel_at < cb.n_levels) {
        CHECK(rc == EC_ECANCELLED);
        CHECK(cb.calls == cb.cancel_at + 1);
    } else {
        CHECK(rc == EC_OK);
        CHECK(cb.calls == cb.n_levels);
    }
}

/* The same frame on a renderer of the packed copy of the volume. */
static void check_packed_copy(src *s, scene *sc, int32_t leaf,
                              const ec_tf *tf, const ec_camera *cam,
                              const ec_settings *st0, const frame_ref *ref)
{
    ec_volume_desc d;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_settings st = *st0;
    ec_status rc;
    fill_desc(sc->v, 1, &d);
    rc = ec_volume_create(sc->ctx, &d, &vol);
    check_ctx_status(sc->ctx, rc);
    if (rc == EC_OK) rc = ec_pyramid_build(sc->ctx, vol, leaf, &pyr);
    check_ctx_status(sc->ctx, rc);
    if (rc == EC_OK) {
        ec_render_desc_init(&rd);
        rd.width = sc->w;
        rd.height = sc->h;
        rd.outputs = sc->outputs;
        rd.methods = EC_METHOD_BIT(EC_BRUTE);
        rd.n_threads = 1;
        rc = ec_render_create(sc->ctx, pyr, &rd, &r);
        check_ctx_status(sc->ctx, rc);
    }
    if (rc == EC_OK) {
        rc = ec_render_set_tf(r, tf);
        check_render_status(r, rc);
    }
    if (rc == EC_OK) {
        st.method = EC_BRUTE;
        st.isa = random_isa(s);
        rc = ec_render_run(r, cam, &st, NULL, NULL, NULL);
        check_render_status(r, rc);
        CHECK(rc == EC_OK);
        compare_outputs(r, sc->outputs, ref, npix(sc->w, sc->h));
    } else {
        CHECK(sc->alloc_fails);
    }
    CHECK(ec_render_destroy(r) == EC_OK);
    CHECK(ec_pyramid_destroy(pyr) == EC_OK);
    CHECK(ec_volume_destroy(vol) == EC_OK);
}

/* Name lookups with a string of the input. */
static void names(src *s)
{
    char name[24];
    int32_t out = -1, i;
    size_t k, len = below(s, sizeof name);
    for (k = 0; k < len; k++) name[k] = (char)take8(s);
    name[len] = '\0';
    if (len > 0) name[len - 1] = '\0';
    check_status(ec_method_from_name(name, &out));
    check_status(ec_isa_from_name(name, &out));
    check_status(ec_gradient_from_name(name, &out));
    for (i = -2; i < 8; i++) {
        const char *m = ec_method_name(i);
        CHECK((m != NULL) == (i >= 0 && i < EC_N_METHODS));
        if (m) CHECK(ec_method_from_name(m, &out) == EC_OK && out == i);
        m = ec_isa_name(i);
        if (m) CHECK(ec_isa_from_name(m, &out) == EC_OK && out == i);
        m = ec_gradient_name(i);
        if (m) CHECK(ec_gradient_from_name(m, &out) == EC_OK && out == i);
    }
}

/* ------------------------------------------------------------------ main */

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    src in = {data, size};
    src *s = &in;
    counting_alloc ca;
    hook_state hook;
    ec_ctx_desc cd;
    ec_ctx *ctx = NULL;
    vol_spec v;
    ec_volume_desc vd;
    ec_volume *vol = NULL;
    ec_pyramid *pyr = NULL;
    ec_tf *tf = NULL;
    ec_render *r = NULL;
    ec_render_desc rd;
    ec_status rc;
    scene sc;
    static frame_ref ref;
    int32_t leaf, frame, n_frames;
    int use_alloc;

    memset(&ca, 0, sizeof ca);
    memset(&hook, 0, sizeof hook);
    ec_ctx_desc_init(&cd);
    use_alloc = chance(s, 64);
    if (use_alloc) {
        cd.allocator.alloc = ca_alloc;
        cd.allocator.free = ca_free;
        cd.allocator.user = &ca;
        if (chance(s, 128)) {
            ca.fail_at = 1 + (long)below(s, 48);
            ca.fail_after = (int)below(s, 2);
        }
        if (chance(s, 2)) cd.allocator.free = NULL; /* invalid */
    }
    if (chance(s, 64)) {
        cd.error_fn = error_hook;
        cd.error_user = &hook;
    }
    if (chance(s, 16)) {
        static const int32_t dims[] = {0, 2, 5, 8, 12, -1};
        cd.max_dim = dims[below(s, N_OF(dims))];
    }
    if (chance(s, 16)) cd.max_volume_bytes = take16(s);
    if (chance(s, 16)) cd.max_render_bytes = (uint64_t)take16(s) << below(s, 8);
    if (chance(s, 2)) cd.struct_size = below(s, 2) ? 0 : sizeof(size_t);
    rc = ec_ctx_create(chance(s, 2) ? NULL : &cd, &ctx);
    check_status(rc);
    if (rc != EC_OK) {
        CHECK(ctx == NULL);
        CHECK(ca.live == 0);
        return 0;
    }
    CHECK(ctx != NULL);
    CHECK(ec_ctx_last_error(ctx) != NULL);

    if (!make_volume(s, &v)) goto done;
    fill_desc(&v, 0, &vd);
    if (chance(s, 2)) vd.struct_size = 0;
    rc = ec_volume_create(ctx, &vd, &vol);
    check_ctx_status(ctx, rc);
    if (rc != EC_OK) goto done;
    /* the documented rules of an accepted volume */
    CHECK(v.type >= EC_U8 && v.type <= EC_F32);
    CHECK(v.n[0] >= 2 && v.n[1] >= 2 && v.n[2] >= 2);
    {
        int a;
        for (a = 0; a < 3; a++)
            CHECK(v.sp[a] >= EC_SPACING_MIN && v.sp[a] <= EC_SPACING_MAX &&
                  fabsf(v.org[a]) <= 1e7f);
    }
    CHECK(!(vd.flags & EC_VOLUME_BORROW) ||
          (((uintptr_t)vd.data % v.elem) == 0 &&
           vd.row_stride % v.elem == 0 && vd.slice_stride % v.elem == 0));

    /* mostly small leaves: classifying a leaf of 32 costs (32+2)^3 cells
     * a block even in a tiny volume */
    leaf = (int32_t)(EC_LEAF_MIN +
                     below(s, chance(s, 12) ? EC_LEAF_MAX - EC_LEAF_MIN + 1 : 7));
    if (chance(s, 8)) {
        static const int32_t odd[] = {0, 1, 33, -1, 1 << 30};
        leaf = odd[below(s, N_OF(odd))];
    }
    rc = ec_pyramid_build(ctx, vol, leaf, &pyr);
    check_ctx_status(ctx, rc);
    if (rc != EC_OK) goto done;
    CHECK(leaf == 0 || (leaf >= EC_LEAF_MIN && leaf <= EC_LEAF_MAX));

    rc = make_tf(s, ctx, &v, &tf);
    check_ctx_status(ctx, rc);
    if (rc != EC_OK) goto done;

    ec_render_desc_init(&rd);
    rd.width = 1 + (int32_t)below(s, MAX_IMG);
    rd.height = 1 + (int32_t)below(s, MAX_IMG);
    rd.outputs = below(s, 16);
    rd.methods = chance(s, 200) ? EC_METHODS_ALL
                 : chance(s, 128) ? below(s, 64)
                                  : 0;
    rd.n_threads = 1 + (int32_t)below(s, 3);
    if (chance(s, 4)) {
        switch (below(s, 5)) {
        case 0: rd.width = 0; break;
        case 1: rd.height = -3; break;
        case 2: rd.outputs = 1u << 4; break;
        case 3: rd.methods = 1u << EC_N_METHODS; break;
        default: rd.n_threads = chance(s, 128) ? -1 : 257; break;
        }
    }
    rc = ec_render_create(ctx, pyr, &rd, &r);
    check_ctx_status(ctx, rc);
    if (rc != EC_OK) goto done;
    CHECK(rd.width >= 1 && rd.width <= MAX_IMG && rd.height >= 1 &&
          rd.height <= MAX_IMG);

    sc.ctx = ctx;
    sc.v = &v;
    sc.r = r;
    sc.w = rd.width;
    sc.h = rd.height;
    sc.outputs = rd.outputs ? rd.outputs : EC_OUT_RGBA;
    sc.methods = rd.methods ? rd.methods : EC_METHODS_DEFAULT;
    sc.alloc_fails = ca.fail_at > 0;
    {
        const float *o;
        uint32_t b;
        for (b = 0; b < 4; b++) {
            o = ec_render_output(r, 1u << b);
            CHECK((o != NULL) == ((sc.outputs & (1u << b)) != 0));
        }
    }

    /* a frame before any TF */
    if (chance(s, 16)) {
        ec_camera cam;
        make_camera(s, &v, &cam);
        rc = ec_render_run(r, &cam, NULL, NULL, NULL, NULL);
        check_render_status(r, rc);
        CHECK(rc == EC_ENOTF);
    }
    rc = ec_render_set_tf(r, tf);
    check_render_status(r, rc);
    if (rc != EC_OK) goto done;
    if (chance(s, 16)) {
        CHECK(ec_pyramid_destroy(pyr) == EC_EBADSTATE);
        CHECK(ec_volume_destroy(vol) == EC_EBADSTATE);
    }

    n_frames = leaf > 8 ? 1 : 1 + (int32_t)below(s, 3);
    for (frame = 0; frame < n_frames; frame++) {
        ec_camera cam;
        ec_settings st;
        make_camera(s, &v, &cam);
        make_settings(s, &v, &st);
        bound_cost(&v, &cam, sc.w, sc.h, &st);
        if (frame > 0 && chance(s, 64)) {
            /* a new TF between frames: classification redone */
            ec_tf *tf2 = NULL;
            rc = make_tf(s, ctx, &v, &tf2);
            check_ctx_status(ctx, rc);
            if (rc == EC_OK) {
                rc = ec_render_set_tf(r, tf2);
                check_render_status(r, rc);
                ec_tf_destroy(tf);
                tf = tf2;
                if (rc != EC_OK) break;
            }
        }
        if (run_frame(s, &sc, &cam, &st, &ref)) {
            if (frame == 0 && v.strided)
                check_packed_copy(s, &sc, leaf, tf, &cam, &st, &ref);
            if (chance(s, 96)) run_cancelled(s, &sc, &cam, &st, tf);
        }
    }
    if (chance(s, 16)) names(s);

done:
    /* children first; a parent still in use is refused and kept */
    if (vol && pyr && chance(s, 32)) CHECK(ec_volume_destroy(vol) == EC_EBADSTATE);
    if (pyr && r && chance(s, 32)) CHECK(ec_pyramid_destroy(pyr) == EC_EBADSTATE);
    CHECK(ec_render_destroy(r) == EC_OK);
    ec_tf_destroy(tf);
    CHECK(ec_pyramid_destroy(pyr) == EC_OK);
    CHECK(ec_volume_destroy(vol) == EC_OK);
    ec_ctx_destroy(ctx);
    free(v.packed);
    free(v.buf);
    CHECK(ca.live == 0);
    return 0;
}
