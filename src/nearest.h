/* SPDX-License-Identifier: MIT */
/*
 * Nearest interpolation (EC_INTERP_NEAREST) in scalar code: a voxel of a
 * type, the nearest voxel of a sample, its value, and the gradient of the
 * nearest-neighbour field in float (the nearest kernels, simd/scalar.c)
 * and in double (the double path, march_double.c). Positions and cells
 * are the float ones, so classification and skipping stay exact
 * (docs/SPEC-NOTES.md).
 */
#ifndef EC_NEAREST_H
#define EC_NEAREST_H

#include "volume.h"

/* Voxel (i, j, k) as float, of a type passed separately (ec__voxel's
 * read, specialized where the type is a constant). */
EC_INLINE float ec__voxel_ty(const ec_volume *v, int32_t type, int32_t i,
                             int32_t j, int32_t k)
{
    return ec__vox_ty(v->data + (size_t)i * v->elem + (size_t)j * v->row +
                      (size_t)k * v->slice, type);
}

/* Nearest voxel along one axis, 0 <= u <= n-1: floor(u) + 1 when the
 * fraction u - floor(u) (exact in float) is >= 1/2, else floor(u); ties
 * go up. The index is a corner of the sample's cell on that axis. */
static inline int32_t ec__nearest_index(float u, int32_t n)
{
    int32_t i = (int32_t)u;       /* u >= 0: truncation is floor */
    if (u - (float)i >= 0.5f) i++;
    return i > n - 1 ? n - 1 : i;
}

static inline void ec__nearest_voxel(const ec_volume *v, const float u[3],
                                     int32_t q[3])
{
    q[0] = ec__nearest_index(u[0], v->n[0]);
    q[1] = ec__nearest_index(u[1], v->n[1]);
    q[2] = ec__nearest_index(u[2], v->n[2]);
}

EC_INLINE float ec__nearest_ty(const ec_volume *v, int32_t type,
                               const float u[3])
{
    int32_t q[3];
    ec__nearest_voxel(v, u, q);
    return ec__voxel_ty(v, type, q[0], q[1], q[2]);
}

/* Gradient of the nearest-neighbour field: central differences on the
 * voxel grid at the nearest voxel, neighbours clamped into the volume,
 * over 2 * spacing (SPEC 4's formula on the voxel lattice). lo[a], hi[a]
 * get the two voxel values of axis a. */
EC_INLINE void ec__nearest_pairs(const ec_volume *v, int32_t type,
                                 const float u[3], float lo[3], float hi[3])
{
    int32_t q[3];
    int a;
    ec__nearest_voxel(v, u, q);
    for (a = 0; a < 3; a++) {
        int32_t p1[3], p0[3];
        p1[0] = p0[0] = q[0];
        p1[1] = p0[1] = q[1];
        p1[2] = p0[2] = q[2];
        if (p1[a] < v->n[a] - 1) p1[a]++;
        if (p0[a] > 0) p0[a]--;
        hi[a] = ec__voxel_ty(v, type, p1[0], p1[1], p1[2]);
        lo[a] = ec__voxel_ty(v, type, p0[0], p0[1], p0[2]);
    }
}

EC_INLINE void ec__grad_nearest_f(const ec_volume *v, int32_t type,
                                  const float u[3], float g[3])
{
    float lo[3], hi[3];
    int a;
    ec__nearest_pairs(v, type, u, lo, hi);
    for (a = 0; a < 3; a++) g[a] = (hi[a] - lo[a]) / (2.0f * v->s[a]);
}

EC_INLINE void ec__grad_nearest_d(const ec_volume *v, int32_t type,
                                  const float u[3], double g[3])
{
    float lo[3], hi[3];
    int a;
    ec__nearest_pairs(v, type, u, lo, hi);
    for (a = 0; a < 3; a++)
        g[a] = ((double)hi[a] - (double)lo[a]) / (2.0 * (double)v->s[a]);
}

#endif /* EC_NEAREST_H */
