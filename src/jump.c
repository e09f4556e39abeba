/* SPDX-License-Identifier: MIT */
/*
 * The verified jump of the sampling loop (ec__march, march.c) over a box
 * of cells proven transparent: the largest transparent pyramid block that
 * holds a sample (the block methods), or the cube of transparent cells
 * around it that the distance map gives (distance); those two boxes are
 * found inline in ec__march (jump.h). Along a ray the cell coordinates are
 * monotone in the sample index, so "inside a box of cells" holds on an
 * interval of k: a float estimate of the box exit is checked by evaluating
 * the cell of the last skipped sample, and corrected by bisection if it is
 * outside the box.
 */
#include "frame.h"
#include "jump.h"
#include "volume.h"

/* ------------------------------------------------------------- jumps */

static inline int in_box(const ec__frame *fr, const ec__ray *r, int32_t k,
                         const int32_t b0[3], const int32_t b1[3])
{
    float t = ec__sample_t(fr, k);
    int a;
    for (a = 0; a < 3; a++) {
        int32_t c = ec__cell(ec__coord(r, a, t), fr->n[a]);
        if (c < b0[a] || c > b1[a]) return 0;
    }
    return 1;
}

/* Sample k (in the domain) lies in the box of cells [b0, b1]; returns the
 * first sample after it that may lie outside the box: every sample in
 * between has been checked to lie inside (by monotonicity, checking the
 * last one suffices). */
int32_t ec__jump_box(const ec__frame *fr, const ec__ray *r, int32_t k,
                     const int32_t b0[3], const int32_t b1[3])
{
    double te = 1e300;
    int32_t kc, lo, hi;
    int a;
    for (a = 0; a < 3; a++) {
        double tt;
        if (r->ud[a] > 0.0f)
            tt = ((double)b1[a] + 1.0 - r->ue[a]) * r->inv_ud[a];
        else if (r->ud[a] < 0.0f)
            tt = ((double)b0[a] - r->ue[a]) * r->inv_ud[a];
        else continue;
        if (tt < te) te = tt;
    }
    if (!(te < (double)r->k_out)) kc = r->k_out;
    else if (te < (double)k) kc = k + 1;
    else kc = (int32_t)te + 1;
    if (kc <= k) kc = k + 1;
    if (kc - 1 <= k || in_box(fr, r, kc - 1, b0, b1)) return kc;
    lo = k;          /* inside */
    hi = kc - 1;     /* outside */
    while (hi - lo > 1) {
        int32_t mid = lo + (hi - lo) / 2;
        if (in_box(fr, r, mid, b0, b1)) lo = mid;
        else hi = mid;
    }
    return lo + 1;
}
