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
 * Every range is first widened by margin = max|v| * 2^-16 + 16 * FLT_MIN
 * (max|v| over the whole volume): a trilinear value computed in float can
 * leave the hull of its 8 corners by a few ulps of max|v| (a + f*(b - a) is
 * not bounded by a and b when their signs differ), and flush-to-zero can
 * move it by FLT_MIN. The margin is far larger than both, so "transparent"
 * implies "every sample inside is empty". One margin for all ranges makes
 * the test separable: a cell is transparent exactly when the widened values
 * of its 8 corners all fall in one run of zero-opacity entries.
 *
 * Cost: O(blocks) for the pyramid; cells are visited one by one only in
 * leaf blocks that straddle the TF's zero set (neither transparent nor
 * solid).
 */
#include "classify.h"
#include "ctx.h"
#include "volume.h"
#include "pyramid.h"
#include "tf.h"
#include "pool.h"

static void range_index(const ec__tfmap *tf, float margin, float lo, float hi,
                        int32_t *m0, int32_t *m1)
{
    *m0 = ec__tf_index(tf, ec__tf_x(tf, lo - margin));
    *m1 = ec__tf_index(tf, ec__tf_x(tf, hi + margin)) + 1;
}

/* Zero run holding every entry a lookup of v (widened) may read, or 0. */
static inline int32_t value_run(const ec__tfmap *tf, const int32_t *zrun,
                                float margin, float v)
{
    int32_t m0 = ec__tf_index(tf, ec__tf_x(tf, v - margin));
    int32_t m1 = ec__tf_index(tf, ec__tf_x(tf, v + margin)) + 1;
    int32_t r = zrun[m0];
    return r != 0 && zrun[m1] == r ? r : 0;
}

/* 1: every entry a value of [lo, hi] may read has opacity 0. */
static int range_clear(const ec__tfmap *tf, const ec__class *c, float lo,
                       float hi)
{
    const int32_t *nzc = c->nzc;
    int32_t m0, m1;
    range_index(tf, c->margin, lo, hi, &m0, &m1);
    return nzc[m1 + 1] - nzc[m0] == 0;
}

/* 1: every entry it may read is non-zero, so no sub-range is clear. */
static int range_solid(const ec__tfmap *tf, const ec__class *c, float lo,
                       float hi)
{
    const int32_t *nzc = c->nzc;
    int32_t m0, m1;
    range_index(tf, c->margin, lo, hi, &m0, &m1);
    return nzc[m1 + 1] - nzc[m0] == m1 + 1 - m0;
}

ec_status ec__class_alloc(const ec_ctx *ctx, const ec_pyramid *pyr, int cells,
                          int32_t n_workers, ec__class *c)
{
    size_t npb, nb, bits;
    int a;
    ec_memset(c, 0, sizeof *c);
    for (a = 0; a < 3; a++) c->pb[a] = pyr->nb[0][a] + 2;
    npb = (size_t)c->pb[0] * (size_t)c->pb[1] * (size_t)c->pb[2];
    nb = (size_t)pyr->nb[0][0] * pyr->nb[0][1] * pyr->nb[0][2];
    c->blk_t = (uint8_t *)ec__calloc(ctx, pyr->n_blocks, 1);
    c->blk_n = (uint8_t *)ec__calloc(ctx, npb, 1);
    {
        int32_t mx = 0;
        for (a = 0; a < 3; a++) mx = c->pb[a] > mx ? c->pb[a] : mx;
        c->line_size = (size_t)mx + 2;
        c->scratch_line = (uint8_t *)ec__calloc(ctx, (size_t)n_workers,
                                                c->line_size);
    }
    if (!c->blk_t || !c->blk_n || !c->scratch_line) goto oom;
    {
        /* AND pyramid of blk_n, halving until one cube remains */
        size_t tot = 0;
        int32_t l = 0, d[3];
        for (a = 0; a < 3; a++) d[a] = c->pb[a];
        while ((d[0] > 1 || d[1] > 1 || d[2] > 1) &&
               l + 1 < EC_PYR_MAX_LEVELS) {
            l++;
            for (a = 0; a < 3; a++) {
                d[a] = (d[a] + 1) / 2;
                c->nh_dims[l][a] = d[a];
            }
            c->nh_off[l] = tot;
            tot += (size_t)d[0] * (size_t)d[1] * (size_t)d[2];
        }
        c->nh_levels = l + 1;
        c->blk_nh = (uint8_t *)ec__calloc(ctx, tot ? tot : 1, 1);
        if (!c->blk_nh) goto oom;
    }
    bits = (size_t)pyr->leaf * pyr->leaf * pyr->leaf;
    c->wpb = (int32_t)((bits + 63) / 64);
    for (a = 0; a < 3; a++) {
        int32_t n = pyr->nc[a] + 2, i;
        c->cdiv[a] = (int32_t *)ec__calloc(ctx, (size_t)n, sizeof(int32_t));
        c->cmod[a] = (int32_t *)ec__calloc(ctx, (size_t)n, sizeof(int32_t));
        if (!c->cdiv[a] || !c->cmod[a]) goto oom;
        for (i = 0; i < n; i++) {
            int32_t q = i - 1;
            int32_t d = q < 0 ? -1 : q / pyr->leaf;
            c->cdiv[a][i] = d;
            c->cmod[a][i] = q - d * pyr->leaf;
        }
    }
    {
        double mag = ec_fabs((double)pyr->vol->vmin);
        if (ec_fabs((double)pyr->vol->vmax) > mag) mag = ec_fabs((double)pyr->vol->vmax);
        c->margin = (float)(mag / 65536.0) + 16.0f * FLT_MIN;
    }
    if (cells) {
        size_t e1 = (size_t)pyr->leaf + 1;
        c->scratch_id = (int32_t *)ec__calloc(ctx, (size_t)n_workers * e1 * e1 * e1,
                                              sizeof(int32_t));
        c->cell_t = (uint64_t *)ec__calloc(ctx, nb * (size_t)c->wpb, 8);
        c->n_blk_b = (nb + 63) / 64;
        c->blk_b = (uint64_t *)ec__calloc(ctx, c->n_blk_b, 8);
        if (!c->scratch_id || !c->cell_t || !c->blk_b) goto oom;
    }
    return EC_OK;
oom:
    ec__class_free(ctx, c);
    return EC_ENOMEM;
}

void ec__class_free(const ec_ctx *ctx, ec__class *c)
{
    int a;
    ec__free(ctx, c->blk_t);
    ec__free(ctx, c->blk_n);
    ec__free(ctx, c->blk_nh);
    ec__free(ctx, c->cell_t);
    ec__free(ctx, c->blk_b);
    c->blk_b = NULL;
    ec__free(ctx, c->nzc);
    ec__free(ctx, c->zrun);
    ec__free(ctx, c->scratch_id);
    ec__free(ctx, c->scratch_line);
    c->scratch_line = NULL;
    c->zrun = NULL;
    c->scratch_id = NULL;
    for (a = 0; a < 3; a++) {
        ec__free(ctx, c->cdiv[a]);
        ec__free(ctx, c->cmod[a]);
        c->cdiv[a] = c->cmod[a] = NULL;
    }
    c->blk_t = c->blk_n = c->blk_nh = NULL;
    c->cell_t = NULL;
    c->nzc = NULL;
}

/* The boundary bits blk_b from the leaf flags blk_t: a block that is not
 * transparent and has a transparent 26-neighbour, or one outside the grid.
 * The test stops at the first such neighbour. */
static void boundary_bits(const ec_pyramid *pyr, ec__class *c)
{
    const int32_t *nb = pyr->nb[0];
    int32_t i, j, k;
    size_t b = 0;
    int64_t count = 0;
    ec_memset(c->blk_b, 0, c->n_blk_b * 8);
    for (k = 0; k < nb[2]; k++)
        for (j = 0; j < nb[1]; j++)
            for (i = 0; i < nb[0]; i++, b++) {
                int edge, found = 0, di, dj, dk;
                if (c->blk_t[b]) continue;
                edge = i == 0 || j == 0 || k == 0 || i == nb[0] - 1 ||
                       j == nb[1] - 1 || k == nb[2] - 1;
                for (dk = -1; dk <= 1 && !edge && !found; dk++)
                    for (dj = -1; dj <= 1 && !found; dj++)
                        for (di = -1; di <= 1 && !found; di++)
                            found = c->blk_t[b + (ptrdiff_t)di +
                                             (ptrdiff_t)nb[0] *
                                             ((ptrdiff_t)dj +
                                              (ptrdiff_t)nb[1] * dk)];
                if (edge || found) {
                    c->blk_b[b >> 6] |= (uint64_t)1 << (b & 63);
                    count++;
                }
            }
    c->n_boundary = count;
}

/* In-place 3x3x3 erosion (AND over the neighbourhood) of a dense byte
 * grid of dims d, done separably: along x, then y, then z. Values outside
 * the grid count as 1. line holds max(d) + 2 bytes. */
static void erode3(uint8_t *g, const int32_t d[3], uint8_t *line)
{
    int a;
    for (a = 0; a < 3; a++) {
        size_t st = a == 0 ? 1 : (a == 1 ? (size_t)d[0] : (size_t)d[0] * d[1]);
        int32_t n = d[a], o1 = a == 0 ? 1 : 0, o2 = a == 2 ? 1 : 2;
        int32_t p, q, i;
        for (q = 0; q < d[o2 == 2 ? 2 : 1]; q++)
            for (p = 0; p < d[o1]; p++) {
                size_t base;
                if (a == 0) base = (size_t)d[0] * ((size_t)p + (size_t)d[1] * q);
                else if (a == 1) base = (size_t)p + (size_t)d[0] * d[1] * q;
                else base = (size_t)p + (size_t)d[0] * q;
                line[0] = 1;
                line[n + 1] = 1;
                for (i = 0; i < n; i++) line[i + 1] = g[base + st * (size_t)i];
                for (i = 0; i < n; i++)
                    g[base + st * (size_t)i] =
                        (uint8_t)(line[i] & line[i + 1] & line[i + 2]);
            }
    }
}

/* Level l of the AND pyramid from level l - 1 (level 0: blk_n). */
static void nh_build(ec__class *c)
{
    int32_t l;
    for (l = 1; l < c->nh_levels; l++) {
        const uint8_t *src = l == 1 ? c->blk_n : c->blk_nh + c->nh_off[l - 1];
        const int32_t *sd = l == 1 ? c->pb : c->nh_dims[l - 1];
        const int32_t *dd = c->nh_dims[l];
        uint8_t *dst = c->blk_nh + c->nh_off[l];
        int32_t i, j, k, di, dj, dk;
        for (k = 0; k < dd[2]; k++)
            for (j = 0; j < dd[1]; j++)
                for (i = 0; i < dd[0]; i++) {
                    uint8_t v = 1;
                    for (dk = 0; dk < 2; dk++)
                        for (dj = 0; dj < 2; dj++)
                            for (di = 0; di < 2; di++) {
                                int32_t x = 2 * i + di, y = 2 * j + dj;
                                int32_t z = 2 * k + dk;
                                if (x < sd[0] && y < sd[1] && z < sd[2])
                                    v &= src[(size_t)x + (size_t)sd[0] *
                                             ((size_t)y + (size_t)sd[1] * z)];
                            }
                    dst[(size_t)i + (size_t)dd[0] *
                        ((size_t)j + (size_t)dd[1] * k)] = v;
                }
    }
}

static void fill_block(uint64_t *w, int32_t wpb, int32_t bits, int v)
{
    int32_t i;
    for (i = 0; i < wpb; i++) {
        int32_t n = bits - 64 * i;
        w[i] = !v ? 0 : (n >= 64 ? ~(uint64_t)0 : (((uint64_t)1 << n) - 1));
    }
}

typedef struct cls_job {
    const ec_pyramid *pyr;
    const ec__tfmap *tf;
    ec__class *c;
} cls_job;

/* Cell transparency of the leaf blocks of slab bk (pool job: slabs write
 * disjoint words). */
static void cells_t_slab(void *arg, int32_t worker, int32_t bk)
{
    const cls_job *jb = (const cls_job *)arg;
    const ec_pyramid *pyr = jb->pyr;
    const ec__tfmap *tf = jb->tf;
    ec__class *c = jb->c;
    const ec_volume *vol = pyr->vol;
    const int32_t *nc = pyr->nc, B = pyr->leaf, *nb = pyr->nb[0];
    const int32_t bits = B * B * B, wpb = c->wpb;
    int32_t bi, bj, i, j, k;
    size_t b;
    for (bj = 0; bj < nb[1]; bj++)
        for (bi = 0; bi < nb[0]; bi++) {
            float mlo, mhi;
            uint64_t *w;
            b = (size_t)bi + (size_t)nb[0] * ((size_t)bj + (size_t)nb[1] * bk);
            ec__pyr_range(pyr, b, &mlo, &mhi);
            w = c->cell_t + b * (size_t)wpb;
            if (c->blk_t[b]) {
                fill_block(w, wpb, bits, 1);
            } else if (range_solid(tf, c, mlo, mhi)) {
                fill_block(w, wpb, bits, 0);
            } else {
                int32_t i0 = bi * B, j0 = bj * B, k0 = bk * B;
                int32_t ei = nc[0] - i0 < B ? nc[0] - i0 : B;
                int32_t ej = nc[1] - j0 < B ? nc[1] - j0 : B;
                int32_t ek = nc[2] - k0 < B ? nc[2] - k0 : B;
                int32_t E = B + 1;
                int32_t *id = c->scratch_id + (size_t)worker * E * E * E;
                fill_block(w, wpb, bits, 0);
                /* run ids of the block's voxels [0, e] per axis */
                for (k = 0; k <= ek; k++)
                    for (j = 0; j <= ej; j++)
                        for (i = 0; i <= ei; i++)
                            id[i + E * (j + E * k)] = value_run(
                                tf, c->zrun, c->margin,
                                ec__voxel(vol, i0 + i, j0 + j, k0 + k));
                for (k = 0; k < ek; k++)
                    for (j = 0; j < ej; j++)
                        for (i = 0; i < ei; i++) {
                            const int32_t *q = id + i + E * (j + E * k);
                            int32_t r0 = q[0];
                            size_t bit;
                            if (r0 == 0 || q[1] != r0 || q[E] != r0 ||
                                q[E + 1] != r0 || q[E * E] != r0 ||
                                q[E * E + 1] != r0 || q[E * E + E] != r0 ||
                                q[E * E + E + 1] != r0)
                                continue;
                            bit = (size_t)i + (size_t)B *
                                  ((size_t)j + (size_t)B * k);
                            w[bit >> 6] |= (uint64_t)1 << (bit & 63);
                        }
            }
        }
}

/* 1 if every real cell of the box [lo, hi] (per axis, clipped to the
 * cells) is transparent. */
static int box_clear(const ec_pyramid *pyr, const ec__class *c,
                     const int32_t lo_[3], const int32_t hi_[3])
{
    int32_t lo[3], hi[3], x, y, z;
    int a;
    for (a = 0; a < 3; a++) {
        lo[a] = lo_[a] < 0 ? 0 : lo_[a];
        hi[a] = hi_[a] > pyr->nc[a] - 1 ? pyr->nc[a] - 1 : hi_[a];
        if (lo[a] > hi[a]) return 1;
    }
    for (z = lo[2]; z <= hi[2]; z++)
        for (y = lo[1]; y <= hi[1]; y++)
            for (x = lo[0]; x <= hi[0]; x++)
                if (!ec__cellbit(c, c->cell_t, pyr->nb[0], pyr->leaf, x, y,
                                 z))
                    return 0;
    return 1;
}

/* The corridor flags of the padded leaf blocks of slab k (padded index
 * k + 1; pool job: slabs write disjoint flags). A block's flag is 1 when
 * the block is transparent (if real) and so is every real cell within
 * one cell of it on every axis: its cells and the shell of the neighbour
 * blocks' cells around them. blk_n holds the 3x3x3 erosion of the block
 * flags on entry, which implies that and is kept; otherwise each
 * neighbour block that is not transparent has the part of it in the
 * shell (a face layer, an edge row or a corner cell) tested cell by
 * cell. */
static void shell_slab(void *arg, int32_t worker, int32_t pk)
{
    const cls_job *jb = (const cls_job *)arg;
    const ec_pyramid *pyr = jb->pyr;
    ec__class *c = jb->c;
    const int32_t *nb = pyr->nb[0], B = pyr->leaf, k = pk - 1;
    int32_t i, j;
    (void)worker;
    for (j = -1; j <= nb[1]; j++)
        for (i = -1; i <= nb[0]; i++) {
            uint8_t *f = &c->blk_n[(size_t)(i + 1) + (size_t)c->pb[0] *
                                   ((size_t)(j + 1) + (size_t)c->pb[1] * pk)];
            const int32_t p[3] = {i, j, k};
            int32_t d[3], v = 1;
            if (*f) continue;
            if (i >= 0 && j >= 0 && k >= 0 && i < nb[0] && j < nb[1] &&
                k < nb[2] &&
                !c->blk_t[(size_t)i + (size_t)nb[0] *
                          ((size_t)j + (size_t)nb[1] * k)])
                continue;
            for (d[2] = -1; v && d[2] <= 1; d[2]++)
                for (d[1] = -1; v && d[1] <= 1; d[1]++)
                    for (d[0] = -1; v && d[0] <= 1; d[0]++) {
                        int32_t q[3], lo[3], hi[3];
                        int a, out = 0;
                        if (!d[0] && !d[1] && !d[2]) continue;
                        for (a = 0; a < 3; a++) {
                            q[a] = p[a] + d[a];
                            if (q[a] < 0 || q[a] >= nb[a]) out = 1;
                            /* the neighbour's cells within one cell of
                             * block p: its layer next to p, or all of
                             * them along an axis where d is 0 */
                            lo[a] = d[a] < 0 ? q[a] * B + B - 1 : q[a] * B;
                            hi[a] = d[a] > 0 ? q[a] * B : q[a] * B + B - 1;
                        }
                        /* blocks outside the grid have no cells */
                        if (out || c->blk_t[(size_t)q[0] + (size_t)nb[0] *
                                            ((size_t)q[1] + (size_t)nb[1] *
                                             (size_t)q[2])])
                            continue;
                        v = box_clear(pyr, c, lo, hi);
                    }
            *f = (uint8_t)v;
        }
}

void ec__classify(const ec_pyramid *pyr, const ec__tfmap *tf, ec__class *c,
                  ec__pool *pool)
{
    int32_t l, i, j, k;
    size_t b;
    const int32_t *nb = pyr->nb[0];
    /* prefix count of non-zero opacities */
    c->nzc[0] = 0;
    for (i = 0; i < tf->m; i++)
        c->nzc[i + 1] = c->nzc[i] + (tf->table[4 * (size_t)i + 3] != 0.0f);
    c->nzc[tf->m + 1] = c->nzc[tf->m];
    {
        int32_t id = 0;
        for (i = 0; i < tf->m; i++) {
            int zero = tf->table[4 * (size_t)i + 3] == 0.0f;
            if (zero && (i == 0 || c->zrun[i - 1] == 0)) id++;
            c->zrun[i] = zero ? id : 0;
        }
    }
    for (l = 0; l < pyr->n_levels; l++) {
        size_t n = (size_t)pyr->nb[l][0] * pyr->nb[l][1] * pyr->nb[l][2];
        for (b = 0; b < n; b++) {
            float lo, hi;
            ec__pyr_range(pyr, pyr->off[l] + b, &lo, &hi);
            c->blk_t[pyr->off[l] + b] = (uint8_t)range_clear(tf, c, lo, hi);
        }
    }
    /* padded leaf neighbourhood: blocks outside the grid are clear */
    for (k = -1; k <= nb[2]; k++)
        for (j = -1; j <= nb[1]; j++)
            for (i = -1; i <= nb[0]; i++) {
                int v = 1;
                if (i >= 0 && j >= 0 && k >= 0 && i < nb[0] && j < nb[1] &&
                    k < nb[2])
                    v = c->blk_t[(size_t)i + (size_t)nb[0] *
                                 ((size_t)j + (size_t)nb[1] * k)];
                c->blk_n[(size_t)(i + 1) + (size_t)c->pb[0] *
                         ((size_t)(j + 1) + (size_t)c->pb[1] * (k + 1))] =
                    (uint8_t)v;
            }
    erode3(c->blk_n, c->pb, c->scratch_line);
    if (c->cell_t) {
        cls_job jb;
        jb.pyr = pyr;
        jb.tf = tf;
        jb.c = c;
        ec__pool_run(pool, cells_t_slab, &jb, nb[2]);
        /* with cell bits, the corridor flags need a shell of one cell
         * around a block instead of its 26 neighbour blocks */
        ec__pool_run(pool, shell_slab, &jb, c->pb[2]);
    }
    c->shell = c->cell_t ? 1 : pyr->leaf;
    nh_build(c);
    if (c->blk_b) boundary_bits(pyr, c);
}

/* ------------------------------------------- classification objects */

ec_status ec__tfc_alloc(const ec_ctx *ctx, const ec_pyramid *pyr, int cells,
                        int32_t n_workers, ec_class **out)
{
    ec_class *c;
    *out = NULL;
    c = (ec_class *)ec__calloc(ctx, 1, sizeof *c);
    if (!c) return EC_ENOMEM;
    c->ctx = ctx;
    c->pyr = pyr;
    if (ec__class_alloc(ctx, pyr, cells, n_workers, &c->c) != EC_OK) {
        ec__free(ctx, c);
        return EC_ENOMEM;
    }
    *out = c;
    return EC_OK;
}

ec_status ec__tfc_tables_alloc(const ec_ctx *ctx, int32_t m, int own,
                               ec__tfc_tables *t)
{
    const size_t n = 4 * (size_t)m;
    ec_memset(t, 0, sizeof *t);
    if (own) t->raw = (float *)ec__calloc(ctx, n, sizeof(float));
    t->table = (float *)ec__calloc(ctx, n, sizeof(float));
    t->alpha2 = (float *)ec__calloc(ctx, 2 * (size_t)m, sizeof(float));
    t->nzc = (int32_t *)ec__calloc(ctx, (size_t)m + 2, sizeof(int32_t));
    t->zrun = (int32_t *)ec__calloc(ctx, (size_t)m, sizeof(int32_t));
    if ((own && !t->raw) || !t->table || !t->alpha2 || !t->nzc || !t->zrun) {
        ec__tfc_tables_free(ctx, t);
        return EC_ENOMEM;
    }
    t->bytes = ((own ? n : 0) + n + 2 * (size_t)m) * sizeof(float) +
               (2 * (size_t)m + 2) * sizeof(int32_t);
    return EC_OK;
}

void ec__tfc_tables_free(const ec_ctx *ctx, ec__tfc_tables *t)
{
    ec__free(ctx, t->raw);
    ec__free(ctx, t->table);
    ec__free(ctx, t->alpha2);
    ec__free(ctx, t->nzc);
    ec__free(ctx, t->zrun);
    ec_memset(t, 0, sizeof *t);
}

void ec__tfc_set_tables(ec_class *c, ec__tfc_tables *t, const ec_tf *tf)
{
    const ec_ctx *ctx = c->ctx;
    ec__free(ctx, c->raw);
    ec__free(ctx, c->table);
    ec__free(ctx, c->alpha2);
    ec__free(ctx, c->c.nzc);
    ec__free(ctx, c->c.zrun);
    c->tab_bytes = t->bytes;
    c->raw = t->raw;
    c->table = t->table;
    c->alpha2 = t->alpha2;
    c->c.nzc = t->nzc;
    c->c.zrun = t->zrun;
    if (c->raw) ec_memcpy(c->raw, tf->rgba, 4 * (size_t)tf->m * sizeof(float));
    c->m = tf->m;
    c->lo = tf->lo;
    c->hi = tf->hi;
    c->lref = tf->l_ref;
    c->dt = 0.0;
    c->valid = 0;
    ec_memset(t, 0, sizeof *t);
}

void ec__tfc_free(ec_class *c)
{
    const ec_ctx *ctx;
    if (!c) return;
    ctx = c->ctx;
    ec__free(ctx, c->raw);
    ec__free(ctx, c->table);
    ec__free(ctx, c->alpha2);
    ec__class_free(ctx, &c->c);   /* nzc and zrun with it */
    ec__free(ctx, c->dmap);
    ec__free(ctx, c);
}

void ec__tfc_map(const ec_class *c, ec__tfmap *map, double *scale_d)
{
    map->table = c->table;
    map->alpha2 = c->alpha2;
    map->m = c->m;
    map->lo = c->lo;
    map->scale = (float)((double)(c->m - 1) / ((double)c->hi - (double)c->lo));
    map->xmax = (float)(c->m - 1);
    *scale_d = (double)(c->m - 1) / ((double)c->hi - (double)c->lo);
}

int ec__tfc_prepare(ec_class *c, const float *raw, double dt, double lref,
                    ec__pool *pool)
{
    ec__tfmap map;
    double scale_d;
    int32_t i;
    int same = c->valid;
    if (c->dt == dt && c->valid) return 0;
    /* corrected in place: the zero runs of the last classification say
     * which entries were zero then */
    ec__tf_correct(raw, c->m, dt, lref, c->table);
    for (i = 0; i < c->m && same; i++)
        same = (c->table[4 * (size_t)i + 3] == 0.0f) == (c->c.zrun[i] != 0);
    c->dt = dt;
    ec__tf_alpha_pairs(c->table, c->m, c->alpha2);
    if (same) return 0;
    ec__tfc_map(c, &map, &scale_d);
    ec__classify(c->pyr, &map, &c->c, pool);
    c->valid = 1;
    return 1;
}
