/* SPDX-License-Identifier: MIT */
/*
 * Distance map (distance.c): per cell, the chessboard distance to the
 * nearest non-transparent cell, built from a classification.
 */
#ifndef EC_DISTANCE_H
#define EC_DISTANCE_H

#include "classify.h"

/* Chessboard distance map of the cell transparency (distance.c). */
#define EC__DIST_MAX 255
typedef struct ec__dist {
    uint8_t *d;            /* per cell, x fastest: chessboard distance in
                              cells to the nearest non-transparent cell,
                              saturated at EC__DIST_MAX; 0: not transparent */
    int32_t nc[3];         /* cells per axis */
    int32_t *scratch;      /* per worker: 5 lines of `line` ints */
    size_t line;           /* longest grid line, cells */
    size_t bytes;          /* memory held (map and scratch) */
} ec__dist;

/* distance.c: the map and per-worker scratch for the pyramid's cell grid;
 * build from the cell bits of a classification (cl->cell_t allocated). */
ec_status ec__dist_alloc(const ec_ctx *ctx, const ec_pyramid *pyr,
                         int32_t n_workers, ec__dist *d);
void ec__dist_free(const ec_ctx *ctx, ec__dist *d);
void ec__dist_build(const ec_pyramid *pyr, const ec__class *cl, ec__dist *d,
                    struct ec__pool *pool);

#endif /* EC_DISTANCE_H */
