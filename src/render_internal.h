/* SPDX-License-Identifier: MIT */
/*
 * Renderer internals (render.c, frame_setup.c, levels.c): the module
 * headers of the context, the volume, the pyramid, the TF, the camera,
 * the shading, the CPU state, the classification, the distance map, the
 * worker pool and the frame (per-frame constants, rays, sampling kernels
 * and the marching loop's interface), in one include; the renderer object
 * (private to these three files: the public header declares it opaque)
 * and the functions they share.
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

struct ec_render {
    ec_ctx *ctx;
    const ec_pyramid *pyr;
    const ec_volume *vol;
    int32_t w, h;
    uint32_t outputs, methods;
    int32_t n_threads;
    float *rgba, *z, *s, *a;   /* the outputs written: own or the caller's */
    float *own[4];         /* the renderer's own rgba, z, s, a buffers */
    size_t rs[4];          /* row strides of rgba, z, s, a in floats */
    float *scratch;        /* the per-pixel buffers of the methods in the
                              mask, in one block that the methods share
                              (a frame runs one method), sized for the
                              largest: progressive's start buffer sb and
                              its slab inputs sbdir (5 floats a pixel),
                              with db on sb (its corridor lengths are
                              used only in frames where sb is not);
                              progressive_paper's db and dv (2); ideal's
                              kfirst (1). Each pointer below is into it */
    float *dv, *db;
    float *sb, *sbdir, *sbtile; /* progressive: the start buffer, its
                              per-pixel slab inputs and its tile bounds
                              (sbtile its own block) */
    uint8_t *sbdirty;
    int32_t *kfirst;
    int32_t cells;         /* 1: the mask needs cell bits (progressive,
                              distance) */
    ec_class *tfc;         /* its own TF tables and classification (from
                              ec_render_set_tf), or NULL */
    const ec_class *shared; /* a shared one (ec_render_set_class), or NULL;
                              at most one of tfc and shared is set */
    ec__dist dist;         /* distance map, allocated for EC_DISTANCE */
    int dist_valid;        /* the map matches the current classification */
    double classify_ms;    /* classification time of the current frame */
    ec__pool *pool;
    ec__wstats *ws;
    float *rowdirs;        /* per worker: 7 planes of a row's rays
                              (ec__row_dirs) */
    ec__frame fr;
    int32_t busy;          /* in use: a call is running on it (atomic) */
    size_t bytes;          /* held, without its own classification */
    char msg[EC_MSG_SIZE];
};

#define R_FAIL(r, st, ...) ec__fail((r)->ctx, (r)->msg, (st), __VA_ARGS__)

/* A one-time cost, reported as > 0 even below the clock's resolution so
 * that the stats say which frame paid it. */
static inline double ec__positive_ms(double ms)
{
    return ms > 1e-6 ? ms : 1e-6;
}

/* frame_setup.c */
/* The settings as ec_render_run reads them (NULL: defaults). */
ec_status ec__copy_settings(ec_render *r, const ec_settings *settings,
                            ec_settings *st);
/* Checks the settings against the renderer and the camera *cam (already
 * set up). Writes nothing but the error message: r->fr is not touched. */
ec_status ec__validate_settings(ec_render *r, const ec_settings *st,
                                const ec__camera *cam);
/* Sets up r->fr for a frame: the camera, then the settings are checked
 * and the frame's values derived in a fixed order. */
ec_status ec__setup_frame(ec_render *r, const ec_camera *cam,
                          const ec_settings *st);
/* The corridor cap of neighbours o pixels apart (docs/ALGORITHM.md,
 * Lemma 2). */
double ec__corridor_cap(const ec__frame *fr, double o);

/* The classification a frame uses: the shared one or the renderer's own
 * (NULL before any TF). */
static inline const ec_class *ec__render_class(const ec_render *r)
{
    return r->shared ? r->shared : r->tfc;
}

/* levels.c */
/* ec_render_run with the renderer taken: the frame set up, then its
 * levels rendered. */
ec_status ec__run_locked(ec_render *r, const ec_camera *cam,
                         const ec_settings *settings, ec_level_fn fn,
                         void *user, ec_frame_stats *stats);

#endif /* EC_RENDER_INTERNAL_H */
