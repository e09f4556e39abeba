/* SPDX-License-Identifier: MIT */
/*
 * Classification (classify.c): which pyramid blocks and cells are
 * transparent under the current TF, as flag and bit arrays.
 */
#ifndef EC_CLASSIFY_H
#define EC_CLASSIFY_H

#include "pyramid.h"
#include "tf.h"

/* Classification of the current TF, owned by the renderer.
 * Cell bits are stored block-major: the B^3 cells of leaf block b occupy
 * wpb words from b*wpb, cell (lx,ly,lz) of the block at bit
 * lx + B*(ly + B*lz). Whole blocks are then set with a word store, and a
 * sample's cell bit sits next to its block's other cells. */
typedef struct ec__class {
    uint8_t *blk_t;        /* per block of every pyramid level: transparent */
    uint8_t *blk_n;        /* padded leaf grid, the corridor flags: the
                              block (if real) and every real cell within
                              `shell` cells of it transparent */
    int32_t shell;         /* 1 with cell bits, else the leaf size (the
                              26 neighbour blocks) */
    int32_t pb[3];         /* padded leaf grid dims: nb + 2 */
    uint8_t *blk_nh;       /* AND pyramid of blk_n: level l >= 1 holds, per
                              cube of 2^l x 2^l x 2^l padded leaf blocks
                              (clipped to the grid), the AND of their
                              blk_n; level l starts at nh_off[l] */
    int32_t nh_levels;     /* levels 1 .. nh_levels - 1 exist */
    int32_t nh_dims[EC_PYR_MAX_LEVELS][3];
    size_t nh_off[EC_PYR_MAX_LEVELS];
    uint64_t *blk_b;       /* leaf blocks, one bit each (index i + nb0 *
                              (j + nb1 * k)): not transparent and with a
                              transparent or out-of-grid block among its
                              26 neighbours, the blocks a ray from a
                              transparent eye can enter first (the start
                              buffer, docs/ALGORITHM.md); NULL without
                              cell bits */
    size_t n_blk_b;        /* words of blk_b */
    int64_t n_boundary;    /* bits set in blk_b */
    int32_t wpb;           /* 64-bit words a block of cell bits */
    uint64_t *cell_t;      /* cells: transparent (NULL if unused) */
    int32_t *cdiv[3];      /* per axis, cell c in [-1, nc]: [c+1] = block
                              floor(c/B) */
    int32_t *cmod[3];      /* [c+1] = c - B*floor(c/B) */
    int32_t *nzc;          /* prefix count of non-zero opacity entries, m+2 */
    int32_t *zrun;         /* per entry: id (>= 1) of its run of zero
                              opacities, 0 where non-zero; m entries */
    float margin;          /* widening of every scalar range (see classify.c) */
    int32_t *scratch_id;   /* per worker: (B+1)^3 run ids of one block's
                              voxels */
    uint8_t *scratch_line; /* per worker: one grid line for the erosion */
    size_t line_size;
} ec__class;

static inline int ec__bit(const uint64_t *b, size_t i)
{
    return (int)((b[i >> 6] >> (i & 63)) & 1u);
}

/* Bit of real cell (x, y, z) in a block-major array over the real block
 * grid with dims bd. */
static inline int ec__cellbit(const ec__class *cl, const uint64_t *bits,
                              const int32_t bd[3], int32_t B,
                              int32_t x, int32_t y, int32_t z)
{
    size_t b = (size_t)cl->cdiv[0][x + 1] + (size_t)bd[0] *
               ((size_t)cl->cdiv[1][y + 1] + (size_t)bd[1] *
                (size_t)cl->cdiv[2][z + 1]);
    size_t bit = (size_t)cl->cmod[0][x + 1] + (size_t)B *
                 ((size_t)cl->cmod[1][y + 1] + (size_t)B *
                  (size_t)cl->cmod[2][z + 1]);
    return ec__bit(bits + b * (size_t)cl->wpb, bit);
}

/* classify.c. cells: 0 no cell bits, 1 the cell transparency bits
 * (cell_t). */
ec_status ec__class_alloc(const ec_ctx *ctx, const ec_pyramid *pyr,
                          int cells, int32_t n_workers, ec__class *c);
void ec__class_free(const ec_ctx *ctx, ec__class *c);
/* Classifies blocks (and cells when allocated) for a corrected table. */
struct ec__pool;
void ec__classify(const ec_pyramid *pyr, const ec__tfmap *tf, ec__class *c,
                  struct ec__pool *pool);

#endif /* EC_CLASSIFY_H */
