/* SPDX-License-Identifier: MIT */
/*
 * Transparency classification of blocks and cells for one corrected TF.
 *
 * A scalar range [lo, hi] is transparent when every table entry that a
 * lookup of any v in the range can read has opacity exactly 0. The lookup
 * x(v) = clamp((v - lo_tf) * scale) is monotone in v, so the entries read
 * lie between index(x(lo)) and index(x(hi)) + 1, and one prefix count of
 * non-zero entries answers the question in O(1).
 *
 * The range is first widened by |v| * 2^-16 + 16 * FLT_MIN: a trilinear
 * value computed in float can leave the hull of its 8 corners by a few
 * ulps (a + f*(b - a) is not bounded by a and b when their signs differ),
 * and flush-to-zero can move it by FLT_MIN. The widening is far larger
 * than both, so "transparent" implies "every sample inside is empty".
 */
#include "render_internal.h"

static int range_clear(const ec__tfmap *tf, const int32_t *nzc, float lo,
                       float hi)
{
    float mag = fabsf(lo) > fabsf(hi) ? fabsf(lo) : fabsf(hi);
    float d = mag * (1.0f / 65536.0f) + 16.0f * FLT_MIN;
    int32_t m0 = ec__tf_index(tf, ec__tf_x(tf, lo - d));
    int32_t m1 = ec__tf_index(tf, ec__tf_x(tf, hi + d)) + 1;
    return nzc[m1 + 1] - nzc[m0] == 0;
}

/* 1: every entry the range may read is non-zero (no cell inside can be
 * transparent). */
static int range_solid(const ec__tfmap *tf, const int32_t *nzc, float lo,
                       float hi)
{
    float mag = fabsf(lo) > fabsf(hi) ? fabsf(lo) : fabsf(hi);
    float d = mag * (1.0f / 65536.0f) + 16.0f * FLT_MIN;
    int32_t m0 = ec__tf_index(tf, ec__tf_x(tf, lo - d));
    int32_t m1 = ec__tf_index(tf, ec__tf_x(tf, hi + d)) + 1;
    return nzc[m1 + 1] - nzc[m0] == m1 + 1 - m0;
}

static size_t words(size_t bits) { return (bits + 63) / 64; }

ec_status ec__class_alloc(const ec_ctx *ctx, const ec_pyramid *pyr, int cells,
                          ec__class *c)
{
    size_t npb, ncell, npc;
    int a;
    ec_memset(c, 0, sizeof *c);
    for (a = 0; a < 3; a++) {
        c->pb[a] = pyr->nb[0][a] + 2;
        c->pc[a] = pyr->nc[a] + 2;
    }
    npb = (size_t)c->pb[0] * (size_t)c->pb[1] * (size_t)c->pb[2];
    c->blk_t = (uint8_t *)ec__calloc(ctx, pyr->n_blocks, 1);
    c->blk_n = (uint8_t *)ec__calloc(ctx, npb, 1);
    if (!c->blk_t || !c->blk_n) goto oom;
    if (cells) {
        ncell = (size_t)pyr->nc[0] * (size_t)pyr->nc[1] * (size_t)pyr->nc[2];
        npc = (size_t)c->pc[0] * (size_t)c->pc[1] * (size_t)c->pc[2];
        c->cell_t = (uint64_t *)ec__calloc(ctx, words(ncell), 8);
        c->cell_n = (uint64_t *)ec__calloc(ctx, words(npc), 8);
        if (!c->cell_t || !c->cell_n) goto oom;
    }
    return EC_OK;
oom:
    ec__class_free(ctx, c);
    return EC_ENOMEM;
}

void ec__class_free(const ec_ctx *ctx, ec__class *c)
{
    ec__free(ctx, c->blk_t);
    ec__free(ctx, c->blk_n);
    ec__free(ctx, c->cell_t);
    ec__free(ctx, c->cell_n);
    ec__free(ctx, c->nzc);
    c->blk_t = c->blk_n = NULL;
    c->cell_t = c->cell_n = NULL;
    c->nzc = NULL;
}

static inline void set_bit(uint64_t *b, size_t i, int v)
{
    uint64_t m = (uint64_t)1 << (i & 63);
    if (v) b[i >> 6] |= m;
    else b[i >> 6] &= ~m;
}

static void classify_cells(const ec_pyramid *pyr, const ec__tfmap *tf,
                           ec__class *c)
{
    const ec_volume *vol = pyr->vol;
    const int32_t *nc = pyr->nc, B = pyr->leaf;
    const int32_t *nb = pyr->nb[0];
    int32_t bi, bj, bk, i, j, k;
    /* cell transparency, a leaf block at a time */
    for (bk = 0; bk < nb[2]; bk++)
        for (bj = 0; bj < nb[1]; bj++)
            for (bi = 0; bi < nb[0]; bi++) {
                size_t b = (size_t)bi + (size_t)nb[0] *
                           ((size_t)bj + (size_t)nb[1] * bk);
                const float *mm = pyr->mm + 2 * b;
                int mode; /* 1 all clear, 0 all solid, 2 per cell */
                int32_t i0 = bi * B, j0 = bj * B, k0 = bk * B;
                int32_t i1 = i0 + B < nc[0] ? i0 + B : nc[0];
                int32_t j1 = j0 + B < nc[1] ? j0 + B : nc[1];
                int32_t k1 = k0 + B < nc[2] ? k0 + B : nc[2];
                if (c->blk_t[b]) mode = 1;
                else if (range_solid(tf, c->nzc, mm[0], mm[1])) mode = 0;
                else mode = 2;
                for (k = k0; k < k1; k++)
                    for (j = j0; j < j1; j++)
                        for (i = i0; i < i1; i++) {
                            size_t ci = (size_t)i + (size_t)nc[0] *
                                        ((size_t)j + (size_t)nc[1] * k);
                            int v = mode;
                            if (mode == 2) {
                                float q[8], lo, hi;
                                int t;
                                ec__corners(vol, i, j, k, q);
                                lo = hi = q[0];
                                for (t = 1; t < 8; t++) {
                                    lo = q[t] < lo ? q[t] : lo;
                                    hi = q[t] > hi ? q[t] : hi;
                                }
                                v = range_clear(tf, c->nzc, lo, hi);
                            }
                            set_bit(c->cell_t, ci, v);
                        }
            }
    /* padded cell neighbourhood bits; cells outside the grid are clear */
    for (k = -1; k <= nc[2]; k++)
        for (j = -1; j <= nc[1]; j++)
            for (i = -1; i <= nc[0]; i++) {
                size_t pi = (size_t)(i + 1) + (size_t)c->pc[0] *
                            ((size_t)(j + 1) + (size_t)c->pc[1] * (k + 1));
                /* block shortcut: leaf block (padded) of this cell */
                int32_t qb[3], cc[3], a, v = 1, di, dj, dk;
                cc[0] = i; cc[1] = j; cc[2] = k;
                for (a = 0; a < 3; a++)
                    qb[a] = cc[a] < 0 ? -1 : (cc[a] >= nc[a] ? nb[a]
                                                              : cc[a] / B);
                /* a cell in (or padding next to) an NB block has clear
                 * neighbours only if it is inside that block: cells of
                 * block b have neighbours within blocks b-1..b+1 */
                if (c->blk_n[(size_t)(qb[0] + 1) + (size_t)c->pb[0] *
                             ((size_t)(qb[1] + 1) + (size_t)c->pb[1] *
                              (qb[2] + 1))]) {
                    set_bit(c->cell_n, pi, 1);
                    continue;
                }
                for (dk = -1; dk <= 1 && v; dk++)
                    for (dj = -1; dj <= 1 && v; dj++)
                        for (di = -1; di <= 1 && v; di++) {
                            int32_t x = i + di, y = j + dj, z = k + dk;
                            if (x < 0 || y < 0 || z < 0 || x >= nc[0] ||
                                y >= nc[1] || z >= nc[2])
                                continue;
                            v = ec__bit(c->cell_t,
                                        (size_t)x + (size_t)nc[0] *
                                        ((size_t)y + (size_t)nc[1] * z));
                        }
                set_bit(c->cell_n, pi, v);
            }
}

void ec__classify(const ec_pyramid *pyr, const ec__tfmap *tf, ec__class *c)
{
    int32_t l, i, j, k, di, dj, dk;
    size_t b;
    int32_t run = 0;
    /* prefix count of non-zero opacities */
    c->nzc[0] = 0;
    for (i = 0; i < tf->m; i++)
        c->nzc[i + 1] = c->nzc[i] + (tf->table[4 * (size_t)i + 3] != 0.0f);
    (void)run;
    for (l = 0; l < pyr->n_levels; l++) {
        size_t n = (size_t)pyr->nb[l][0] * pyr->nb[l][1] * pyr->nb[l][2];
        for (b = 0; b < n; b++) {
            const float *mm = pyr->mm + 2 * (pyr->off[l] + b);
            c->blk_t[pyr->off[l] + b] =
                (uint8_t)range_clear(tf, c->nzc, mm[0], mm[1]);
        }
    }
    /* padded leaf neighbourhood: blocks outside the grid are clear */
    {
        const int32_t *nb = pyr->nb[0];
        for (k = -1; k <= nb[2]; k++)
            for (j = -1; j <= nb[1]; j++)
                for (i = -1; i <= nb[0]; i++) {
                    int v = 1;
                    for (dk = -1; dk <= 1 && v; dk++)
                        for (dj = -1; dj <= 1 && v; dj++)
                            for (di = -1; di <= 1 && v; di++) {
                                int32_t x = i + di, y = j + dj, z = k + dk;
                                if (x < 0 || y < 0 || z < 0 || x >= nb[0] ||
                                    y >= nb[1] || z >= nb[2])
                                    continue;
                                v = c->blk_t[(size_t)x + (size_t)nb[0] *
                                             ((size_t)y + (size_t)nb[1] * z)];
                            }
                    c->blk_n[(size_t)(i + 1) + (size_t)c->pb[0] *
                             ((size_t)(j + 1) + (size_t)c->pb[1] * (k + 1))] =
                        (uint8_t)v;
                }
    }
    if (c->cell_t) classify_cells(pyr, tf, c);
}
