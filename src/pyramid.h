/* SPDX-License-Identifier: MIT */
/*
 * Min-max pyramids (pyramid.c): struct ec_pyramid and the largest number
 * of levels.
 */
#ifndef EC_PYRAMID_H
#define EC_PYRAMID_H

#include "internal.h"

/* Levels of the largest pyramid: an axis of INT32_MAX voxels with leaf 2
 * has 2^30 leaf blocks, 31 levels; the classification's AND pyramid over
 * the padded block grid (2^30 + 2 blocks) takes one more. */
#define EC_PYR_MAX_LEVELS 34

struct ec_pyramid {
    ec_ctx *ctx;
    const ec_volume *vol;
    int32_t leaf;                 /* leaf block edge, cells */
    int32_t nc[3];                /* cells per axis: n-1 */
    int32_t n_levels;             /* level 0 = leaves .. last = root */
    int32_t nb[EC_PYR_MAX_LEVELS][3]; /* blocks per axis per level */
    size_t off[EC_PYR_MAX_LEVELS];    /* first block of each level */
    size_t n_blocks;              /* all levels */
    float *mm;                    /* min, max per block (2 floats) */
    int32_t users;                /* renderers created on it (atomic) */
};

#endif /* EC_PYRAMID_H */
