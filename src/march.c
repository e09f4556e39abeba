/* SPDX-License-Identifier: MIT */
/*
 * The sampling loop: the one place where samples are placed, interpolated,
 * classified, shaded and composited, for every method. Methods differ only
 * in where a ray starts and which samples it is allowed to jump over; a
 * jump is taken only over samples proven empty, so every method composites
 * the same non-empty samples in the same order with the same arithmetic.
 *
 * Sample k sits at t_k = (float)k * dt and voxel coordinate
 * u = ue + t_k * ud (ue = (eye - origin) / spacing, ud = d / spacing, both
 * rounded to float once per ray). Along a ray every coordinate is a
 * monotone function of k, so "inside the domain", "inside a box of cells"
 * and "t_k >= L" each hold on an interval of k. Jumps use that: a float
 * estimate of the box exit is checked by evaluating the cell of the last
 * skipped sample, and corrected by bisection if it is outside the box.
 *
 * Nearest interpolation has its own scalar kernels; double precision uses
 * the scalar float kernels to decide emptiness and composites in double.
 * Without an RGBA output only opacity is composited (EC__M_ALPHA); without
 * any opacity output (EC__M_FIRST) a ray stops at its first non-empty
 * sample.
 *
 * Here: the loop (ec__march), the compositing of a batch and the shading
 * queue. The rays are set up in ray.c, the jumps are in jump.c, the
 * kernels in simd/ (the scalar ones in simd/scalar.c), the shading in
 * shade.h and the double branch in march_double.c.
 */
#include "frame.h"
#include "jump.h"
#include "volume.h"
#include "pyramid.h"
#include "classify.h"

/* -------------------------------------------------------------- march */

/* Shades the queued samples and adds their weighted colours to their
 * pixels in queue order, which is each ray's sample order. */
void ec__shadeq_flush(const ec__frame *fr, ec__shadeq *q)
{
    float rgb[3 * EC__BATCH];
    int32_t j, n = q->n;
    if (n == 0) return;
    for (j = n; j < EC__BATCH; j++) {
        q->k[j] = q->k[n - 1];
        q->x[j] = q->x[n - 1];
        q->slot[j] = q->slot[n - 1];
    }
    fr->kern->shade(fr, q, rgb);
    /* a ray's lanes are consecutive (a run of one slot): they are added
     * in registers and its pixel is written once a run, the same
     * additions in the same order without a store and a load of the
     * pixel between two of them on the chain of its sum */
    for (j = 0; j < n;) {
        const int32_t s = q->slot[j];
        float *p = q->dst[s];
        float c0 = p[0], c1 = p[1], c2 = p[2];
        do {
            const float w = q->w[j];
            c0 += w * rgb[j];
            c1 += w * rgb[EC__BATCH + j];
            c2 += w * rgb[2 * EC__BATCH + j];
            j++;
        } while (j < n && q->slot[j] == s);
        p[0] = c0;
        p[1] = c1;
        p[2] = c2;
    }
    q->n = 0;
    q->n_slots = 0;
}

/* Gives ray r (pixel dst) the queue's next slot, unless the last slot is
 * already its own; returns that slot. */
static inline int32_t queue_ray(ec__shadeq *q, const ec__ray *r, float *dst)
{
    int32_t s;
    /* a ray is known by its pixel (the ray struct's address is reused) */
    if (q->n_slots > 0 && q->last == (const void *)dst) return q->n_slots - 1;
    s = q->n_slots++;
    q->ue[0][s] = r->ue[0];
    q->ue[1][s] = r->ue[1];
    q->ue[2][s] = r->ue[2];
    q->ud[0][s] = r->ud[0];
    q->ud[1][s] = r->ud[1];
    q->ud[2][s] = r->ud[2];
    q->d[0][s] = r->d[0];
    q->d[1][s] = r->d[1];
    q->d[2][s] = r->d[2];
    q->dst[s] = dst;
    q->last = dst;
    return s;
}

/* Composites the non-empty samples of a batch at k (bit i of mask:
 * sample k + i, opacity alpha[i], TF coordinate tx[i]) onto opacity
 * *acc_a, in
 * order, up to the one that reaches a_stop, and queues them for shading
 * when colour is set (the same operations as ec__composite). Returns the
 * lane of the sample the ray stops at, or -1 if it goes on. */
static inline int32_t composite_batch(const ec__frame *fr, ec__shadeq *q,
                                      const ec__ray *r, float *dst,
                                      int32_t k, uint32_t mask,
                                      const float *tx, const float *alpha,
                                      float *acc_a, int colour)
{
    const float a_stop = fr->a_stop;
    float a = *acc_a;
    int32_t n = q->n, s = colour ? queue_ray(q, r, dst) : 0, stop = -1;
    for (; mask; mask &= mask - 1u) {
        int32_t l = ec__lowest_bit(mask);
        float w = (1.0f - a) * alpha[l];
        a += w;
        if (colour) {
            q->k[n] = k + l;
            q->x[n] = tx[l];
            q->w[n] = w;
            q->slot[n] = s;
            if (++n == EC__BATCH) {
                q->n = n;
                ec__shadeq_flush(fr, q);
                n = 0;
                /* the ray takes a slot again if it queues more */
                if (a < a_stop && (mask & (mask - 1u)))
                    s = queue_ray(q, r, dst);
            }
        }
        if (a >= a_stop) {
            stop = l;
            break;
        }
    }
    q->n = n;
    *acc_a = a;
    return stop;
}

/* The march: at each batch head the classification decides whether to
 * jump; otherwise the next EC__BATCH samples are evaluated together (an
 * empty sample past the head is evaluated instead of skipped, which
 * changes no pixel), and the non-empty ones are shaded and composited in
 * order. The batch structure is the same for every ISA, so the sample
 * counts are too. */
void ec__march(const ec__frame *fr, const ec__ray *r, int32_t k_start,
               unsigned flags, float *dst, ec__shadeq *q, ec__ray_out *o)
{
    const ec_pyramid *p = fr->pyr;
    const ec__kern *kern = fr->kern;
    const int32_t *nb = p->nb[0];
    const uint8_t *bt = fr->cls ? fr->cls->blk_t : NULL;
    const unsigned skip = flags & EC__M_BLOCKS;
    int32_t k = k_start > r->k_in ? k_start : r->k_in;
    /* k_out is the ray's exit once exact; before, a bound below it
     * (ec__ray_setup), made exact where a batch or the end reaches it */
    int32_t k_out = r->k_out;
    int exact = r->k_exact;
    float acc_a = 0.0f;    /* opacity; the colour accumulates in dst */
    double accd[4] = {0.0, 0.0, 0.0, 0.0};
    uint32_t samples = 0;
    int colour, was_empty = 1;

    flags |= fr->mflags;
    if (!dst) flags |= EC__M_ALPHA;
    colour = !(flags & EC__M_ALPHA);
    if (dst) dst[0] = dst[1] = dst[2] = 0.0f;
    o->z = INFINITY;
    o->s = INFINITY;
    o->k_first = -1;
    o->k_dblock = -1;
    o->k_stop = -1;
    for (;;) {
        float tx[EC__BATCH_MAX], alpha[EC__BATCH_MAX];
        int32_t n, len, stop;
        uint32_t mask;
        if (!exact && k >= k_out - EC__BATCH_MAX) {
            k_out = ec__exit_exact(fr, r);
            exact = 1;
        }
        if (k >= k_out) break;
        /* a batch after one with non-empty samples lies at or just past
         * a surface: evaluating it is exact and cheaper than looking up
         * a jump that is rarely there */
        if ((flags & EC__M_DIST) && was_empty) {
            /* distance map: jump from any transparent cell */
            float t = ec__sample_t(fr, k);
            int32_t c[3], D;
            c[0] = ec__cell(ec__coord(r, 0, t), fr->n[0]);
            c[1] = ec__cell(ec__coord(r, 1, t), fr->n[1]);
            c[2] = ec__cell(ec__coord(r, 2, t), fr->n[2]);
            D = fr->dist[(size_t)c[0] + (size_t)fr->nc[0] *
                         ((size_t)c[1] + (size_t)fr->nc[1] * (size_t)c[2])];
            if (D) {
                k = ec__jump_dist(fr, r, k, c, D);
                continue;
            }
        }
        if (skip && was_empty) {
            const ec__class *cl = fr->cls;
            float t = ec__sample_t(fr, k);
            int32_t bc[3];
            size_t b;
            bc[0] = cl->cdiv[0][ec__cell(ec__coord(r, 0, t), fr->n[0]) + 1];
            bc[1] = cl->cdiv[1][ec__cell(ec__coord(r, 1, t), fr->n[1]) + 1];
            bc[2] = cl->cdiv[2][ec__cell(ec__coord(r, 2, t), fr->n[2]) + 1];
            b = (size_t)bc[0] + (size_t)nb[0] *
                ((size_t)bc[1] + (size_t)nb[1] * (size_t)bc[2]);
            if (bt[b]) {
                /* with the cell test below, a leaf block alone is
                 * passed faster by testing its samples' cells than by a
                 * verified jump */
                int32_t kj = ec__jump_blocks(fr, r, k, bc,
                                         (flags & EC__M_TCELLS) ? 1 : 0);
                if (kj != k) {
                    k = kj;
                    continue;
                }
            }
            if ((flags & EC__M_DBLOCK) && o->k_dblock < 0 && !bt[b])
                o->k_dblock = k;
        }
        if ((flags & EC__M_TCELLS) && was_empty) {
            /* samples in transparent cells are empty (Lemma 1): they are
             * passed over, up to the end of the ray in one call, and the
             * batch starts at the first one in a cell that is not. A
             * block jump, where the ray takes them, comes first: it can
             * pass a run of cells the test would read one by one. */
            k += kern->opaque_cells(fr, r, k, k_out - k);
            if (k == k_out) continue;
        }
        if (o->s == INFINITY) o->s = ec__sample_t(fr, k);
        len = was_empty ? EC__BATCH_MAX : EC__BATCH;
        n = k_out - k < len ? k_out - k : len;
        mask = kern->sample(fr, r, k, n, tx, alpha);
        was_empty = mask == 0;
        if (mask == 0) {
            samples += (uint32_t)n;
            k += n;
            continue;
        }
        if (o->k_first < 0) {
            o->k_first = k + ec__lowest_bit(mask);
            o->z = ec__sample_t(fr, o->k_first);
            if (flags & EC__M_FIRST) {
                samples += (uint32_t)(o->k_first - k) + 1u;
                o->k_stop = o->k_first + 1;
                break;
            }
        }
        if (fr->precision == EC_PRECISION_DOUBLE) {
            int32_t lane[EC__BATCH_MAX], m, j;
            for (m = 0; mask; mask &= mask - 1u)
                lane[m++] = ec__lowest_bit(mask);
            j = ec__composite_double(fr, r, k, m, lane, flags, accd);
            stop = j < m ? lane[j] : -1;
        } else {
            /* opacity alone decides where the ray stops; the samples up
             * to there are queued for shading, and the queue is shaded in
             * full batches, its colours added in sample order */
            stop = colour ? composite_batch(fr, q, r, dst, k, mask, tx,
                                            alpha, &acc_a, 1)
                          : composite_batch(fr, q, r, dst, k, mask, tx,
                                            alpha, &acc_a, 0);
        }
        if (stop >= 0) {
            samples += (uint32_t)stop + 1u;
            o->k_stop = k + stop + 1;
            break;
        }
        samples += (uint32_t)n;
        k += n;
    }
    if (o->k_stop < 0) o->k_stop = k_out;   /* the exit: exact here */
    if (fr->precision == EC_PRECISION_DOUBLE) {
        if (colour) {
            dst[0] = (float)accd[0];
            dst[1] = (float)accd[1];
            dst[2] = (float)accd[2];
        }
        acc_a = (float)accd[3];
    }
    o->alpha = acc_a;
    o->samples = samples;
}
