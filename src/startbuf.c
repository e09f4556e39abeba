/* SPDX-License-Identifier: MIT */
/*
 * The start buffer (docs/ALGORITHM.md section 4a): once a frame, the leaf
 * blocks that are not transparent and border a transparent one
 * (ec__class.blk_b) are rasterised into a per-pixel lower bound of the
 * ray parameter t at which the pixel's samples can first lie in a cell of
 * a block that is not transparent. Every sample before it is empty
 * (Lemma 1), so a ray may start there; +inf means that no sample of the
 * ray can be non-empty.
 *
 * Each block is a cube in voxel space widened by a margin that covers the
 * float sample positions (the sample arithmetic and the rounding of the
 * ray direction). Its projection bounds a rectangle of pixels, and for each
 * of them a slab test of the pixel's ray, with only relative rounding,
 * gives the entry. Blocks are visited front to back, in shells of growing
 * Chebyshev distance from the eye's block, and a shell is not visited once
 * every pixel already holds a bound nearer than the shell can reach; a
 * block is passed over when every 8x8 tile of pixels it covers does.
 *
 * The image is split into bands of rows (whole tiles), one pool item each.
 * A pixel's value is the minimum over the blocks that reach it, which the
 * culling only ever leaves out where it cannot be lower, so the buffer
 * does not depend on the bands or the thread count.
 */
#include "frame.h"
#include "classify.h"
#include "pyramid.h"
#include "volume.h"
#include "camera.h"
#include "pool.h"

/* Relative slack of the float slab arithmetic: each computed crossing is
 * within 2^-23 of the exact crossing of a plane rounded outward (a stored
 * reciprocal and a product, each rounded to nearest). */
#define SB_REL (1.0f / 1048576.0f)          /* 2^-20 */
/* What a pixel stores: the entry times |v| times this, below the exact
 * entry by more than the slab's, |v|'s and the products' rounding, and by
 * the 2^-23 that ec__first_k_at_or_after's float sample positions need. */
#define SB_SHRINK (1.0f - 1.0f / 131072.0f) /* 1 - 2^-17 */
#define SB_TILE 8

typedef struct sb_job {
    ec__frame *fr;
    int32_t rows;          /* rows a band, a multiple of SB_TILE */
} sb_job;

/* The slab inputs of the band's pixels, one plane each: g[a] = s_a / v_a
 * (v_a moved 1e-30 away from 0) and |v|, v the unnormalised direction of
 * ec__camera_v; the bounds start at +inf. */
static void band_rays(const ec__frame *fr, int32_t y0, int32_t y1)
{
    const ec__camera *c = &fr->cam;
    const size_t np = (size_t)fr->w * (size_t)fr->h;
    const float s0 = fr->vol->s[0], s1 = fr->vol->s[1], s2 = fr->vol->s[2];
    const float f0 = c->f[0], f1 = c->f[1], f2 = c->f[2];
    const float r0 = c->r[0], r1 = c->r[1], r2 = c->r[2];
    const float u0 = c->u[0], u1 = c->u[1], u2 = c->u[2];
    const float w = (float)c->w, t = c->t, ta = c->a;
    int32_t x, y;
    for (y = y0; y < y1; y++) {
        const size_t o = (size_t)y * (size_t)fr->w;
        float *restrict g0 = fr->sbdir + o, *restrict g1 = g0 + np;
        float *restrict g2 = g1 + np, *restrict lv = g2 + np;
        float *restrict sb = fr->sb + o;
        /* ec__camera_v's operations, in its order */
        const float py = (1.0f - 2.0f * ((float)y + 0.5f) / (float)c->h) * t;
        for (x = 0; x < fr->w; x++) {
            float px = (2.0f * ((float)x + 0.5f) / w - 1.0f) * t * ta;
            float v0 = f0 + px * r0 + py * u0;
            float v1 = f1 + px * r1 + py * u1;
            float v2 = f2 + px * r2 + py * u2;
            /* 1e-30 away from 0 (no change to a component of 1e-23 or
             * more; below that one moves the line by less than 1e-20
             * cells over any ray), so that no division is by 0 and the
             * loop, without a branch, takes several pixels at once */
            g0[x] = s0 / (v0 + (v0 < 0.0f ? -1e-30f : 1e-30f));
            g1[x] = s1 / (v1 + (v1 < 0.0f ? -1e-30f : 1e-30f));
            g2[x] = s2 / (v2 + (v2 < 0.0f ? -1e-30f : 1e-30f));
            lv[x] = ec_sqrtf(v0 * v0 + v1 * v1 + v2 * v2);
            sb[x] = INFINITY;
        }
    }
}

/* One box [lo, hi] (voxel space relative to the eye, widened and rounded
 * outward) against the pixels x0..x1 of row y. Branch-free, so that the
 * compiler can take several pixels at once (the same operations). */
static void slab_row(const ec__frame *fr, int32_t y, int32_t x0, int32_t x1,
                     const float lo[3], const float hi[3])
{
    const size_t np = (size_t)fr->w * (size_t)fr->h;
    const size_t o = (size_t)y * (size_t)fr->w + (size_t)x0;
    const float *restrict g0 = fr->sbdir + o, *restrict g1 = g0 + np;
    const float *restrict g2 = g1 + np, *restrict lv = g2 + np;
    float *restrict sb = fr->sb + o;
    const float lo0 = lo[0], lo1 = lo[1], lo2 = lo[2];
    const float hi0 = hi[0], hi1 = hi[1], hi2 = hi[2];
    const int32_t n = x1 - x0 + 1;
    int32_t i;
    for (i = 0; i < n; i++) {
        float l0 = lo0 * g0[i], h0 = hi0 * g0[i];
        float l1 = lo1 * g1[i], h1 = hi1 * g1[i];
        float l2 = lo2 * g2[i], h2 = hi2 * g2[i];
        float n0 = l0 < h0 ? l0 : h0, f0 = l0 < h0 ? h0 : l0;
        float n1 = l1 < h1 ? l1 : h1, f1 = l1 < h1 ? h1 : l1;
        float n2 = l2 < h2 ? l2 : h2, f2 = l2 < h2 ? h2 : l2;
        float tin = n0 > n1 ? n0 : n1, tout = f0 < f1 ? f0 : f1, t, ain, aout;
        int hit;
        tin = tin > n2 ? tin : n2;
        tout = tout < f2 ? tout : f2;
        /* the exact box can be met only if, within the rounding, the
         * entry is before the exit and the exit is ahead of the eye */
        ain = tin < 0.0f ? -tin : tin;
        aout = tout < 0.0f ? -tout : tout;
        tout = tout + aout * SB_REL;
        t = (tin > 0.0f ? tin : 0.0f) * lv[i] * SB_SHRINK;
        hit = (tin - ain * SB_REL <= tout) & (tout >= 0.0f) & (t < sb[i]);
        sb[i] = hit ? t : sb[i];
    }
}

/* Float a little below (dir < 0) or above (dir > 0) the double x: x moved
 * by more than half a float ulp before rounding to nearest. */
static float round_out(double x, int dir)
{
    double ax = x < 0.0 ? -x : x;
    double d = ax * (1.0 / 8388608.0) + 1e-30;   /* 2^-23 |x| */
    return (float)(dir < 0 ? x - d : x + d);
}

/* The band's bounds from block q (a boundary block): projection, culling
 * against the tiles' largest bounds, then the slab tests. dist is a lower
 * bound of every value the block can write. Returns 1 if it wrote (and
 * marks the tiles it wrote in dirty). */
static int raster_block(const ec__frame *fr, const int32_t q[3],
                        int32_t y0, int32_t y1, const float *tmax,
                        const float *rmax, uint8_t *dirty, double dist)
{
    const ec__camera *c = &fr->cam;
    const double B = (double)fr->leaf;
    const int32_t tw = (fr->w + SB_TILE - 1) / SB_TILE;
    double X = 0.0, Y = 0.0, Z = 0.0, zlo, zhi;
    double px0, px1, py0, py1, fx0, fx1, fy0, fy1;
    float lo[3], hi[3];
    int32_t x0, x1, ya, yb, ty, wrote = 0;
    int a;
    double l[3];
    for (a = 0; a < 3; a++) {
        double m;
        l[a] = (double)q[a] * B - fr->sb_margin[a] - (double)fr->ue[a];
        m = l[a] * (double)fr->vol->s[a];
        X += m * (double)c->r[a];
        Y += m * (double)c->u[a];
        Z += m * (double)c->f[a];
    }
    /* (X, Y, Z): the lower corner along r, u' and f; sb_edge[a] the
     * edge along axis a. First the bounding sphere against the four
     * planes of the widened view (sb_plane): a block wholly beyond one
     * has no point ahead of the eye that projects into the image. */
    {
        double xc = X + fr->sb_half[0], yc = Y + fr->sb_half[1];
        double zc = Z + fr->sb_half[2];
        if (xc - fr->sb_plane[0] * zc > fr->sb_plane[2] ||
            -xc - fr->sb_plane[0] * zc > fr->sb_plane[2] ||
            yc - fr->sb_plane[1] * zc > fr->sb_plane[3] ||
            -yc - fr->sb_plane[1] * zc > fr->sb_plane[3])
            return 0;
    }
    for (a = 0; a < 3; a++) {
        lo[a] = round_out(l[a], -1);
        hi[a] = round_out(l[a] + B + 2.0 * fr->sb_margin[a], 1);
    }
    zlo = zhi = Z;
    for (a = 0; a < 3; a++) {
        if (fr->sb_edge[a][2] < 0.0) zlo += fr->sb_edge[a][2];
        else zhi += fr->sb_edge[a][2];
    }
    if (zhi <= fr->sb_zeps) return 0;       /* behind the eye's plane */
    if (zlo > fr->sb_zeps) {
        /* ahead of it: the hull of the 8 corners' projections */
        int cn;
        px0 = py0 = INFINITY;
        px1 = py1 = -INFINITY;
        for (cn = 0; cn < 8; cn++) {
            const double *o = fr->sb_corner[cn];
            double iz = 1.0 / (Z + o[2]);
            double px = (X + o[0]) * iz, py = (Y + o[1]) * iz;
            px0 = px < px0 ? px : px0;
            px1 = px > px1 ? px : px1;
            py0 = py < py0 ? py : py0;
            py1 = py > py1 ? py : py1;
        }
    } else {
        /* it reaches the eye's plane: its points ahead (0 < Z <= zhi)
         * are bounded on a side only where X (Y) keeps its sign */
        double xlo = X, xhi = X, ylo = Y, yhi = Y;
        for (a = 0; a < 3; a++) {
            if (fr->sb_edge[a][0] < 0.0) xlo += fr->sb_edge[a][0];
            else xhi += fr->sb_edge[a][0];
            if (fr->sb_edge[a][1] < 0.0) ylo += fr->sb_edge[a][1];
            else yhi += fr->sb_edge[a][1];
        }
        px0 = xlo > 0.0 ? xlo / zhi : -INFINITY;
        px1 = xhi < 0.0 ? xhi / zhi : INFINITY;
        py0 = ylo > 0.0 ? ylo / zhi : -INFINITY;
        py1 = yhi < 0.0 ? yhi / zhi : INFINITY;
    }
    /* pixel centres whose image-plane point is in the rectangle, widened
     * by sb_px pixels for the rounding of the pixel-plane coordinates,
     * of the directions and of this projection */
    fx0 = px0 * fr->sb_xs + 0.5 * fr->w - 0.5 - fr->sb_px;
    fx1 = px1 * fr->sb_xs + 0.5 * fr->w - 0.5 + fr->sb_px;
    fy0 = 0.5 * fr->h - py1 * fr->sb_ys - 0.5 - fr->sb_px;
    fy1 = 0.5 * fr->h - py0 * fr->sb_ys - 0.5 + fr->sb_px;
    if (!(fx1 >= 0.0) || !(fx0 <= (double)(fr->w - 1)) ||
        !(fy1 >= (double)y0) || !(fy0 <= (double)(y1 - 1)))
        return 0;
    x0 = fx0 > 0.0 ? (int32_t)ec_ceil(fx0) : 0;
    x1 = fx1 < (double)(fr->w - 1) ? (int32_t)ec_floor(fx1) : fr->w - 1;
    ya = fy0 > (double)y0 ? (int32_t)ec_ceil(fy0) : y0;
    yb = fy1 < (double)(y1 - 1) ? (int32_t)ec_floor(fy1) : y1 - 1;
    if (x0 > x1 || ya > yb) return 0;
    /* per row of tiles, the span of tiles not yet all nearer than dist:
     * outside it the block cannot lower a bound */
    for (ty = ya / SB_TILE; ty <= yb / SB_TILE; ty++) {
        const float *tm = tmax + (size_t)ty * (size_t)tw;
        int32_t ta = x0 / SB_TILE, tb = x1 / SB_TILE, xa, xb, y, ye;
        if (!((double)rmax[ty] > dist)) continue;
        while (ta <= tb && !((double)tm[ta] > dist)) ta++;
        while (tb >= ta && !((double)tm[tb] > dist)) tb--;
        if (ta > tb) continue;
        xa = ta * SB_TILE > x0 ? ta * SB_TILE : x0;
        xb = tb * SB_TILE + SB_TILE - 1 < x1 ? tb * SB_TILE + SB_TILE - 1 : x1;
        y = ty * SB_TILE > ya ? ty * SB_TILE : ya;
        ye = ty * SB_TILE + SB_TILE - 1 < yb ? ty * SB_TILE + SB_TILE - 1 : yb;
        for (; y <= ye; y++) slab_row(fr, y, xa, xb, lo, hi);
        ec_memset(dirty + (size_t)ty * (size_t)tw + (size_t)ta, 1,
                  (size_t)(tb - ta + 1));
        wrote = 1;
    }
    return wrote;
}

/* The largest bound of each tile of the band's rows; returns the largest
 * of all. */
static double band_tiles(const ec__frame *fr, int32_t y0, int32_t y1,
                         float *tmax, uint8_t *dirty)
{
    const int32_t tw = (fr->w + SB_TILE - 1) / SB_TILE;
    double all = 0.0;
    int32_t ty, tx;
    for (ty = y0 / SB_TILE; ty * SB_TILE < y1; ty++) {
        float *tm = tmax + (size_t)ty * (size_t)tw;
        uint8_t *dt = dirty + (size_t)ty * (size_t)tw;
        const int32_t ye = (ty + 1) * SB_TILE < y1 ? (ty + 1) * SB_TILE : y1;
        for (tx = 0; tx < tw; tx++) {
            if (dt[tx]) {
                const int32_t xe = (tx + 1) * SB_TILE < fr->w
                                   ? (tx + 1) * SB_TILE : fr->w;
                float m = 0.0f;
                int32_t x, y;
                for (y = ty * SB_TILE; y < ye; y++) {
                    const float *sb = fr->sb + (size_t)y * (size_t)fr->w;
                    for (x = tx * SB_TILE; x < xe; x++)
                        m = sb[x] > m ? sb[x] : m;
                }
                tm[tx] = m;
                dt[tx] = 0;
            }
        }
        {
            float m = 0.0f;
            for (tx = 0; tx < tw; tx++) m = tm[tx] > m ? tm[tx] : m;
            fr->sbrow[ty] = m;
            if ((double)m > all) all = (double)m;
        }
    }
    return all;
}

static void sb_band(void *arg, int32_t worker, int32_t item)
{
    const sb_job *job = (const sb_job *)arg;
    const ec__frame *fr = job->fr;
    const ec__class *cl = fr->cls;
    const int32_t *nb = fr->pyr->nb[0];
    const int32_t y0 = item * job->rows;
    const int32_t y1 = y0 + job->rows < fr->h ? y0 + job->rows : fr->h;
    int32_t e[3], s, s0 = 0, s1 = 0;
    double mg = 0.0, all;
    int a;
    (void)worker;
    band_rays(fr, y0, y1);
    {
        /* every tile starts at +inf, nothing to recompute */
        const int32_t tw = (fr->w + SB_TILE - 1) / SB_TILE;
        size_t t0 = (size_t)(y0 / SB_TILE) * (size_t)tw;
        size_t t1 = (size_t)((y1 + SB_TILE - 1) / SB_TILE) * (size_t)tw, t;
        for (t = t0; t < t1; t++) {
            fr->sbtile[t] = INFINITY;
            fr->sbdirty[t] = 0;
        }
        for (t = (size_t)(y0 / SB_TILE); t * SB_TILE < (size_t)y1; t++)
            fr->sbrow[t] = INFINITY;
        all = INFINITY;
    }
    for (a = 0; a < 3; a++) {
        int32_t d0, d1;
        e[a] = (int32_t)ec_floor((double)fr->ue[a] / (double)fr->leaf);
        d0 = e[a] < 0 ? -e[a] : (e[a] > nb[a] - 1 ? e[a] - (nb[a] - 1) : 0);
        d1 = e[a] > nb[a] - 1 - e[a] ? e[a] : nb[a] - 1 - e[a];
        if (d1 < 0) d1 = -d1;
        if (d0 > s0) s0 = d0;
        if (d1 > s1) s1 = d1;
        if (fr->sb_margin[a] > mg) mg = fr->sb_margin[a];
    }
    for (s = s0; s <= s1; s++) {
        /* a block of shell s is (s - 1) blocks beyond the eye's on an
         * axis: nothing it writes is below dist */
        double dist = ((double)(s - 1) * fr->leaf - mg) * (double)fr->s_min *
                      (double)SB_SHRINK * (double)SB_SHRINK;
        int32_t k, j, i, q[3], wrote = 0;
        if (dist < 0.0) dist = 0.0;
        if (s > 1 && all <= dist) break;
        for (k = e[2] - s; k <= e[2] + s; k++) {
            int kk = k == e[2] - s || k == e[2] + s;
            if (k < 0 || k >= nb[2]) continue;
            for (j = e[1] - s; j <= e[1] + s; j++) {
                /* a row of the shell: all of it on its faces, else its
                 * two ends */
                int full = kk || j == e[1] - s || j == e[1] + s || s == 0;
                const size_t row = (size_t)nb[0] *
                                   ((size_t)j + (size_t)nb[1] * (size_t)k);
                int32_t ia = e[0] - s > 0 ? e[0] - s : 0;
                int32_t ib = e[0] + s < nb[0] - 1 ? e[0] + s : nb[0] - 1;
                size_t b0, b1, wd;
                if (j < 0 || j >= nb[1] || ia > ib) continue;
                if (!full) {
                    for (i = e[0] - s; i <= e[0] + s; i += 2 * s) {
                        size_t b = row + (size_t)i;
                        if (i < 0 || i >= nb[0] ||
                            !(cl->blk_b[b >> 6] >> (b & 63) & 1u))
                            continue;
                        q[0] = i;
                        q[1] = j;
                        q[2] = k;
                        wrote |= raster_block(fr, q, y0, y1, fr->sbtile,
                                              fr->sbrow, fr->sbdirty, dist);
                    }
                    continue;
                }
                /* the row's bits a word at a time */
                b0 = row + (size_t)ia;
                b1 = row + (size_t)ib;
                for (wd = b0 >> 6; wd <= b1 >> 6; wd++) {
                    uint64_t bits = cl->blk_b[wd];
                    if (wd == b0 >> 6) bits &= ~(uint64_t)0 << (b0 & 63);
                    if (wd == b1 >> 6 && (b1 & 63) != 63)
                        bits &= ((uint64_t)1 << ((b1 & 63) + 1)) - 1u;
                    while (bits) {
                        size_t b = wd * 64 + (size_t)ec__lowest_bit64(bits);
                        bits &= bits - 1u;
                        q[0] = (int32_t)(b - row);
                        q[1] = j;
                        q[2] = k;
                        wrote |= raster_block(fr, q, y0, y1, fr->sbtile,
                                              fr->sbrow, fr->sbdirty, dist);
                    }
                }
            }
        }
        if (wrote) all = band_tiles(fr, y0, y1, fr->sbtile, fr->sbdirty);
    }
}

int ec__startbuf_margins(ec__frame *fr)
{
    const ec_volume *v = fr->vol;
    const ec__camera *c = &fr->cam;
    int32_t i0[3], i1[3], i, j, k;
    const int32_t *nb = fr->pyr->nb[0];
    int a;
    fr->sb_valid = 0;
    if (!fr->sb || !fr->cls->blk_b) return 0;
    /* a field of view whose tan(fov/2) is (nearly) 0 in float gives rays
     * that the projection below cannot tell apart: no buffer */
    if (!(c->t > 1e-20f)) return 0;
    /* spacings up to 1e6 mm keep s_a / 1e-30 finite (slab_row's products
     * are then never 0 times infinity) */
    if (!(v->s[0] <= 1e6f && v->s[1] <= 1e6f && v->s[2] <= 1e6f)) return 0;
    for (a = 0; a < 3; a++) {
        /* the float sample positions (ALGORITHM.md section 0: within
         * 4 m 2^-24 of the exact line, plus flush-to-zero) and the ray
         * direction's rounding (relative 2^-21 a component, over rays of
         * up to t_far mm), doubled */
        double m = ec_fabs((double)fr->ue[a]) + (double)(v->n[a] - 1);
        double e = 4.0 * m * ec_ldexp(1.0, -24) + 1e-30 +
                   fr->t_far / (double)v->s[a] * ec_ldexp(1.0, -20);
        fr->sb_margin[a] = 2.0 * e;
        if (fr->sb_margin[a] > 1.0 / 16.0) return 0;
    }
    /* an eye within the widened box of a block that is not transparent:
     * its rays may meet one at once (start 0 everywhere: no buffer) */
    for (a = 0; a < 3; a++) {
        double lo = ((double)fr->ue[a] - fr->sb_margin[a]) / fr->leaf;
        double hi = ((double)fr->ue[a] + fr->sb_margin[a]) / fr->leaf;
        i0[a] = lo < 0.0 ? 0 : (lo > (double)nb[a] ? nb[a] : (int32_t)lo);
        i1[a] = hi < 0.0 ? -1 : (hi > (double)(nb[a] - 1) ? nb[a] - 1
                                                          : (int32_t)hi);
    }
    for (k = i0[2]; k <= i1[2]; k++)
        for (j = i0[1]; j <= i1[1]; j++)
            for (i = i0[0]; i <= i1[0]; i++)
                if (!fr->cls->blk_t[(size_t)i + (size_t)nb[0] *
                                    ((size_t)j + (size_t)nb[1] * (size_t)k)])
                    return 0;
    /* a widened block's edge along axis a, seen along r, u' and f */
    for (a = 0; a < 3; a++) {
        double e = (fr->leaf + 2.0 * fr->sb_margin[a]) * (double)v->s[a];
        fr->sb_edge[a][0] = e * (double)c->r[a];
        fr->sb_edge[a][1] = e * (double)c->u[a];
        fr->sb_edge[a][2] = e * (double)c->f[a];
    }
    /* the 8 corners of a widened block from its lower corner */
    {
        int cn;
        for (cn = 0; cn < 8; cn++)
            for (i = 0; i < 3; i++) {
                double o = 0.0;
                for (a = 0; a < 3; a++)
                    if (cn >> a & 1) o += fr->sb_edge[a][i];
                fr->sb_corner[cn][i] = o;
            }
    }
    /* a point in front of the eye's plane by less than this may project
     * anywhere; pixels of a rectangle are widened by sb_px */
    fr->sb_zeps = 1e-6 * (double)fr->leaf * (double)fr->s_min;
    fr->sb_xs = (double)fr->w / (2.0 * (double)c->t * (double)c->a);
    fr->sb_ys = (double)fr->h / (2.0 * (double)c->t);
    {
        double t = (double)c->t, ta = t * (double)c->a;
        double pitch = 2.0 * (ta / fr->w < t / fr->h ? ta / fr->w : t / fr->h);
        double err = 1e-6 * (1.0 + ta * ta + t * t);
        fr->sb_px = 2.0 + err / pitch;
    }
    /* the centre of a widened block from its lower corner, along r, u'
     * and f; the view's planes X = +-TA Z, Y = +-T Z with the rectangles'
     * widening, and the radius of the blocks' bounding sphere times the
     * planes' normal lengths (a sphere beyond a plane by more than that
     * is wholly beyond it) */
    {
        double rad = 0.0, ta, tt;
        for (a = 0; a < 3; a++) {
            double e = (fr->leaf + 2.0 * fr->sb_margin[a]) * (double)v->s[a];
            rad += e * e;
        }
        rad = 0.5 * ec_sqrt(rad) * (1.0 + 1e-6) + 1e-9;
        for (a = 0; a < 3; a++)
            fr->sb_half[a] = 0.5 * (fr->sb_edge[0][a] + fr->sb_edge[1][a] +
                                    fr->sb_edge[2][a]);
        ta = (double)c->t * (double)c->a * (1.0 + 2.0 * (fr->sb_px + 1.0) / fr->w);
        tt = (double)c->t * (1.0 + 2.0 * (fr->sb_px + 1.0) / fr->h);
        fr->sb_plane[0] = ta;
        fr->sb_plane[1] = tt;
        fr->sb_plane[2] = rad * ec_sqrt(1.0 + ta * ta) * (1.0 + 1e-6);
        fr->sb_plane[3] = rad * ec_sqrt(1.0 + tt * tt) * (1.0 + 1e-6);
    }
    fr->sb_valid = 1;
    return 1;
}

void ec__startbuf_build(ec__frame *fr, ec__pool *pool, int32_t n_bands)
{
    sb_job job;
    int32_t tiles = (fr->h + SB_TILE - 1) / SB_TILE;
    if (n_bands < 1) n_bands = 1;
    if (n_bands > tiles) n_bands = tiles;
    job.fr = fr;
    job.rows = (tiles + n_bands - 1) / n_bands * SB_TILE;
    ec__pool_run(pool, sb_band, &job, (fr->h + job.rows - 1) / job.rows);
}

size_t ec__startbuf_tiles(int32_t w, int32_t h)
{
    /* the tiles, then one float a row of tiles */
    return (size_t)((w + SB_TILE - 1) / SB_TILE + 1) *
           (size_t)((h + SB_TILE - 1) / SB_TILE);
}
