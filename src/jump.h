/* SPDX-License-Identifier: MIT */
/*
 * The jumps of the sampling loop, taken by ec__march at a batch head in
 * empty space: each returns the first sample past a box of cells that
 * holds sample k and is proven transparent, every sample in between
 * checked to lie in the box (ec__jump_box, jump.c). The box of a
 * transparent pyramid block and the distance map's cube are found here,
 * inline in ec__march's loop.
 */
#ifndef EC_JUMP_H
#define EC_JUMP_H

#include "frame.h"
#include "pyramid.h"
#include "classify.h"

/* Sample k (in the domain) lies in the box of cells [b0, b1]; returns the
 * first sample after it that may lie outside the box: every sample in
 * between has been checked to lie inside (by monotonicity, checking the
 * last one suffices). */
int32_t ec__jump_box(const ec__frame *fr, const ec__ray *r, int32_t k,
                     const int32_t b0[3], const int32_t b1[3]);

static inline size_t ec__blk_index(const ec_pyramid *p, int l, int32_t i,
                                   int32_t j, int32_t k)
{
    return p->off[l] + (size_t)i +
           (size_t)p->nb[l][0] * ((size_t)j + (size_t)p->nb[l][1] * k);
}

/* Sample k lies in the transparent leaf block b: jump past the largest
 * transparent block of the pyramid that contains it, if that block is at
 * level min_level or above; else return k (no jump). */
static inline int32_t ec__jump_blocks(const ec__frame *fr, const ec__ray *r,
                                      int32_t k, const int32_t b[3],
                                      int min_level)
{
    const ec_pyramid *p = fr->pyr;
    const uint8_t *bt = fr->cls->blk_t;
    int32_t b0[3], b1[3];
    int l = 0, a;
    while (l + 1 < p->n_levels &&
           bt[ec__blk_index(p, l + 1, b[0] >> (l + 1), b[1] >> (l + 1),
                            b[2] >> (l + 1))])
        l++;
    if (l < min_level) return k;
    for (a = 0; a < 3; a++) {
        int32_t q = b[a] >> l;
        int64_t lo = ((int64_t)q << l) * p->leaf;
        int64_t hi = (((int64_t)q + 1) << l) * p->leaf - 1;
        if (hi > fr->nc[a] - 1) hi = fr->nc[a] - 1;
        b0[a] = (int32_t)lo;
        b1[a] = (int32_t)hi;
    }
    return ec__jump_box(fr, r, k, b0, b1);
}

/* Sample k lies in cell c with distance-map value D >= 1: every cell of
 * the cube of chessboard radius D - 1 around c is transparent (distance.c).
 * Jump past that cube, clipped to the cell grid (samples lie in the grid).
 * D = 1 gives the box of the cell itself: one verified jump instead of
 * interpolating the two or three (empty) samples a ray has in a cell
 * (docs/ALGORITHM.md section 7). */
static inline int32_t ec__jump_dist(const ec__frame *fr, const ec__ray *r,
                                    int32_t k, const int32_t c[3], int32_t D)
{
    int32_t b0[3], b1[3];
    int a;
    for (a = 0; a < 3; a++) {
        b0[a] = c[a] - (D - 1) > 0 ? c[a] - (D - 1) : 0;
        b1[a] = c[a] + (D - 1) < fr->nc[a] - 1 ? c[a] + (D - 1) : fr->nc[a] - 1;
    }
    return ec__jump_box(fr, r, k, b0, b1);
}

#endif /* EC_JUMP_H */
