/* SPDX-License-Identifier: MIT */
/*
 * Volumes (volume.c): struct ec_volume, voxel access, the 8 corners of a
 * cell and the SPEC 1 trilinear interpolation.
 */
#ifndef EC_VOLUME_H
#define EC_VOLUME_H

#include "internal.h"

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

#endif /* EC_VOLUME_H */
