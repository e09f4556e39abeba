/* SPDX-License-Identifier: MIT */
/*
 * Shading and compositing: the SPEC 4 shading parameters and the shaded
 * colour of a sample (march.c), and the SPEC 5 compositing step.
 */
#ifndef EC_SHADE_H
#define EC_SHADE_H

#include "internal.h"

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
