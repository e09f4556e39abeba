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

struct ec__pool;

/* A classification with its TF tables (struct ec_class of the public
 * header): the opacity-corrected table of one TF at one step and the
 * block and cell flags of the pyramid under it. A renderer owns one (made
 * by ec_render_set_tf, corrected and reclassified at the frames' steps)
 * or uses a shared one (ec_class_create: made for one step, immutable,
 * read by any number of renderers at once). */
struct ec_class {
    const ec_ctx *ctx;     /* its memory came from this ctx's allocator */
    const ec_pyramid *pyr;
    float *raw;            /* a renderer's own: the uncorrected table (m*4);
                              NULL in a shared one */
    float *table;          /* corrected for dt (m*4) */
    float *alpha2;         /* its opacity pairs (2m) */
    int32_t m;
    float lo, hi, lref;
    double dt;             /* step the table is corrected for; 0: none */
    float dt_f;            /* shared: that step as a frame's dt */
    int32_t valid;         /* c holds the classification of table */
    int32_t shared;        /* 1: made by ec_class_create */
    int32_t users;         /* shared: renderers using it (atomic) */
    size_t bits_bytes;     /* held by the struct and the classification's
                              arrays (per pyramid: kept across TFs) */
    size_t tab_bytes;      /* held by the tables (per TF) */
    uint8_t *dmap;         /* shared, made with EC_DISTANCE: the distance
                              map of c (ec__dist.d), else NULL */
    size_t dmap_bytes;
    ec__class c;
};

/* New tables for ec__tfc_set_tables: raw (own only), table, alpha2 and
 * the classification's prefix counts and zero runs, all m-sized. */
typedef struct ec__tfc_tables {
    float *raw, *table, *alpha2;
    int32_t *nzc, *zrun;
    size_t bytes;
} ec__tfc_tables;

/* classify.c. The struct and its classification arrays (cells as in
 * ec__class_alloc), no tables yet. */
ec_status ec__tfc_alloc(const ec_ctx *ctx, const ec_pyramid *pyr, int cells,
                        int32_t n_workers, ec_class **out);
/* Tables for m entries (raw too if own); EC_ENOMEM leaves *t empty. */
ec_status ec__tfc_tables_alloc(const ec_ctx *ctx, int32_t m, int own,
                               ec__tfc_tables *t);
void ec__tfc_tables_free(const ec_ctx *ctx, ec__tfc_tables *t);
/* Installs t for tf in c (freeing c's previous tables; raw gets tf's
 * table), to be corrected and classified at the next ec__tfc_prepare. */
void ec__tfc_set_tables(ec_class *c, ec__tfc_tables *t, const ec_tf *tf);
/* Frees c (NULL: nothing). */
void ec__tfc_free(ec_class *c);
/* Corrects c's table for dt and lref from raw (c->raw, or the TF's own
 * table for a shared one), and reclassifies when the set of zero-opacity
 * entries changed (or c was never classified). Returns 1 if it
 * classified. Allocates nothing. */
int ec__tfc_prepare(ec_class *c, const float *raw, double dt, double lref,
                    struct ec__pool *pool);
/* The lookup of c's corrected table (table, alpha2, m, lo, scale, xmax)
 * and its scale in double. */
void ec__tfc_map(const ec_class *c, ec__tfmap *map, double *scale_d);

/* classify.c. cells: 0 no cell bits, 1 the cell transparency bits
 * (cell_t). */
ec_status ec__class_alloc(const ec_ctx *ctx, const ec_pyramid *pyr,
                          int cells, int32_t n_workers, ec__class *c);
void ec__class_free(const ec_ctx *ctx, ec__class *c);
/* Classifies blocks (and cells when allocated) for a corrected table. */
void ec__classify(const ec_pyramid *pyr, const ec__tfmap *tf, ec__class *c,
                  struct ec__pool *pool);

#endif /* EC_CLASSIFY_H */
