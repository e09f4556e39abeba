/* SPDX-License-Identifier: MIT */
/*
 * Renderer internals (render.c): the module headers of the context, the
 * volume, the pyramid, the TF, the camera, the shading, the CPU state,
 * the classification, the distance map, the worker pool and the frame
 * (per-frame constants, rays, sampling kernels and the marching loop's
 * interface), in one include.
 */
#ifndef EC_RENDER_INTERNAL_H
#define EC_RENDER_INTERNAL_H

#include "ctx.h"
#include "volume.h"
#include "pyramid.h"
#include "tf.h"
#include "camera.h"
#include "shade.h"
#include "cpu.h"
#include "classify.h"
#include "distance.h"
#include "pool.h"
#include "frame.h"

#endif /* EC_RENDER_INTERNAL_H */
