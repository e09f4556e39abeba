/* SPDX-License-Identifier: MIT */
/*
 * Shading and compositing: the SPEC 4 shading parameters and the shaded
 * colour of a sample (inline here for the scalar kernels, simd/scalar.c;
 * out of line in shade.c), and the SPEC 5 compositing step.
 */
#ifndef EC_SHADE_H
#define EC_SHADE_H

#include "internal.h"
#include "gradient.h"

typedef struct ec__shade {
    int32_t on;
    float ka, kd, ks, shininess, k1, k2;
    int32_t ipow;          /* shininess as an integer 0..256 for powers by
                              squaring, -1 if it is not one */
    int32_t att;           /* 1: distance attenuation (k1 or k2 not 0) */
} ec__shade;

/* Sets the choices derived from the parameters: ipow, the shininess as an
 * exponent for powers by squaring (an integer 0..256) or -1 for powf, and
 * att. One choice for every ISA and precision, so that they give the same
 * bits; made once a frame. */
static inline void ec__shade_derive(ec__shade *sh)
{
    const float e = sh->shininess;
    /* the range test first: casting a float beyond int32 is undefined */
    sh->ipow = e >= 0.0f && e <= 256.0f && e == (float)(int32_t)e
               ? (int32_t)e : -1;
    sh->att = sh->k1 != 0.0f || sh->k2 != 0.0f;
}

/* c^e for e >= 0: by squaring when e is the small integer n >= 0
 * (ec__shade.ipow: exact same operations for every method and thread),
 * else powf. */
static inline float ec__spec_pow(float c, int32_t n, float e)
{
    if (n >= 0) {
        float r = 1.0f, b = c;
        while (n) {
            if (n & 1) r *= b;
            n >>= 1;
            if (n) b *= b;
        }
        return r;
    }
    return ec_powf(c, e);
}

/* SPEC 4 lighting from a gradient g (world units). */
EC_INLINE void ec__light_f(const ec__shade *sh, const float g[3],
                           const float d[3], float t, const float rgb[3],
                           float out[3])
{
    float gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2], c, f;
    int a;
    if (gg > 0.0f) {
        float gl = ec_sqrtf(gg), spec;
        c = ec_fabsf(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / gl;
        f = sh->ka + sh->kd * c;
        spec = sh->ks * ec__spec_pow(c, sh->ipow, sh->shininess);
        for (a = 0; a < 3; a++) out[a] = rgb[a] * f + spec;
    } else {
        f = sh->ka + sh->kd;
        for (a = 0; a < 3; a++) out[a] = rgb[a] * f;
    }
    if (sh->att) {
        float att = 1.0f / (1.0f + sh->k1 * t + sh->k2 * t * t);
        for (a = 0; a < 3; a++) out[a] *= att;
    }
}

/* SPEC 4 shaded colour with the gradient of mode (ec__grad_ty); the TF
 * colour rgb itself when shading is off. */
EC_INLINE void ec__shade_ty(const ec_volume *v, int32_t type, int32_t mode,
                            const ec__shade *sh, const float u[3],
                            const float d[3], float t, const float rgb[3],
                            float out[3])
{
    float g[3];
    if (!sh->on) {
        out[0] = rgb[0];
        out[1] = rgb[1];
        out[2] = rgb[2];
        return;
    }
    ec__grad_ty(v, type, mode, u, g);
    ec__light_f(sh, g, d, t, rgb, out);
}

/* SPEC 4: shaded colour of a sample with TF colour rgb at voxel coordinate
 * u (in the domain), ray direction d (world), distance t. sh's ipow and
 * att are not read: they are derived from its parameters. */
void ec__shade_sample(const ec_volume *v, const ec__shade *sh, const float u[3],
                      const float d[3], float t, const float rgb[3],
                      float out[3]);

/* SPEC 5: one front-to-back compositing step (premultiplied). */
static inline void ec__composite(float acc[4], float alpha, const float rgb[3])
{
    float w = (1.0f - acc[3]) * alpha;
    acc[0] += w * rgb[0];
    acc[1] += w * rgb[1];
    acc[2] += w * rgb[2];
    acc[3] += w;
}

#endif /* EC_SHADE_H */
