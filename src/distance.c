/* SPDX-License-Identifier: MIT */
/*
 * Chessboard distance map of the cell transparency (EC_DISTANCE, the
 * potential-field skipping of Wan et al. 1999).
 *
 * For every cell c the map holds
 *     D(c) = min over non-transparent cells q of max_a |c_a - q_a|,
 * saturated at EC__DIST_MAX (no non-transparent cell at all: every entry is
 * EC__DIST_MAX). Cells outside the grid are not obstacles: no sample lies
 * there. D(c) = 0 exactly for the non-transparent cells, and D(c) >= 1
 * means every cell of the cube of chessboard radius D(c) - 1 around c is
 * transparent (its nearest non-transparent cell is D(c) away), which is the
 * box the sampling loop jumps over. Transparency is the cell bit of
 * classify.c, so a skipped sample is empty by the same lemma as everywhere.
 *
 * The minimum of maxima separates over the axes:
 *     g1(x,y,z) = min_x' { |x - x'| : (x',y,z) not transparent }
 *     g2(x,y,z) = min_y' max(|y - y'|, g1(x,y',z))
 *     D(x,y,z)  = min_z' max(|z - z'|, g2(x,y,z'))
 * and saturation commutes with it (max(a, min(b, S)) = min(max(a, b),
 * max(a, S)), and y' = y bounds every line minimum by S), so each pass may
 * store its result saturated. Each pass solves, per grid line, the 1D
 * problem h(y) = min_y' max(|y - y'|, f(y')) in O(n) (envelope() below), as
 * the minimum of a forward and a backward one-sided envelope. The x and y
 * passes run per z slice, the z pass per y plane, over the renderer's pool.
 */
#include "distance.h"
#include "classify.h"
#include "ctx.h"
#include "pyramid.h"
#include "pool.h"

/* One-sided envelope of the n values f[0..n-1]:
 *     e(i) = min over j <= i of max(i - j, f(j)),
 * written to out[i] (dir = 1), or min-combined into out[n - 1 - i]
 * (dir = -1, f then holds the line reversed).
 *
 * A candidate j is dominated for every later i by a later candidate j2 with
 * f(j2) <= f(j) (nearer and not higher), so the stack (sp positions, sf
 * values, from b to tp) holds positions with strictly increasing f. Over
 * it, max(i - j, f(j)) is strictly decreasing (the distance term, while it
 * dominates) and then strictly increasing (the f term), so the minimum is
 * found by advancing b while the next candidate is no worse. A candidate
 * left behind stays no better: its value is its distance i - j, which grows
 * by 1 per step while its successor's grows by at most 1 (and a successor
 * popped later is replaced by one that dominates it). Each position is
 * pushed once and passed by b or popped at most once: O(n). */
static void envelope(const int32_t *f, int32_t n, int32_t *out, int dir,
                     int32_t *sp, int32_t *sf)
{
    int32_t b = 0, tp = -1, i;
    for (i = 0; i < n; i++) {
        int32_t v = f[i], e, e1;
        if (v == 0) {
            /* dominates every earlier candidate: a fast path for the runs
             * of non-transparent cells */
            b = tp = 0;
            sp[0] = i;
            sf[0] = 0;
            if (dir > 0) out[i] = 0;
            else out[n - 1 - i] = 0;
            continue;
        }
        while (tp >= b && sf[tp] >= v) tp--;
        ++tp;
        sp[tp] = i;
        sf[tp] = v;
        e = i - sp[b] > sf[b] ? i - sp[b] : sf[b];
        while (b < tp) {
            e1 = i - sp[b + 1] > sf[b + 1] ? i - sp[b + 1] : sf[b + 1];
            if (e1 > e) break;
            e = e1;
            b++;
        }
        if (dir > 0) out[i] = e;
        else if (e < out[n - 1 - i]) out[n - 1 - i] = e;
    }
}

/* h(i) = min over j of max(|i - j|, f(j)) for the n values in line, into
 * out; sc holds 3 n ints. */
static void envelope2(const int32_t *line, int32_t n, int32_t *out,
                      int32_t *sc)
{
    int32_t *rev = sc, *sp = sc + n, *sf = sc + 2 * n, i;
    envelope(line, n, out, 1, sp, sf);
    for (i = 0; i < n; i++) rev[i] = line[n - 1 - i];
    envelope(rev, n, out, -1, sp, sf);
}

ec_status ec__dist_alloc(const ec_ctx *ctx, const ec_pyramid *pyr,
                         int32_t n_workers, ec__dist *d)
{
    size_t cells, per, scr;
    int32_t mx = 1;
    int a;
    ec_memset(d, 0, sizeof *d);
    cells = 1;
    for (a = 0; a < 3; a++) {
        d->nc[a] = pyr->nc[a];
        if (!ec__mul_ok(cells, (size_t)pyr->nc[a], &cells)) return EC_ENOMEM;
        if (pyr->nc[a] > mx) mx = pyr->nc[a];
    }
    d->line = (size_t)mx;
    /* per worker: the line, the result, and the envelope's reversed line
     * and stack */
    if (!ec__mul_ok(5 * d->line, (size_t)n_workers, &per) ||
        !ec__mul_ok(per, sizeof(int32_t), &scr))
        return EC_ENOMEM;
    d->d = (uint8_t *)ec__calloc(ctx, cells, 1);
    d->scratch = (int32_t *)ec__calloc(ctx, per, sizeof(int32_t));
    if (!d->d || !d->scratch) {
        ec__dist_free(ctx, d);
        return EC_ENOMEM;
    }
    d->bytes = cells + scr;
    return EC_OK;
}

void ec__dist_free(const ec_ctx *ctx, ec__dist *d)
{
    ec__free(ctx, d->d);
    ec__free(ctx, d->scratch);
    d->d = NULL;
    d->scratch = NULL;
    d->bytes = 0;
}

typedef struct dist_job {
    const ec_pyramid *pyr;
    const ec__class *cl;
    ec__dist *d;
} dist_job;

/* x pass (from the cell bits) and y pass of slice z. */
static void dist_xy(void *arg, int32_t worker, int32_t z)
{
    const dist_job *jb = (const dist_job *)arg;
    const ec__class *cl = jb->cl;
    ec__dist *d = jb->d;
    const int32_t B = jb->pyr->leaf, *nb = jb->pyr->nb[0];
    const int32_t nx = d->nc[0], ny = d->nc[1];
    int32_t *line = d->scratch + (size_t)worker * 5 * d->line;
    int32_t *out = line + d->line, *sc = out + d->line;
    uint8_t *slice = d->d + (size_t)z * (size_t)nx * (size_t)ny;
    const int32_t bz = cl->cdiv[2][z + 1], lz = cl->cmod[2][z + 1];
    int32_t x, y;
    for (y = 0; y < ny; y++) {
        const int32_t by = cl->cdiv[1][y + 1], ly = cl->cmod[1][y + 1];
        const size_t base = (size_t)B * ((size_t)ly + (size_t)B * (size_t)lz);
        uint8_t *row = slice + (size_t)y * (size_t)nx;
        int32_t bx;
        for (bx = 0; bx < nb[0]; bx++) {
            size_t b = (size_t)bx + (size_t)nb[0] *
                       ((size_t)by + (size_t)nb[1] * (size_t)bz);
            int32_t x0 = bx * B, x1 = x0 + B < nx ? x0 + B : nx;
            if (cl->blk_t[b]) {
                for (x = x0; x < x1; x++) line[x] = EC__DIST_MAX;
            } else {
                const uint64_t *w = cl->cell_t + b * (size_t)cl->wpb;
                for (x = x0; x < x1; x++)
                    line[x] = ec__bit(w, base + (size_t)(x - x0))
                              ? EC__DIST_MAX : 0;
            }
        }
        {
            /* g1: distance to the nearest 0 of the row, two sweeps */
            int32_t e = EC__DIST_MAX;
            for (x = 0; x < nx; x++) {
                e = line[x] == 0 ? 0 : e < EC__DIST_MAX ? e + 1 : e;
                out[x] = e;
            }
            e = EC__DIST_MAX;
            for (x = nx - 1; x >= 0; x--) {
                e = line[x] == 0 ? 0 : e < EC__DIST_MAX ? e + 1 : e;
                row[x] = (uint8_t)(e < out[x] ? e : out[x]);
            }
        }
    }
    for (x = 0; x < nx; x++) {
        for (y = 0; y < ny; y++) line[y] = slice[x + (size_t)nx * (size_t)y];
        envelope2(line, ny, out, sc);
        for (y = 0; y < ny; y++) /* e(i) <= f(i) <= EC__DIST_MAX */
            slice[x + (size_t)nx * (size_t)y] = (uint8_t)out[y];
    }
}

/* z pass of plane y. */
static void dist_z(void *arg, int32_t worker, int32_t y)
{
    const dist_job *jb = (const dist_job *)arg;
    ec__dist *d = jb->d;
    const int32_t nx = d->nc[0], nz = d->nc[2];
    const size_t sz = (size_t)nx * (size_t)d->nc[1];
    int32_t *line = d->scratch + (size_t)worker * 5 * d->line;
    int32_t *out = line + d->line, *sc = out + d->line;
    uint8_t *p0 = d->d + (size_t)y * (size_t)nx;
    int32_t x, z;
    for (x = 0; x < nx; x++) {
        uint8_t *p = p0 + x;
        for (z = 0; z < nz; z++) line[z] = p[(size_t)z * sz];
        envelope2(line, nz, out, sc);
        for (z = 0; z < nz; z++)
            p[(size_t)z * sz] = (uint8_t)out[z];
    }
}

void ec__dist_build(const ec_pyramid *pyr, const ec__class *cl, ec__dist *d,
                    ec__pool *pool)
{
    dist_job jb;
    jb.pyr = pyr;
    jb.cl = cl;
    jb.d = d;
    ec__pool_run(pool, dist_xy, &jb, d->nc[2]);
    ec__pool_run(pool, dist_z, &jb, d->nc[1]);
}
