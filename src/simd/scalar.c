/* SPDX-License-Identifier: MIT */
/*
 * The scalar kernels (ec__kern, simd/kern.h), one table per voxel type:
 * the reference kernels of trilinear interpolation, whose operations
 * every SIMD kernel performs lane by lane (and those that double precision
 * runs, its emptiness decided in float), and the kernels of nearest
 * interpolation. Also the scalar cell test, every table's opaque_cells
 * (the SIMD ones call it for leaf sizes that are not powers of two).
 * Plain C: built without ISA flags, and in SIMD=0 builds.
 */
#include "frame.h"
#include "gradient.h"
#include "volume.h"
#include "pyramid.h"
#include "tf.h"
#include "shade.h"
#include "classify.h"
#include "nearest.h"

/* ----------------------------------------------------- scalar kernels */

EC_INLINE uint32_t sample_scalar_ty(const ec__frame *fr, const ec__ray *r,
                                    int32_t k0, int32_t n, float *tx,
                                    float *alpha, const int32_t type)
{
    /* locals: the stores to tx and alpha could otherwise alias the ray,
     * the frame and the TF map, which would be reloaded every sample */
    const ec_volume *v = fr->vol;
    const ec__tfmap tf = fr->tf;
    const float dt = fr->dt, ex = r->ue[0], ey = r->ue[1], ez = r->ue[2];
    const float dx = r->ud[0], dy = r->ud[1], dz = r->ud[2];
    int32_t i;
    uint32_t mask = 0;
    for (i = 0; i < n; i++) {
        float t = (float)(k0 + i) * dt, a;     /* ec__sample_t */
        float x = ex + t * dx, y = ey + t * dy, z = ez + t * dz;
        float x_i = ec__tf_x(&tf, ec__sample_ty(v, type, x, y, z));
        a = ec__tf_alpha_x(&tf, x_i);
        tx[i] = x_i;
        alpha[i] = a;
        /* opacity is never negative or NaN: > 0 is != 0, without the
         * unordered test */
        mask |= (uint32_t)(a > 0.0f) << i;
    }
    return mask;
}

/* Cells of samples k0 .. k0+n-1, with the sampler's operations (ec__coord,
 * ec__cell), against the transparency bits, up to the first whose cell is
 * not transparent (ec__kern.opaque_cells). */
int32_t ec__opaque_cells_scalar(const ec__frame *fr, const ec__ray *r,
                                int32_t k0, int32_t n)
{
    const ec__class *cl = fr->cls;
    const int32_t *nb = fr->pyr->nb[0];
    int32_t i;
    for (i = 0; i < n; i++) {
        float t = ec__sample_t(fr, k0 + i);
        int32_t x = ec__cell(ec__coord(r, 0, t), fr->n[0]);
        int32_t y = ec__cell(ec__coord(r, 1, t), fr->n[1]);
        int32_t z = ec__cell(ec__coord(r, 2, t), fr->n[2]);
        if (!ec__cellbit(cl, cl->cell_t, nb, fr->leaf, x, y, z))
            return i;
    }
    return n;
}

/* Position at t (ec__coord's operations) and direction of queued lane j. */
static inline void lane_pos(const ec__shadeq *q, int32_t j, float t,
                            float u[3], float d[3])
{
    int32_t s = q->slot[j];
    int a;
    for (a = 0; a < 3; a++) {
        u[a] = q->ue[a][s] + t * q->ud[a][s];
        d[a] = q->d[a][s];
    }
}

EC_INLINE void shade_scalar_ty(const ec__frame *fr, const ec__shadeq *q,
                               float *rgb, const int32_t type)
{
    int32_t j;
    for (j = 0; j < q->n; j++) {
        float t = ec__sample_t(fr, q->k[j]), u[3], d[3], c4[4], o[3];
        lane_pos(q, j, t, u, d);
        ec__tf_eval_x(&fr->tf, q->x[j], c4);
        ec__shade_ty(fr->vol, type, fr->gradient, &fr->shade, u, d, t, c4, o);
        rgb[j] = o[0];
        rgb[EC__BATCH + j] = o[1];
        rgb[2 * EC__BATCH + j] = o[2];
    }
}

#define EC__SCALAR_KERN(name, type)                                        \
    static uint32_t sample_##name(const ec__frame *fr, const ec__ray *r,   \
                                  int32_t k0, int32_t n, float *tx,        \
                                  float *alpha)                            \
    {                                                                      \
        return sample_scalar_ty(fr, r, k0, n, tx, alpha, type);            \
    }                                                                      \
    static void shade_##name(const ec__frame *fr, const ec__shadeq *q,     \
                             float *rgb)                                   \
    {                                                                      \
        shade_scalar_ty(fr, q, rgb, type);                                 \
    }
EC__SCALAR_KERN(u8, EC_U8)
EC__SCALAR_KERN(u16, EC_U16)
EC__SCALAR_KERN(i16, EC_I16)
EC__SCALAR_KERN(f32, EC_F32)
#undef EC__SCALAR_KERN

static const ec__kern kern_scalar[4] = {
    {sample_u8, shade_u8, ec__opaque_cells_scalar},
    {sample_u16, shade_u16, ec__opaque_cells_scalar},
    {sample_i16, shade_i16, ec__opaque_cells_scalar},
    {sample_f32, shade_f32, ec__opaque_cells_scalar}
};

const ec__kern *ec__kern_scalar(int32_t type)
{
    return &kern_scalar[type - EC_U8];
}

/* Nearest interpolation: the value of the nearest voxel, its TF lookup,
 * and shading from the voxel-lattice gradient (ec__grad_nearest_f). */
EC_INLINE uint32_t sample_nearest_ty(const ec__frame *fr, const ec__ray *r,
                                     int32_t k0, int32_t n, float *tx,
                                     float *alpha, const int32_t type)
{
    int32_t i;
    uint32_t mask = 0;
    for (i = 0; i < n; i++) {
        float t = ec__sample_t(fr, k0 + i), u[3];
        u[0] = ec__coord(r, 0, t);
        u[1] = ec__coord(r, 1, t);
        u[2] = ec__coord(r, 2, t);
        tx[i] = ec__tf_x(&fr->tf, ec__nearest_ty(fr->vol, type, u));
        alpha[i] = ec__tf_alpha_x(&fr->tf, tx[i]);
        mask |= (uint32_t)(alpha[i] > 0.0f) << i;
    }
    return mask;
}

EC_INLINE void shade_nearest_ty(const ec__frame *fr, const ec__shadeq *q,
                                float *rgb, const int32_t type)
{
    int32_t j;
    for (j = 0; j < q->n; j++) {
        float t = ec__sample_t(fr, q->k[j]), u[3], d[3], c4[4], o[3];
        ec__tf_eval_x(&fr->tf, q->x[j], c4);
        if (fr->shade.on) {
            float g[3];
            lane_pos(q, j, t, u, d);
            ec__grad_nearest_f(fr->vol, type, u, g);
            ec__light_f(&fr->shade, g, d, t, c4, o);
        } else {
            o[0] = c4[0];
            o[1] = c4[1];
            o[2] = c4[2];
        }
        rgb[j] = o[0];
        rgb[EC__BATCH + j] = o[1];
        rgb[2 * EC__BATCH + j] = o[2];
    }
}

#define EC__NEAREST_KERN(name, type)                                       \
    static uint32_t sample_n_##name(const ec__frame *fr,                 \
                                    const ec__ray *r, int32_t k0,          \
                                    int32_t n, float *tx, float *alpha)    \
    {                                                                      \
        return sample_nearest_ty(fr, r, k0, n, tx, alpha, type);           \
    }                                                                      \
    static void shade_n_##name(const ec__frame *fr, const ec__shadeq *q,   \
                               float *rgb)                                 \
    {                                                                      \
        shade_nearest_ty(fr, q, rgb, type);                                \
    }
EC__NEAREST_KERN(u8, EC_U8)
EC__NEAREST_KERN(u16, EC_U16)
EC__NEAREST_KERN(i16, EC_I16)
EC__NEAREST_KERN(f32, EC_F32)
#undef EC__NEAREST_KERN

static const ec__kern kern_nearest[4] = {
    {sample_n_u8, shade_n_u8, ec__opaque_cells_scalar},
    {sample_n_u16, shade_n_u16, ec__opaque_cells_scalar},
    {sample_n_i16, shade_n_i16, ec__opaque_cells_scalar},
    {sample_n_f32, shade_n_f32, ec__opaque_cells_scalar}
};

const ec__kern *ec__kern_nearest(int32_t type)
{
    return &kern_nearest[type - EC_U8];
}
