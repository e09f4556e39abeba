/* SPDX-License-Identifier: MIT */
/*
 * Transfer functions (tf.c): struct ec_tf, the opacity-corrected table
 * (SPEC 2) and the mapping every method uses (ec__tfmap and its inline
 * lookups).
 */
#ifndef EC_TF_H
#define EC_TF_H

#include "internal.h"

struct ec_tf {
    ec_ctx *ctx;
    int32_t m;
    float lo, hi, l_ref;
    float *rgba;                  /* m*4, uncorrected */
};

/* Opacity-corrected table (SPEC 2) for step dt and reference length l_ref:
 * 1 - (1-a)^(dt/l_ref) in double, stored as float; results below FLT_MIN
 * are stored as 0 so that classification and sampling agree whatever the
 * denormal mode. out holds m*4 floats. */
void ec__tf_correct(const float *rgba, int32_t m, double dt, double l_ref,
                    float *out);

/* The opacity pairs of a corrected table (ec__tfmap.alpha2): out[2i] =
 * table[4i+3], out[2i+1] = table[4i+7] for i < m-1; out holds 2m floats. */
void ec__tf_alpha_pairs(const float *table, int32_t m, float *out);

/* The mapping parameters used by every method: x = (v - lo) * scale,
 * scale = (float)((m-1) / (hi-lo)) computed in double. */
typedef struct ec__tfmap {
    const float *table;           /* corrected, m*4 */
    const float *alpha2;          /* [2m], [2m+1]: opacities of entries m
                                     and m+1 (m <= M-2), the pair one
                                     lookup reads */
    int32_t m;
    float lo, scale, xmax;        /* xmax = m-1 */
} ec__tfmap;

static inline float ec__tf_x(const ec__tfmap *t, float v)
{
    float x = (v - t->lo) * t->scale;
    if (!(x > 0.0f)) x = 0.0f;    /* also maps -0 to 0 */
    if (x > t->xmax) x = t->xmax;
    return x;
}

static inline int32_t ec__tf_index(const ec__tfmap *t, float x)
{
    int32_t mi = (int32_t)x;      /* x >= 0: truncation is floor */
    if (mi > t->m - 2) mi = t->m - 2;
    return mi;
}

/* Interpolated corrected RGBA at TF coordinate x = ec__tf_x(t, v) of a
 * scalar v (SPEC 2): the samplers give x, the shading reads it. */
static inline void ec__tf_eval_x(const ec__tfmap *t, float x, float out[4])
{
    int32_t mi = ec__tf_index(t, x);
    float w = x - (float)mi, w1 = 1.0f - w;
    const float *e0 = t->table + 4 * (size_t)mi, *e1 = e0 + 4;
    out[0] = w1 * e0[0] + w * e1[0];
    out[1] = w1 * e0[1] + w * e1[1];
    out[2] = w1 * e0[2] + w * e1[2];
    out[3] = w1 * e0[3] + w * e1[3];
}

/* The corrected opacity at TF coordinate x alone: channel 3 of
 * ec__tf_eval_x, by the same operations. */
static inline float ec__tf_alpha_x(const ec__tfmap *t, float x)
{
    int32_t mi = ec__tf_index(t, x);
    float w = x - (float)mi, w1 = 1.0f - w;
    const float *e0 = t->table + 4 * (size_t)mi;
    return w1 * e0[3] + w * e0[7];
}

/* Interpolated corrected RGBA of scalar v (SPEC 2). */
static inline void ec__tf_eval(const ec__tfmap *t, float v, float out[4])
{
    ec__tf_eval_x(t, ec__tf_x(t, v), out);
}

/* The corrected opacity of scalar v alone. */
static inline float ec__tf_alpha(const ec__tfmap *t, float v)
{
    return ec__tf_alpha_x(t, ec__tf_x(t, v));
}

#endif /* EC_TF_H */
