/* SPDX-License-Identifier: MIT */
/*
 * Renderer internals: the module headers of the classification, the
 * distance map, the worker pool and the frame (per-frame constants, rays,
 * sampling kernels and the marching loop's interface), in one include.
 */
#ifndef EC_RENDER_INTERNAL_H
#define EC_RENDER_INTERNAL_H

#include "internal.h"
#include "classify.h"
#include "distance.h"
#include "pool.h"
#include "frame.h"

#endif /* EC_RENDER_INTERNAL_H */
