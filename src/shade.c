/* SPDX-License-Identifier: MIT */
/*
 * The SPEC 4 shaded colour of one sample out of line (ec__shade_sample,
 * for the tests and the conformance checks): the shading parameters'
 * derived choices made, then the scalar kernels' own shading
 * (ec__shade_ty in shade.h) with the field gradient.
 */
#include "shade.h"
#include "volume.h"

void ec__shade_sample(const ec_volume *v, const ec__shade *sh, const float u[3],
                      const float d[3], float t, const float rgb[3],
                      float out[3])
{
    ec__shade s = *sh;
    ec__shade_derive(&s);
    ec__shade_ty(v, v->type, EC_GRADIENT_FIELD, &s, u, d, t, rgb, out);
}
