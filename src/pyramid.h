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
    void *mm;                     /* min, max per block, a pair of
                                     mm_type: the volume's own type
                                     (EC_U8, EC_U16, EC_I16: 2 or 4 bytes
                                     a block), floats for EC_F32 */
    int32_t mm_type;
    int32_t users;                /* renderers created on it (atomic) */
};

/* The min and max of block b (index over all levels) as floats. Every
 * u8/u16/i16 value is a float exactly and float conversion is monotone,
 * so these are the floats of the block's voxels' min and max, as a float
 * pyramid would hold them. Read by the classification, once a block per
 * TF, never per sample. */
static inline void ec__pyr_range(const ec_pyramid *p, size_t b, float *lo,
                                 float *hi)
{
    switch (p->mm_type) {
    case EC_U8: {
        const uint8_t *m = (const uint8_t *)p->mm + 2 * b;
        *lo = (float)m[0];
        *hi = (float)m[1];
        break;
    }
    case EC_U16: {
        const uint16_t *m = (const uint16_t *)p->mm + 2 * b;
        *lo = (float)m[0];
        *hi = (float)m[1];
        break;
    }
    case EC_I16: {
        const int16_t *m = (const int16_t *)p->mm + 2 * b;
        *lo = (float)m[0];
        *hi = (float)m[1];
        break;
    }
    default: {
        const float *m = (const float *)p->mm + 2 * b;
        *lo = m[0];
        *hi = m[1];
        break;
    }
    }
}

/* Bytes of one block's min/max pair for a volume type. */
static inline size_t ec__pyr_pair_bytes(int32_t type)
{
    return type == EC_U8 ? 2 : (type == EC_F32 ? 8 : 4);
}

#endif /* EC_PYRAMID_H */
