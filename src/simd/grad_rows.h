/* SPDX-License-Identifier: MIT */
/*
 * SPEC 4 voxel gradient from rows, for the SIMD kernels: for each sample
 * the 32 voxels it needs are read as 12 rows of 4 consecutive voxels
 * (x = i0-1 .. i0+2, clamped), one 32-, 64- or 128-bit load a row, instead
 * of gathers; the 24 corner differences are formed in 4-lane vectors and
 * kept while the following samples stay in the same cell (consecutive
 * shaded samples of a ray often do). The operations are those of
 * ec__grad_voxel_ty (gradient.h), lane by lane: the same float
 * subtractions of the converted voxels, the same lerps in the same order,
 * the same division, so the bits are the scalar kernels'.
 *
 * Needs SSE4.1 (the includer's target) and gradient.h.
 */
#ifndef EC_SIMD_GRAD_ROWS_H
#define EC_SIMD_GRAD_ROWS_H
#include <smmintrin.h>

/* Voxels xm, x0, x0+1, xp of the row at p (byte address of voxel 0 of the
 * row), as floats in lanes 0..3. */
EC_INLINE __m128 grow_load(const unsigned char *p, int32_t type,
                            int32_t xm, int32_t x0, int32_t xp)
{
    if (xp == xm + 3) {
        switch (type) {
        case EC_U8: {
            int32_t w;
            ec_memcpy(&w, p + xm, 4);
            return _mm_cvtepi32_ps(_mm_cvtepu8_epi32(_mm_cvtsi32_si128(w)));
        }
        case EC_U16:
            return _mm_cvtepi32_ps(_mm_cvtepu16_epi32(_mm_loadl_epi64(
                (const __m128i *)(const void *)(p + 2 * (size_t)xm))));
        case EC_I16:
            return _mm_cvtepi32_ps(_mm_cvtepi16_epi32(_mm_loadl_epi64(
                (const __m128i *)(const void *)(p + 2 * (size_t)xm))));
        default:
            return _mm_loadu_ps((const float *)(const void *)(p + 4 * (size_t)xm));
        }
    } else {
        const size_t e = type == EC_U8 ? 1 : type == EC_F32 ? 4 : 2;
        return _mm_setr_ps(ec__vox_ty(p + (size_t)xm * e, type),
                           ec__vox_ty(p + (size_t)x0 * e, type),
                           ec__vox_ty(p + (size_t)(x0 + 1) * e, type),
                           ec__vox_ty(p + (size_t)xp * e, type));
    }
}

/* The differences of cell (i, j, k) arranged for the lerps: lo[b + 2c] =
 * (D_x, D_y, D_z, -) at corner (i, j+b, k+c), hi[b + 2c] the same at
 * (i+1, j+b, k+c). */
EC_INLINE void grow_cell(const ec_volume *v, int32_t type, int32_t i,
                         int32_t j, int32_t k, __m128 lo[4], __m128 hi[4])
{
    const unsigned char *base = v->data;
    const size_t row = v->row, sl = v->slice;
    const int32_t xm = i > 0 ? i - 1 : 0;
    const int32_t xp = i + 2 < v->n[0] ? i + 2 : v->n[0] - 1;
    const int32_t ym = j > 0 ? j - 1 : 0;
    const int32_t yp = j + 2 < v->n[1] ? j + 2 : v->n[1] - 1;
    const int32_t zm = k > 0 ? k - 1 : 0;
    const int32_t zp = k + 2 < v->n[2] ? k + 2 : v->n[2] - 1;
    __m128 C[2][2], Ym[2], Yp[2], Zm[2], Zp[2];
    int b, c;
#define ROW(y, z) grow_load(base + (size_t)(y) * row + (size_t)(z) * sl, type, \
                            xm, i, xp)
    for (c = 0; c < 2; c++) {
        for (b = 0; b < 2; b++) C[b][c] = ROW(j + b, k + c);
        Ym[c] = ROW(ym, k + c);
        Yp[c] = ROW(yp, k + c);
    }
    for (b = 0; b < 2; b++) {
        Zm[b] = ROW(j + b, zm);
        Zp[b] = ROW(j + b, zp);
    }
#undef ROW
    for (c = 0; c < 2; c++)
        for (b = 0; b < 2; b++) {
            /* lanes 1 and 2 of each: the corners a = 0 and a = 1 */
            __m128 Cx = C[b][c];
            __m128 dx = _mm_sub_ps(_mm_shuffle_ps(Cx, Cx, _MM_SHUFFLE(3, 3, 2, 1)),
                                   _mm_shuffle_ps(Cx, Cx, _MM_SHUFFLE(2, 1, 0, 0)));
            __m128 dy = b == 0 ? _mm_sub_ps(C[1][c], Ym[c])
                               : _mm_sub_ps(Yp[c], C[0][c]);
            __m128 dz = c == 0 ? _mm_sub_ps(C[b][1], Zm[b])
                               : _mm_sub_ps(Zp[b], C[b][0]);
            __m128 t0 = _mm_unpacklo_ps(dx, dy);   /* dx0 dy0 dx1 dy1 */
            __m128 t1 = _mm_unpackhi_ps(dx, dy);   /* dx2 dy2 dx3 dy3 */
            lo[b + 2 * c] = _mm_shuffle_ps(t0, dz, _MM_SHUFFLE(1, 1, 3, 2));
            hi[b + 2 * c] = _mm_shuffle_ps(t1, dz, _MM_SHUFFLE(2, 2, 1, 0));
        }
}

EC_INLINE __m128 grow_lerp(__m128 a, __m128 b, __m128 f)
{
    return _mm_add_ps(a, _mm_mul_ps(f, _mm_sub_ps(b, a)));
}

/* Gradients of the n samples at (ux[q], uy[q], uz[q]) into gq[q] = (g_x,
 * g_y, g_z, -): ec__grad_voxel_ty's bits. */
EC_INLINE void grow_gradients(const ec_volume *v, int32_t type,
                              const float *ux, const float *uy,
                              const float *uz, int32_t n, __m128 *gq)
{
    const __m128 den = _mm_setr_ps(2.0f * v->s[0], 2.0f * v->s[1],
                                   2.0f * v->s[2], 1.0f);
    __m128 lo[4], hi[4];
    int32_t ci = -1, cj = -1, ck = -1, q;
    for (q = 0; q < n; q++) {
        int32_t i = ec__cell(ux[q], v->n[0]), j = ec__cell(uy[q], v->n[1]);
        int32_t k = ec__cell(uz[q], v->n[2]);
        __m128 fx, fy, fz, x0, x1, x2, x3, y0, y1;
        if (i != ci || j != cj || k != ck) {
            grow_cell(v, type, i, j, k, lo, hi);
            ci = i;
            cj = j;
            ck = k;
        }
        fx = _mm_set1_ps(ux[q] - (float)i);
        fy = _mm_set1_ps(uy[q] - (float)j);
        fz = _mm_set1_ps(uz[q] - (float)k);
        x0 = grow_lerp(lo[0], hi[0], fx);  /* (j, k) */
        x1 = grow_lerp(lo[1], hi[1], fx);  /* (j+1, k) */
        x2 = grow_lerp(lo[2], hi[2], fx);  /* (j, k+1) */
        x3 = grow_lerp(lo[3], hi[3], fx);  /* (j+1, k+1) */
        y0 = grow_lerp(x0, x1, fy);
        y1 = grow_lerp(x2, x3, fy);
        gq[q] = _mm_div_ps(grow_lerp(y0, y1, fz), den);
    }
}

#endif /* EC_SIMD_GRAD_ROWS_H */
