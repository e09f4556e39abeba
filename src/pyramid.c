/* SPDX-License-Identifier: MIT */
/*
 * Min/max block pyramid (TF independent).
 *
 * Cells are the cubes between 8 voxels: cell (i,j,k), 0 <= i < nx-1, holds
 * every sample whose interpolation reads voxels i..i+1, j..j+1, k..k+1.
 * A leaf block of edge B covers cells [bB, min(bB+B, n-1)) on each axis, so
 * its min/max runs over voxels [bB, min(bB+B, n-1)]: the block's voxels plus
 * one beyond its upper faces. Level l+1 merges 2x2x2 blocks of level l, up
 * to one root block. Built once per volume; the TF classification in
 * classify.c reads it.
 *
 * The pairs are stored in the volume's own type (u8, u16, i16; floats
 * for f32): a min or max is one of the voxels, so the narrow type holds
 * it exactly and ec__pyr_range gives back the float a float pyramid
 * would hold.
 */
#include "pyramid.h"
#include "volume.h"
#include "ctx.h"

/* Min/max of the voxels [i0,i1]x[j0,j1]x[k0,k1] (inclusive). */
static void voxel_range(const ec_volume *v, int32_t i0, int32_t i1, int32_t j0,
                        int32_t j1, int32_t k0, int32_t k1, float *mn,
                        float *mx)
{
    float lo = FLT_MAX, hi = -FLT_MAX;
    int32_t i, j, k;
    for (k = k0; k <= k1; k++)
        for (j = j0; j <= j1; j++) {
            const unsigned char *p = v->data + (size_t)j * v->row +
                                     (size_t)k * v->slice;
            switch (v->type) {
            case EC_U8:
                for (i = i0; i <= i1; i++) {
                    float x = (float)p[i];
                    lo = x < lo ? x : lo; hi = x > hi ? x : hi;
                }
                break;
            case EC_U16:
                for (i = i0; i <= i1; i++) {
                    uint16_t q; float x;
                    ec_memcpy(&q, p + 2 * (size_t)i, 2); x = (float)q;
                    lo = x < lo ? x : lo; hi = x > hi ? x : hi;
                }
                break;
            case EC_I16:
                for (i = i0; i <= i1; i++) {
                    int16_t q; float x;
                    ec_memcpy(&q, p + 2 * (size_t)i, 2); x = (float)q;
                    lo = x < lo ? x : lo; hi = x > hi ? x : hi;
                }
                break;
            default:
                for (i = i0; i <= i1; i++) {
                    float x;
                    ec_memcpy(&x, p + 4 * (size_t)i, 4);
                    lo = x < lo ? x : lo; hi = x > hi ? x : hi;
                }
                break;
            }
        }
    *mn = lo;
    *mx = hi;
}

/* Stores block b's range, floats of voxels of the pyramid's type (every
 * block has at least one voxel: dims are >= 2), so the narrow types take
 * them exactly. */
static void put_range(ec_pyramid *p, size_t b, float lo, float hi)
{
    switch (p->mm_type) {
    case EC_U8:
        ((uint8_t *)p->mm)[2 * b] = (uint8_t)lo;
        ((uint8_t *)p->mm)[2 * b + 1] = (uint8_t)hi;
        break;
    case EC_U16:
        ((uint16_t *)p->mm)[2 * b] = (uint16_t)lo;
        ((uint16_t *)p->mm)[2 * b + 1] = (uint16_t)hi;
        break;
    case EC_I16:
        ((int16_t *)p->mm)[2 * b] = (int16_t)lo;
        ((int16_t *)p->mm)[2 * b + 1] = (int16_t)hi;
        break;
    default:
        ((float *)p->mm)[2 * b] = lo;
        ((float *)p->mm)[2 * b + 1] = hi;
        break;
    }
}

ec_status ec_pyramid_build(ec_ctx *ctx, const ec_volume *vol, int32_t leaf,
                           ec_pyramid **out)
{
    ec_pyramid *p;
    int32_t a, l;
    size_t total = 0;
    if (out) *out = NULL;
    if (!ctx) return EC_EINVAL;
    if (!vol || !out)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "pyramid: NULL argument");
    if (leaf == 0) leaf = EC_LEAF_DEFAULT;
    if (leaf < EC_LEAF_MIN || leaf > EC_LEAF_MAX)
        return EC_CTX_FAIL(ctx, EC_EINVAL,
                           "pyramid: leaf size %d outside [%d, %d]", (int)leaf,
                           EC_LEAF_MIN, EC_LEAF_MAX);
    p = (ec_pyramid *)ec__calloc(ctx, 1, sizeof *p);
    if (!p) return EC_CTX_FAIL(ctx, EC_ENOMEM, "pyramid: out of memory");
    p->ctx = ctx;
    p->vol = vol;
    p->leaf = leaf;
    for (a = 0; a < 3; a++) {
        p->nc[a] = vol->n[a] - 1;
        p->nb[0][a] = (p->nc[a] + leaf - 1) / leaf;
    }
    for (l = 0;; l++) {
        size_t nbl = (size_t)p->nb[l][0] * (size_t)p->nb[l][1] *
                     (size_t)p->nb[l][2];
        p->off[l] = total;
        total += nbl;
        if (nbl == 1) break;
        if (l + 1 >= EC_PYR_MAX_LEVELS) {
            /* unreachable for int32 axes (see EC_PYR_MAX_LEVELS) */
            ec__free(ctx, p);
            return EC_CTX_FAIL(ctx, EC_EOVERFLOW,
                               "pyramid: more than %d levels",
                               EC_PYR_MAX_LEVELS);
        }
        for (a = 0; a < 3; a++) p->nb[l + 1][a] = (p->nb[l][a] + 1) / 2;
    }
    p->n_levels = l + 1;
    p->n_blocks = total;
    p->mm_type = vol->type;
    p->mm = ec__calloc(ctx, total, ec__pyr_pair_bytes(vol->type));
    if (!p->mm) {
        ec__free(ctx, p);
        return EC_CTX_FAIL(ctx, EC_ENOMEM,
                           "pyramid: out of memory for %zu blocks", total);
    }
    {   /* leaves */
        float lo, hi;
        int32_t bi, bj, bk;
        size_t b = 0;
        for (bk = 0; bk < p->nb[0][2]; bk++)
            for (bj = 0; bj < p->nb[0][1]; bj++)
                for (bi = 0; bi < p->nb[0][0]; bi++) {
                    int32_t i0 = bi * leaf, j0 = bj * leaf, k0 = bk * leaf;
                    int32_t i1 = i0 + leaf, j1 = j0 + leaf, k1 = k0 + leaf;
                    if (i1 > p->nc[0]) i1 = p->nc[0];
                    if (j1 > p->nc[1]) j1 = p->nc[1];
                    if (k1 > p->nc[2]) k1 = p->nc[2];
                    voxel_range(vol, i0, i1, j0, j1, k0, k1, &lo, &hi);
                    put_range(p, b++, lo, hi);
                }
    }
    for (l = 1; l < p->n_levels; l++) {
        const int32_t *cn = p->nb[l - 1], *nn = p->nb[l];
        const size_t c = p->off[l - 1];
        size_t m = p->off[l];
        int32_t bi, bj, bk, di, dj, dk;
        for (bk = 0; bk < nn[2]; bk++)
            for (bj = 0; bj < nn[1]; bj++)
                for (bi = 0; bi < nn[0]; bi++) {
                    float lo = FLT_MAX, hi = -FLT_MAX;
                    for (dk = 0; dk < 2; dk++)
                        for (dj = 0; dj < 2; dj++)
                            for (di = 0; di < 2; di++) {
                                int32_t ci = 2 * bi + di, cj = 2 * bj + dj,
                                        ck = 2 * bk + dk;
                                float q0, q1;
                                if (ci >= cn[0] || cj >= cn[1] || ck >= cn[2])
                                    continue;
                                ec__pyr_range(p, c + (size_t)ci + (size_t)cn[0] *
                                              ((size_t)cj + (size_t)cn[1] * ck),
                                              &q0, &q1);
                                lo = q0 < lo ? q0 : lo;
                                hi = q1 > hi ? q1 : hi;
                            }
                    put_range(p, m++, lo, hi);
                }
    }
    ec__count_add(&((ec_volume *)(void *)p->vol)->users, 1);
    *out = p;
    return EC_OK;
}

ec_status ec_pyramid_destroy(ec_pyramid *p)
{
    int32_t n;
    if (!p) return EC_OK;
    n = ec__count_get(&p->users);
    if (n != 0)
        return EC_CTX_FAIL(p->ctx, EC_EBADSTATE,
                           "pyramid_destroy: %d renderer%s still use%s it",
                           (int)n, n == 1 ? "" : "s", n == 1 ? "s" : "");
    ec__count_add(&((ec_volume *)(void *)p->vol)->users, -1);
    ec__free(p->ctx, p->mm);
    ec__free(p->ctx, p);
    return EC_OK;
}
