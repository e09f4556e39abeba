/* SPDX-License-Identifier: MIT */
/*
 * The frame: the per-frame constants every worker reads, rays and their
 * results, the sampling kernels (their table in simd/kern.h), and the
 * interfaces of ray.c (ray setup and exits), march.c (the marching loop,
 * with its double branch in march_double.c), corridor.c (the corridor
 * lengths) and startbuf.c (the start buffer).
 */
#ifndef EC_FRAME_H
#define EC_FRAME_H

#include "tf.h"
#include "camera.h"
#include "shade.h"
#include "classify.h"
#include "simd/kern.h"

struct ec__frame;
struct ec__ray;

/* Samples are evaluated in batches of consecutive sample indices. */
#define EC__BATCH 8
/* A batch that follows an all-empty one is twice as long: two independent
 * vectors in flight in empty space. */
#define EC__BATCH_MAX 16

/* Non-empty samples waiting to be shaded, from one or more rays of one
 * worker, in the order they were composited. Lane j is sample k[j] of the
 * ray in slot s = slot[j]: voxel-space eye ue[.][s], direction ud[.][s],
 * unit world direction d[.][s] (a ray takes the next slot when its first
 * sample of this batch is queued; a ray's lanes are consecutive). Its
 * colour, times w[j], is added to dst[s][0..2] (the ray's pixel). Lanes
 * n .. EC__BATCH-1 repeat lane n-1 when the queue is shaded, so kernels
 * read whole vectors. */
typedef struct ec__shadeq {
    int32_t n, n_slots;
    const void *last;      /* the pixel (dst) of slot n_slots - 1 */
    int32_t k[EC__BATCH], slot[EC__BATCH];
    float x[EC__BATCH], w[EC__BATCH];   /* TF coordinate, weight */
    float ue[3][EC__BATCH], ud[3][EC__BATCH], d[3][EC__BATCH];
    float *dst[EC__BATCH];  /* per slot */
} ec__shadeq;

/* Index of the lowest set bit of x != 0 (the march's lanes, the cell
 * test's first cell that is not transparent). */
static inline int32_t ec__lowest_bit(uint32_t x)
{
#if defined(__GNUC__)
    return (int32_t)__builtin_ctz(x);
#else
    int32_t i = 0;
    while (!(x & 1u)) x >>= 1, i++;
    return i;
#endif
}

static inline int32_t ec__lowest_bit64(uint64_t x)
{
#if defined(__GNUC__)
    return (int32_t)__builtin_ctzll(x);
#else
    int32_t i = 0;
    while (!(x & 1u)) x >>= 1, i++;
    return i;
#endif
}

/* Everything a worker needs for one frame; read-only while workers run. */
typedef struct ec__frame {
    const ec_volume *vol;
    const ec_pyramid *pyr;
    const ec__class *cls;
    ec__camera cam;
    ec__tfmap tf;
    ec__shade shade;
    int32_t n[3], nc[3], leaf;
    float dt;
    float ue[3];           /* (eye - origin) / spacing: every ray's ue */
    double u_err[3];       /* per axis: bound on how far a sample's float
                              coordinate near a face of the domain is from
                              the exact ue + k dt ud, plus the rounding of
                              a double exit estimate (ec__ray_setup) */
    int32_t k_max;         /* no sample index beyond this is ever taken
                              (past the domain or past t_max) */
    int32_t k_tmax;        /* last sample index with t_k <= t_max */
    float a_stop;          /* 1 - eps */
    double a_stop_d;       /* 1 - eps in double (EC_PRECISION_DOUBLE) */
    int32_t interp;        /* EC_INTERP_* */
    int32_t precision;     /* EC_PRECISION_*: double composites in
                              ec__march's double branch */
    int32_t gradient;      /* EC_GRADIENT_* of shading */
    unsigned mflags;       /* added to every march: EC__M_ALPHA without an
                              RGBA output, and EC__M_FIRST too when no
                              opacity is wanted (rays stop at their first
                              non-empty sample) */
    double tf_scale_d;     /* (M-1)/(hi-lo) in double (double precision) */
    float s_min;
    int32_t method;
    int32_t isa;           /* EC_ISA_* resolved (never AUTO) */
    const ec__kern *kern;  /* sampling kernels for isa and the volume */
    int32_t corridors;     /* 1: corridor starts are valid this frame */
    int32_t ray_inv;       /* 1: rays need their double reciprocals
                              inv_ud (jumps, corridors) */
    double eta;            /* slack for float rounding, in cells: corridors
                              keep the separation below (1 - eta) times
                              the classification's shell; ALGORITHM.md */
    double pitch;          /* image-plane distance between adjacent pixels
                              (at distance 1 from the eye), the larger of
                              the two axes */
    double t_cap;          /* the corridor DDA stops here */
    double t_far;          /* no in-domain point is farther from the eye */
    int32_t w, h;
    float *rgba, *z, *s;   /* outputs (NULL if not requested) */
    float *alpha;
    size_t rgba_rs, z_rs, s_rs, alpha_rs; /* their row strides, floats */
    float *dv, *db;        /* per pixel: db the corridor length
                              (progressive) or the paper's block-wise
                              depth, dv its voxel-wise depth (paper only) */
    int32_t *kfirst;       /* ideal: first non-empty sample, -1 none */
    const uint8_t *dist;   /* distance: ec__dist.d (NULL if not allocated) */
    int32_t leaf_shift;    /* log2 of the leaf size, -1 if not a power of
                              two (then opaque_cells takes the tables) */
    float *sb;             /* progressive: the start buffer, per pixel a
                              lower bound (mm) of where its samples can
                              first be non-empty, +inf none (startbuf.c) */
    float *sbdir;          /* its slab inputs, 4 planes of a float a pixel */
    float *sbtile;         /* the largest bound of each 8x8 tile */
    float *sbrow;          /* the largest of each row of tiles */
    uint8_t *sbdirty;      /* 1: the tile's bound needs recomputing */
    int32_t sb_valid;      /* 1: sb holds this frame's bounds */
    double sb_margin[3];   /* widening of the blocks' boxes, in cells */
    double sb_edge[3][3];  /* a widened block's edge along axis a, seen
                              along r, u' and f */
    double sb_corner[8][3]; /* a widened block's 8 corners from its lower
                              corner, along r, u' and f */
    double sb_half[3];     /* a widened block's centre from its lower
                              corner, along r, u' and f */
    double sb_plane[4];    /* the view's slopes along r and u' (widened)
                              and the blocks' sphere radius times the
                              planes' normal lengths */
    double sb_zeps;        /* points nearer the eye's plane project anywhere */
    double sb_xs, sb_ys;   /* pixels per image-plane unit, x and y */
    double sb_px;          /* pixels added around a box's projection */
    /* current level */
    int32_t last_level;
    double r_v, r_b;       /* progressive_paper criteria of this level */
    double lcap[2];        /* progressive: the corridor caps of this
                              level's neighbours, along a row or column
                              and on the diagonals */
    int32_t eye_in;        /* 1: ue lies in the domain on every axis, so
                              every ray's sample 0 does (ec__ray_setup_dir) */
} ec__frame;

/* Per-worker statistics. */
typedef struct ec__wstats {
    uint64_t rays, samples, skipped;
    char pad[64 - 3 * sizeof(uint64_t)];
} ec__wstats;

/* A primary ray in voxel coordinates. */
typedef struct ec__ray {
    float d[3];            /* world direction, unit */
    float ue[3], ud[3];    /* voxel-space eye and direction */
    double inv_ud[3];      /* 1 / (ud * dt), 0 where ud = 0: box exits in
                              samples, estimates only (jumps verify) */
    int32_t k_in, k_out;   /* samples k_in <= k < k_out are in the domain;
                              k_out is the exit when k_exact, else a bound
                              below it (ec__ray_exit makes it exact) */
    int32_t k_exact;
} ec__ray;

typedef struct ec__ray_out {
    float alpha;           /* opacity; the colour goes to ec__march's dst */
    float z, s;
    int32_t k_first;       /* first non-empty sample, -1 none */
    int32_t k_dblock;      /* first sample in a non-transparent leaf, -1 */
    uint32_t samples;      /* trilinear evaluations */
    int32_t k_stop;        /* where sampling ended */
} ec__ray_out;

enum {
    EC__M_BLOCKS = 1,      /* jump over transparent pyramid blocks */
    EC__M_FIRST = 4,       /* stop at the first non-empty sample (k_stop
                              is the sample after it) */
    EC__M_DBLOCK = 8,      /* record k_dblock (progressive_paper) */
    EC__M_ALPHA = 16,      /* opacity only: no colour, no shading */
    EC__M_DIST = 32,       /* jump by the distance map (distance) */
    EC__M_TCELLS = 64      /* after an empty batch, pass over the samples
                              in transparent cells (opaque_cells) */
};

void ec__ray_setup(const ec__frame *fr, int32_t x, int32_t y, ec__ray *ray);
/* The same from the ray's unit direction d, ud = d / s and kb, a bound
 * below which every sample is inside the domain: plane 6 of
 * ec__row_dirs, whose planes hold all three. */
void ec__ray_setup_dir(const ec__frame *fr, const float d[3],
                       const float ud[3], float kb, ec__ray *ray);
/* d and ud = d / s of the pixels x0 + i step, i < n, of row y, with
 * ec__camera_dir's float operations (the same bits), and the rays' exit
 * bounds for ec__ray_setup_dir, in loops without a branch that the
 * compiler vectorises: out holds 7 planes of n floats, d[0..2], ud[0..2],
 * then the bounds. */
void ec__row_dirs(const ec__frame *fr, int32_t y, int32_t x0, int32_t step,
                  int32_t n, float *out);
/* The ray's exact exit k_out (searched once, then kept). */
int32_t ec__ray_exit(const ec__frame *fr, ec__ray *ray);
/* The exact exit, searched without storing it (ec__ray_exit's search;
 * ec__march's where a batch or the end reaches the bound k_out). */
int32_t ec__exit_exact(const ec__frame *fr, const ec__ray *ray);
/* A start past every sample: a march that takes none. */
#define EC__K_NONE INT32_MAX
/* t_k of sample k, and coordinate a of the ray at t: the operations that
 * place every sample (inline: the kernels, jumps and searches evaluate
 * them at every step). */
static inline float ec__sample_t(const ec__frame *fr, int32_t k)
{
    return (float)k * fr->dt;
}
static inline float ec__coord(const ec__ray *r, int a, float t)
{
    return r->ue[a] + t * r->ud[a];
}
/* Marches ray from sample k_start. Its colour is accumulated into
 * dst[0..2] (set to 0 first), partly later: samples go to the worker's
 * queue q, which is shaded when full; ec__shadeq_flush shades the rest
 * (before the pixels are read). dst NULL: opacity only. */
void ec__march(const ec__frame *fr, const ec__ray *ray, int32_t k_start,
               unsigned flags, float *dst, ec__shadeq *q, ec__ray_out *o);
void ec__shadeq_flush(const ec__frame *fr, ec__shadeq *q);
/* Double precision (docs/SPEC-NOTES.md), ec__march's double branch
 * (march_double.c): the m non-empty samples k0 + lane[j] of a batch
 * (emptiness as float decided it) composited into accd in order, each
 * with its value, TF lookup and shading in double; returns the lane index
 * at which early termination stops the ray, or m. */
int32_t ec__composite_double(const ec__frame *fr, const ec__ray *r,
                             int32_t k0, int32_t m, const int32_t *lane,
                             unsigned flags, double accd[4]);
/* Corridor length of a ray from t0 (docs/ALGORITHM.md): the t at which
 * it first enters a leaf block whose 3x3x3 block neighbourhood is not all
 * transparent, or cap. */
double ec__corridor(const ec__frame *fr, const ec__ray *ray, double t0,
                    double cap);
/* The start buffer (startbuf.c): ec__startbuf_margins sets the frame's
 * margins and sb_valid (0 when the buffer cannot be used this frame: no
 * buffer, margins too wide, or an eye within reach of a block that is not
 * transparent); ec__startbuf_build fills fr->sb on the pool. */
struct ec__pool;
int ec__startbuf_margins(ec__frame *fr);
void ec__startbuf_build(ec__frame *fr, struct ec__pool *pool,
                        int32_t n_bands);
/* Floats of ec__frame.sbtile and sbrow together (sbrow follows the
 * tiles) for an image of w x h. */
size_t ec__startbuf_tiles(int32_t w, int32_t h);
/* The frame a renderer set up last (its start buffer, classification and
 * camera), for the tests. */
const ec__frame *ec__render_frame(const ec_render *r);
/* Smallest k with t_k >= t (t >= 0). */
int32_t ec__first_k_at_or_after(const ec__frame *fr, double t);

#endif /* EC_FRAME_H */
