/* SPDX-License-Identifier: MIT */
/*
 * Transfer functions (SPEC 2): the RGBA table, its construction from text
 * nodes, and the opacity correction for a sampling step.
 */
#include "tf.h"
#include "ctx.h"
#include "ec_math.h"

static int finite_f(float x) { return x == x && x - x == 0.0f; }

ec_status ec_tf_create(ec_ctx *ctx, const float *rgba, int32_t m, float lo,
                       float hi, float l_ref, ec_tf **out)
{
    ec_tf *tf;
    int32_t i;
    size_t n;
    if (out) *out = NULL;
    if (!ctx) return EC_EINVAL;
    if (!rgba || !out) return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: NULL argument");
    if (m < 2 || m > EC_TF_ENTRIES_MAX)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: %d entries, need 2..2^24",
                           (int)m);
    if (!finite_f(lo) || !finite_f(hi) || !finite_f(l_ref))
        return EC_CTX_FAIL(ctx, EC_ENONFINITE, "tf: non-finite lo/hi/l_ref");
    if (!(lo < hi))
        return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: lo %g must be < hi %g",
                           (double)lo, (double)hi);
    if ((double)hi - (double)lo > 1e30)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: range too wide");
    /* Rendering runs with denormals read as zero (cpu.c): a denormal
     * bound would read as 0, and hi - lo could vanish. */
    if ((lo != 0.0f && ec_fabsf(lo) < FLT_MIN) ||
        (hi != 0.0f && ec_fabsf(hi) < FLT_MIN))
        return EC_CTX_FAIL(ctx, EC_EINVAL,
                           "tf: lo %g / hi %g: a denormal bound (use 0 or "
                           "|x| >= %g)", (double)lo, (double)hi,
                           (double)FLT_MIN);
    for (i = 0; i < 4 * m; i++) {
        float x = rgba[i];
        if (!finite_f(x))
            return EC_CTX_FAIL(ctx, EC_ENONFINITE,
                               "tf: non-finite value in entry %d", (int)(i / 4));
        if (x < 0.0f || (i % 4 == 3 && x > 1.0f))
            return EC_CTX_FAIL(ctx, EC_EINVAL,
                               "tf: entry %d: colour must be >= 0 and "
                               "opacity in [0, 1]", (int)(i / 4));
    }
    tf = (ec_tf *)ec__calloc(ctx, 1, sizeof *tf);
    if (!tf) return EC_CTX_FAIL(ctx, EC_ENOMEM, "tf: out of memory");
    n = 4 * (size_t)m;
    tf->rgba = (float *)ec__calloc(ctx, n, sizeof(float));
    if (!tf->rgba) {
        ec__free(ctx, tf);
        return EC_CTX_FAIL(ctx, EC_ENOMEM, "tf: out of memory");
    }
    ec_memcpy(tf->rgba, rgba, n * sizeof(float));
    tf->ctx = ctx;
    tf->m = m;
    tf->lo = lo;
    tf->hi = hi;
    tf->l_ref = l_ref > 0.0f ? l_ref : 0.0f;
    *out = tf;
    return EC_OK;
}

ec_status ec_tf_create_from_nodes(ec_ctx *ctx, const float *nodes, int32_t n,
                                  int32_t m, float l_ref, ec_tf **out)
{
    float *table;
    int32_t i, seg = 0;
    double lo, hi;
    ec_status st;
    if (out) *out = NULL;
    if (!ctx) return EC_EINVAL;
    if (!nodes || !out)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: NULL argument");
    if (n < 2)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: %d nodes, need at least 2",
                           (int)n);
    if (m <= 0) m = 4096;
    if (m < 2 || m > EC_TF_ENTRIES_MAX)
        return EC_CTX_FAIL(ctx, EC_EINVAL, "tf: %d entries, need 2..2^24",
                           (int)m);
    for (i = 0; i < 5 * n; i++)
        if (!finite_f(nodes[i]))
            return EC_CTX_FAIL(ctx, EC_ENONFINITE,
                               "tf: non-finite number in node %d", (int)(i / 5));
    for (i = 1; i < n; i++)
        if (!(nodes[5 * i] > nodes[5 * (i - 1)]))
            return EC_CTX_FAIL(ctx, EC_EINVAL,
                               "tf: node values not strictly ascending at "
                               "node %d (%g after %g)", (int)i,
                               (double)nodes[5 * i],
                               (double)nodes[5 * (i - 1)]);
    table = (float *)ec__calloc(ctx, (size_t)m, 4 * sizeof(float));
    if (!table) return EC_CTX_FAIL(ctx, EC_ENOMEM, "tf: out of memory");
    lo = nodes[0];
    hi = nodes[5 * (n - 1)];
    for (i = 0; i < m; i++) {
        double v = lo + (double)i * (hi - lo) / (double)(m - 1);
        int c;
        if (i == m - 1) v = hi;
        while (seg < n - 2 && v > (double)nodes[5 * (seg + 1)]) seg++;
        {
            double v0 = nodes[5 * seg], v1 = nodes[5 * (seg + 1)];
            double w = (v - v0) / (v1 - v0);
            if (w < 0.0) w = 0.0;
            if (w > 1.0) w = 1.0;
            for (c = 0; c < 4; c++) {
                double a = nodes[5 * seg + 1 + c],
                       b = nodes[5 * (seg + 1) + 1 + c];
                table[4 * i + c] = (float)(a + w * (b - a));
            }
        }
    }
    st = ec_tf_create(ctx, table, m, (float)lo, (float)hi, l_ref, out);
    ec__free(ctx, table);
    return st;
}

void ec_tf_destroy(ec_tf *tf)
{
    if (!tf) return;
    ec__free(tf->ctx, tf->rgba);
    ec__free(tf->ctx, tf);
}

void ec__tf_correct(const float *rgba, int32_t m, double dt, double l_ref,
                    float *out)
{
    double e = dt / l_ref;
    int32_t i;
    for (i = 0; i < m; i++) {
        double a = rgba[4 * i + 3];
        float c;
        ec_memcpy(out + 4 * i, rgba + 4 * i, 3 * sizeof(float));
        if (a <= 0.0) c = 0.0f;
        else if (a >= 1.0) c = 1.0f;
        else c = (float)(1.0 - ec__pow(1.0 - a, e));
        if (c < FLT_MIN) c = 0.0f;
        out[4 * i + 3] = c;
    }
}

void ec__tf_alpha_pairs(const float *table, int32_t m, float *out)
{
    int32_t i;
    for (i = 0; i + 1 < m; i++) {
        out[2 * i] = table[4 * i + 3];
        out[2 * i + 1] = table[4 * i + 7];
    }
    out[2 * (m - 1)] = table[4 * (m - 1) + 3];
    out[2 * (m - 1) + 1] = 0.0f;
}
