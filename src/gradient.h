/* SPDX-License-Identifier: MIT */
/*
 * The three gradients of SPEC 4 in float, at a domain point u (voxel
 * coordinates), in world units. One definition each, used by the scalar
 * kernels and, lane by lane, by the SIMD kernels that do not compute a mode
 * in vector registers, so every ISA gives the same bits.
 *
 * Operation order (the conformance tests in tests/test_spec.c assume it):
 *   field  g_a = (F(u + e_a) - F(u - e_a)) / (2 * s_a), the shifted
 *          coordinate clamped to [0, n_a - 1] first, F the SPEC 1
 *          trilinear value (lerp a + f*(b - a), x, then y, then z).
 *   voxel  D_a at the 8 corners of the sample's cell, each the float
 *          difference v(hi) - v(lo) of the voxel one index up and one
 *          down (clamped into the volume; exact for the integer types),
 *          interpolated with the sample's i0 and f like a value (x, then
 *          y, then z), then g_a = D_a(u) / (2 * s_a).
 *   cell   differences of the cell's corners along the axis, then two
 *          lerps over the other axes in SPEC 4's order (for g_x: y, then
 *          z; for g_y: x, then z; for g_z: x, then y), then / s_a.
 */
#ifndef EC_GRADIENT_H
#define EC_GRADIENT_H

#include "volume.h"

/* Trilinear interpolation of 8 corner values c[x + 2y + 4z] with the
 * fractions f (SPEC 1's lerps and order). */
EC_INLINE float ec__lerp8(const float c[8], float fx, float fy, float fz)
{
    float x00 = EC__LERP(c[0], c[1], fx), x10 = EC__LERP(c[2], c[3], fx);
    float x01 = EC__LERP(c[4], c[5], fx), x11 = EC__LERP(c[6], c[7], fx);
    float y0 = EC__LERP(x00, x10, fy), y1 = EC__LERP(x01, x11, fy);
    return EC__LERP(y0, y1, fz);
}

EC_INLINE void ec__grad_field_ty(const ec_volume *v, int32_t type,
                                 const float u[3], float g[3])
{
    int a;
    for (a = 0; a < 3; a++) {
        float p[3], q[3], hi = (float)(v->n[a] - 1);
        p[0] = q[0] = u[0];
        p[1] = q[1] = u[1];
        p[2] = q[2] = u[2];
        p[a] = u[a] + 1.0f;
        q[a] = u[a] - 1.0f;
        if (p[a] > hi) p[a] = hi;
        if (q[a] < 0.0f) q[a] = 0.0f;
        g[a] = (ec__sample_ty(v, type, p[0], p[1], p[2]) -
                ec__sample_ty(v, type, q[0], q[1], q[2])) / (2.0f * v->s[a]);
    }
}

/* Differences along one axis at the corners x0, x1 of two rows: c0 and
 * c1 the rows at the cell's two indices on that axis, m the row one below
 * c0 and p the row one above c1 (both clamped into the volume):
 * lo[a] = v(c1) - v(m) (the corner on c0), hi[a] = v(p) - v(c0) (on c1). */
EC_INLINE void ec__axis_diffs(const unsigned char *c0, const unsigned char *c1,
                              const unsigned char *m, const unsigned char *p,
                              size_t x0, size_t x1, int32_t type, float *lo,
                              float *hi)
{
    lo[0] = ec__vox_ty(c1 + x0, type) - ec__vox_ty(m + x0, type);
    lo[1] = ec__vox_ty(c1 + x1, type) - ec__vox_ty(m + x1, type);
    hi[0] = ec__vox_ty(p + x0, type) - ec__vox_ty(c0 + x0, type);
    hi[1] = ec__vox_ty(p + x1, type) - ec__vox_ty(c0 + x1, type);
}

/* D_x, D_y, D_z at the 8 corners of cell (i, j, k). */
EC_INLINE void ec__voxel_diffs_ty(const ec_volume *v, int32_t type,
                                  int32_t i, int32_t j, int32_t k,
                                  float dx[8], float dy[8], float dz[8])
{
    const unsigned char *base = v->data;
    const size_t e = v->elem, row = v->row, sl = v->slice;
    const size_t xm = (size_t)(i > 0 ? i - 1 : 0) * e, x0 = (size_t)i * e;
    const size_t x1 = x0 + e;
    const size_t xp = (size_t)(i + 2 < v->n[0] ? i + 2 : v->n[0] - 1) * e;
    const size_t ym = (size_t)(j > 0 ? j - 1 : 0) * row;
    const size_t yp = (size_t)(j + 2 < v->n[1] ? j + 2 : v->n[1] - 1) * row;
    const size_t zm = (size_t)(k > 0 ? k - 1 : 0) * sl;
    const size_t zp = (size_t)(k + 2 < v->n[2] ? k + 2 : v->n[2] - 1) * sl;
    const size_t y0 = (size_t)j * row, z0 = (size_t)k * sl;
    int b, c;
    for (c = 0; c < 2; c++)
        for (b = 0; b < 2; b++) {
            const unsigned char *r = base + y0 + (size_t)b * row + z0 +
                                     (size_t)c * sl;
            float vm = ec__vox_ty(r + xm, type), v0 = ec__vox_ty(r + x0, type);
            float v1 = ec__vox_ty(r + x1, type), vp = ec__vox_ty(r + xp, type);
            int q = 2 * b + 4 * c;
            dx[q] = v1 - vm;
            dx[q + 1] = vp - v0;
        }
    for (c = 0; c < 2; c++) {
        const unsigned char *z = base + z0 + (size_t)c * sl;
        ec__axis_diffs(z + y0, z + y0 + row, z + ym, z + yp, x0, x1, type,
                       dy + 4 * c, dy + 2 + 4 * c);
    }
    for (b = 0; b < 2; b++) {
        const unsigned char *yr = base + y0 + (size_t)b * row;
        ec__axis_diffs(yr + z0, yr + z0 + sl, yr + zm, yr + zp, x0, x1, type,
                       dz + 2 * b, dz + 2 * b + 4);
    }
}

EC_INLINE void ec__grad_voxel_ty(const ec_volume *v, int32_t type,
                                 const float u[3], float g[3])
{
    int32_t i = ec__cell(u[0], v->n[0]), j = ec__cell(u[1], v->n[1]);
    int32_t k = ec__cell(u[2], v->n[2]);
    float fx = u[0] - (float)i, fy = u[1] - (float)j, fz = u[2] - (float)k;
    float dx[8], dy[8], dz[8];
    ec__voxel_diffs_ty(v, type, i, j, k, dx, dy, dz);
    g[0] = ec__lerp8(dx, fx, fy, fz) / (2.0f * v->s[0]);
    g[1] = ec__lerp8(dy, fx, fy, fz) / (2.0f * v->s[1]);
    g[2] = ec__lerp8(dz, fx, fy, fz) / (2.0f * v->s[2]);
}

/* The cell gradient from the corners c[x + 2y + 4z] and fractions. */
EC_INLINE void ec__grad_cell_c(const float c[8], float fx, float fy, float fz,
                               const float s[3], float g[3])
{
    float x00 = c[1] - c[0], x10 = c[3] - c[2];   /* d^x_bc, b = y, c = z */
    float x01 = c[5] - c[4], x11 = c[7] - c[6];
    float y00 = c[2] - c[0], y10 = c[3] - c[1];   /* d^y_ac, a = x */
    float y01 = c[6] - c[4], y11 = c[7] - c[5];
    float z00 = c[4] - c[0], z10 = c[5] - c[1];   /* d^z_ab */
    float z01 = c[6] - c[2], z11 = c[7] - c[3];
    g[0] = EC__LERP(EC__LERP(x00, x10, fy), EC__LERP(x01, x11, fy), fz) / s[0];
    g[1] = EC__LERP(EC__LERP(y00, y10, fx), EC__LERP(y01, y11, fx), fz) / s[1];
    g[2] = EC__LERP(EC__LERP(z00, z10, fx), EC__LERP(z01, z11, fx), fy) / s[2];
}

EC_INLINE void ec__grad_cell_ty(const ec_volume *v, int32_t type,
                                const float u[3], float g[3])
{
    int32_t i = ec__cell(u[0], v->n[0]), j = ec__cell(u[1], v->n[1]);
    int32_t k = ec__cell(u[2], v->n[2]);
    float c[8];
    ec__corners_ty(v, type, i, j, k, c);
    ec__grad_cell_c(c, u[0] - (float)i, u[1] - (float)j, u[2] - (float)k,
                    v->s, g);
}

/* The gradient of mode (EC_GRADIENT_*). */
EC_INLINE void ec__grad_ty(const ec_volume *v, int32_t type, int32_t mode,
                           const float u[3], float g[3])
{
    if (mode == EC_GRADIENT_VOXEL) ec__grad_voxel_ty(v, type, u, g);
    else if (mode == EC_GRADIENT_CELL) ec__grad_cell_ty(v, type, u, g);
    else ec__grad_field_ty(v, type, u, g);
}

#endif /* EC_GRADIENT_H */
