/* SPDX-License-Identifier: MIT */
/*
 * The camera (camera.c): the basis of SPEC 3 and the unit ray direction
 * of a pixel.
 */
#ifndef EC_CAMERA_H
#define EC_CAMERA_H

#include "internal.h"

typedef struct ec__camera {
    float e[3], f[3], r[3], u[3];  /* eye, forward, right, true up */
    float t, a;                    /* tan(fov/2), W/H */
    int32_t w, h;
} ec__camera;

/* Validates and sets up the camera basis (SPEC 3). msg gets the reason. */
ec_status ec__camera_setup(ec__camera *c, const ec_camera *cam, int32_t w,
                           int32_t h, const char **why);
/* The unnormalised direction f + px r + py u' of pixel (x, y), as
 * ec__camera_dir computes it before normalizing. */
void ec__camera_v(const ec__camera *c, int32_t x, int32_t y, float v[3]);
/* Unit ray direction of pixel (x, y). */
void ec__camera_dir(const ec__camera *c, int32_t x, int32_t y, float d[3]);

#endif /* EC_CAMERA_H */
